"""Pose estimation: the :class:`Estimator` protocol and dead reckoning from encoders.

The simulation calls an estimator once per controller period Ts:

1. ``predict(d_right, d_left)`` with the travel of each wheel since the previous call,
   in metres, computed from the encoder counts with the *nominal* wheel radius R;
2. ``observe(t, true_pose, rng)`` — a hook for absolute sensors (magnetic markers, …):
   an estimator with a sensor model may draw a measurement of ``true_pose`` with ``rng``
   and correct itself; odometry ignores it;
3. reads ``pose`` (what the controller sees) and ``covariance`` (recorded if not None).

Everything is batched over B chairs: poses are ``(B, 3)`` arrays ``(x, y, θ)`` in m, m,
rad; wheel travels are ``(B,)`` arrays in m. An EKF that fuses markers implements the
same four members (use :func:`arc_step` and :func:`arc_step_jacobian` for its motion model).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from comfort_planner.limits import ROBCHAIR

__all__ = ["Estimator", "Odometry", "arc_step", "arc_step_jacobian"]


def _sinc_half(dth: np.ndarray) -> np.ndarray:
    # sin(dθ/2)/(dθ/2); numpy's sinc is sin(πx)/(πx) and handles x = 0
    return np.sinc(dth / (2.0 * np.pi))


def arc_step(
    x: np.ndarray, y: np.ndarray, theta: np.ndarray, ds: np.ndarray, dtheta: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Move along a circular arc: exact unicycle motion for constant v, ω over the step.

    Parameters
    ----------
    x, y, theta : numpy.ndarray
        Start pose, m, m, rad.
    ds : numpy.ndarray
        Arc length travelled by the axle centre, m (signed).
    dtheta : numpy.ndarray
        Heading change, rad.

    Returns
    -------
    tuple of numpy.ndarray
        End pose. The chord is ``ds·sinc(dθ/2)`` along ``θ + dθ/2``, exact for an arc
        (and for a straight line when dθ = 0).
    """
    chord = ds * _sinc_half(dtheta)
    mid = theta + 0.5 * dtheta
    return x + chord * np.cos(mid), y + chord * np.sin(mid), theta + dtheta


def arc_step_jacobian(theta: np.ndarray, ds: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
    """∂(end pose)/∂(start pose) of :func:`arc_step`, shape ``(B, 3, 3)``.

    Only the heading enters the Jacobian: ∂x'/∂θ = −chord·sin(θ + dθ/2),
    ∂y'/∂θ = chord·cos(θ + dθ/2).

    Parameters
    ----------
    theta : numpy.ndarray
        Start headings (B,), rad.
    ds : numpy.ndarray
        Travelled distances (B,), m.
    dtheta : numpy.ndarray
        Heading changes (B,), rad.
    """
    theta = np.asarray(theta, dtype=float)
    chord = ds * _sinc_half(dtheta)
    mid = theta + 0.5 * dtheta
    jac = np.zeros(theta.shape + (3, 3))
    jac[..., 0, 0] = jac[..., 1, 1] = jac[..., 2, 2] = 1.0
    jac[..., 0, 2] = -chord * np.sin(mid)
    jac[..., 1, 2] = chord * np.cos(mid)
    return jac


@runtime_checkable
class Estimator(Protocol):
    """A pose estimator for a batch of B chairs (see the module notes for the call order)."""

    def reset(self, pose0: np.ndarray) -> None:
        """Start from the known initial poses ``pose0`` (B, 3), m, m, rad.

        Parameters
        ----------
        pose0 : numpy.ndarray
            Initial poses (B, 3): x, y (m), θ (rad).
        """
        ...

    def predict(self, d_right: np.ndarray, d_left: np.ndarray) -> None:
        """Dead-reckon the wheel travels (B,), m, since the last call.

        Parameters
        ----------
        d_right, d_left : numpy.ndarray
            Right and left wheel travel since the last call, (B,), m.
        """
        ...

    def observe(self, t: float, true_pose: np.ndarray, rng: np.random.Generator) -> None:
        """Absolute-sensor hook at time ``t`` (s); ``true_pose`` (B, 3) is the plant's pose.

        Parameters
        ----------
        t : float
            Time, s.
        true_pose : numpy.ndarray
            True poses (B, 3) of the plant, m, m, rad.
        rng : numpy.random.Generator
            Source of the simulated sensor noise.
        """
        ...

    @property
    def pose(self) -> np.ndarray:
        """Estimated poses (B, 3), m, m, rad (heading unwrapped)."""
        ...

    @property
    def covariance(self) -> np.ndarray | None:
        """Pose covariance (B, 3, 3) in m², m·rad, rad², or None if not estimated."""
        ...


class Odometry:
    """Dead reckoning from wheel travels with the nominal track width.

    Each call moves the pose along the arc with ds = (d_R + d_L)/2 and
    dθ = (d_R − d_L)/L (:func:`arc_step`), i.e. it assumes constant wheel speeds over Ts.

    Parameters
    ----------
    track_m : float
        Nominal wheel track L, m.
    """

    def __init__(self, track_m: float = ROBCHAIR.track_m) -> None:
        if not track_m > 0.0:
            raise ValueError(f"track_m must be positive, got {track_m!r}")
        self.track_m = float(track_m)
        self._pose = np.zeros((1, 3))

    def reset(self, pose0: np.ndarray) -> None:
        """Start from ``pose0`` (B, 3).

        Parameters
        ----------
        pose0 : numpy.ndarray
            Initial poses (B, 3): x, y (m), θ (rad).
        """
        pose0 = np.asarray(pose0, dtype=float)
        if pose0.ndim != 2 or pose0.shape[1] != 3:
            raise ValueError(f"pose0 must have shape (B, 3), got {pose0.shape}")
        self._pose = pose0.copy()

    def predict(self, d_right: np.ndarray, d_left: np.ndarray) -> None:
        """Dead-reckon one period.

        Parameters
        ----------
        d_right, d_left : numpy.ndarray
            Right and left wheel travel since the last call, (B,), m.
        """
        ds = 0.5 * (d_right + d_left)
        dth = (d_right - d_left) / self.track_m
        x, y, th = arc_step(self._pose[:, 0], self._pose[:, 1], self._pose[:, 2], ds, dth)
        self._pose = np.stack([x, y, th], axis=1)

    def observe(self, t: float, true_pose: np.ndarray, rng: np.random.Generator) -> None:
        """No absolute sensor: nothing to do.

        Parameters
        ----------
        t : float
            Time, s.
        true_pose : numpy.ndarray
            True poses (B, 3) of the plant, m, m, rad.
        rng : numpy.random.Generator
            Source of the simulated sensor noise.
        """

    @property
    def pose(self) -> np.ndarray:
        """Estimated poses (B, 3) (a copy)."""
        return self._pose.copy()

    @property
    def covariance(self) -> None:
        """Plain odometry does not estimate its uncertainty."""
        return None
