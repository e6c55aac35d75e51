"""Vehicle geometry and motion limits shared by every timing method.

All quantities are SI: metres, seconds, radians.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

__all__ = ["Wheelchair", "Limits", "ROBCHAIR", "LIMIT_RANGES"]


def _real(owner: str, name: str, value) -> float:
    """``value`` as a float: a Python or numpy real number (not a bool, not complex).

    Raises ``TypeError`` naming ``owner.name`` and the accepted types otherwise.
    """
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        raise TypeError(f"{owner}.{name} must be a real number (int, float or numpy scalar), "
                        f"got the bool {value!r}")  # fmt: skip
    if not isinstance(value, numbers.Real):
        raise TypeError(
            f"{owner}.{name} must be a real number (int, float or numpy scalar), got "
            f"{type(value).__name__} {value!r:.60}"
        )
    return float(value)


@dataclass(frozen=True)
class Wheelchair:
    """Differential-drive geometry of the vehicle (paper §3/§4: RobChair).

    Parameters
    ----------
    track_m : float
        Distance L between the two drive wheels, m.
    wheel_radius_m : float
        Drive wheel radius R, m.
    top_speed_mps : float
        Top speed of the drive, m/s (7 km/h for RobChair). It also fixes the
        wheel angular-speed limit ``top_speed_mps / wheel_radius_m``.
    """

    track_m: float = 0.614
    wheel_radius_m: float = 0.175
    top_speed_mps: float = 7.0 / 3.6

    def __post_init__(self) -> None:
        for name in ("track_m", "wheel_radius_m", "top_speed_mps"):
            value = _real("Wheelchair", name, getattr(self, name))
            object.__setattr__(self, name, value)
            if not 1e-3 <= value <= 1e3:  # also refuses NaN and inf
                raise ValueError(f"{name} must be between 0.001 and 1000 (SI), got {value!r}")

    @property
    def wheel_speed_max(self) -> float:
        """Largest wheel angular speed, rad/s."""
        return self.top_speed_mps / self.wheel_radius_m

    def wheel_speeds(self, v, omega):
        """Right and left wheel angular speeds from eq. 14, rad/s.

        Parameters
        ----------
        v : array_like
            Linear speed of the axle centre, m/s.
        omega : array_like
            Yaw rate, rad/s.

        Returns
        -------
        tuple of array_like
            ``(omega_R, omega_L)`` in rad/s.
        """
        half = 0.5 * self.track_m
        return (v + half * omega) / self.wheel_radius_m, (v - half * omega) / self.wheel_radius_m


ROBCHAIR = Wheelchair()

#: Accepted range (inclusive) and unit of every :class:`Limits` field. The bounds keep
#: every derived figure finite and the work bounded (a trip at v_max = 1e-3 m/s is
#: already 1000 s per metre; ``comfort_planner.io.sizing`` sizes it before planning).
LIMIT_RANGES: dict[str, tuple[float, float, str]] = {
    "aw_max": (1e-5, 100.0, "m/s²"),
    "v_max": (1e-3, 100.0, "m/s"),
    "a_max": (1e-3, 100.0, "m/s²"),
    "jerk_max": (1e-3, 1000.0, "m/s³"),
    "k_factor": (0.1, 10.0, ""),
    "v_max_reverse": (1e-3, 100.0, "m/s"),
    "a_max_reverse": (1e-3, 100.0, "m/s²"),
}

#: The bounds :meth:`Limits.tightened` shrinks (``k_factor`` is a weight, not a bound).
_BOUNDS = ("aw_max", "v_max", "a_max", "jerk_max", "v_max_reverse", "a_max_reverse")


@dataclass(frozen=True)
class Limits:
    """Comfort and actuator limits a trajectory must respect.

    Every field must be a real number (``int``, ``float`` or a numpy scalar, stored as
    ``float``; ``TypeError`` otherwise) in its :data:`LIMIT_RANGES` range, bounds
    included (``ValueError`` otherwise).

    Parameters
    ----------
    aw_max : float
        Bound on the overall ISO 2631-1 r.m.s. acceleration a_w (eq. 15) of every
        waypoint segment, m/s². 0.31 keeps a segment "not uncomfortable".
    v_max : float
        Speed bound, m/s.
    a_max : float
        Bound on the peak tangential |a_t| and the peak lateral |a_n| = v²|κ|, m/s².
    jerk_max : float
        Bound on the tangential jerk |da_t/dt| and the lateral jerk |da_n/dt|, m/s³.
    k_factor : float
        Multiplying factor of the horizontal axes in eq. 15. The paper uses 1.4;
        in ISO 2631-1 1.4 is the *health* factor and comfort uses 1.0.
    vehicle : Wheelchair
        Geometry fixing the wheel-speed limit of eq. 14.
    v_max_reverse : float
        Speed bound on segments driven in reverse, m/s (default 0.5, a third of
        ``v_max``): wheelchair controllers program the reverse speed separately from and
        below the forward one (typically a fraction of it), and the occupant cannot see
        where the chair goes. Engineering judgement, not a standard: set it from the
        chair's controller.
    a_max_reverse : float
        Bound on |a_t| and |a_n| on segments driven in reverse, m/s² (default 0.5, half
        of ``a_max``): braking a reversing chair pitches it backwards, the tipping
        direction of a rear-wheel-drive chair, and accelerating backwards pushes the
        occupant away from the backrest. ``jerk_max`` and ``aw_max`` are the same in
        both directions.
    """

    aw_max: float = 0.31
    v_max: float = 1.5
    a_max: float = 1.0
    jerk_max: float = 1.0
    k_factor: float = 1.4
    vehicle: Wheelchair = field(default_factory=Wheelchair)
    v_max_reverse: float = 0.5
    a_max_reverse: float = 0.5

    def __post_init__(self) -> None:
        for name, (lo, hi, unit) in LIMIT_RANGES.items():
            value = _real("Limits", name, getattr(self, name))
            object.__setattr__(self, name, value)
            if not lo <= value <= hi:  # also refuses NaN
                raise ValueError(f"{name} must be between {lo:g} and {hi:g} {unit}, got {value!r}")

        if not isinstance(self.vehicle, Wheelchair):
            raise TypeError(
                f"Limits.vehicle must be a Wheelchair, got {type(self.vehicle).__name__}"
            )

    def tightened(self, margin: float) -> Limits:
        """Every bound (a_w, v, a, jerk, forward and reverse) times ``1 - margin``, the
        same k and vehicle.

        The planners' inner bounds: a tightened bound may fall below the documented
        minimum of :data:`LIMIT_RANGES` (``Limits(v_max=0.001)`` tightened by 0.4 % is
        0.000996 m/s), so the result is built without the range check; it is never a
        user input.

        Parameters
        ----------
        margin : float
            Relative tightening in [0, 1).
        """
        if not 0.0 <= margin < 1.0:
            raise ValueError(f"margin must be in [0, 1), got {margin!r}")
        shrink = 1.0 - float(margin)
        return self._unchecked(**{name: getattr(self, name) * shrink for name in _BOUNDS})

    def _unchecked(self, **bounds: float) -> Limits:
        """A copy with ``bounds`` replaced, built without the range check (inner bounds
        derived from checked ones only)."""
        out = object.__new__(Limits)
        for name in (*LIMIT_RANGES, "vehicle"):
            object.__setattr__(out, name, bounds.get(name, getattr(self, name)))
        return out

    def for_direction(self, direction: int) -> Limits:
        """The limits a segment driven in ``direction`` is timed and checked with.

        Parameters
        ----------
        direction : int
            +1 forward (the limits themselves) or -1 reverse: ``v_max`` and ``a_max``
            become ``min(v_max, v_max_reverse)`` and ``min(a_max, a_max_reverse)``.
        """
        if direction == 1:
            return self
        if direction != -1:
            raise ValueError(f"direction must be +1 or -1, got {direction!r}")
        return self._unchecked(
            v_max=min(self.v_max, self.v_max_reverse),
            a_max=min(self.a_max, self.a_max_reverse),
        )

    def speed_cap(self, kappa):
        """Speed allowed by v_max, the lateral bound and the wheel limit at curvature κ.

        Parameters
        ----------
        kappa : array_like
            Path curvature, 1/m.

        Returns
        -------
        numpy.ndarray
            Speed bound, m/s.
        """
        import numpy as np

        k = np.abs(np.asarray(kappa, dtype=float))
        lateral = np.sqrt(self.a_max / np.maximum(k, 1e-12))
        wheel = (
            self.vehicle.wheel_radius_m
            * self.vehicle.wheel_speed_max
            / (1.0 + 0.5 * self.vehicle.track_m * k)
        )
        return np.minimum(np.minimum(self.v_max, lateral), wheel)

    def as_dict(self) -> dict:
        """Plain-JSON form used in reports."""
        return {
            "aw_max": self.aw_max,
            "v_max": self.v_max,
            "a_max": self.a_max,
            "jerk_max": self.jerk_max,
            "k_factor": self.k_factor,
            "track_m": self.vehicle.track_m,
            "wheel_radius_m": self.vehicle.wheel_radius_m,
            "wheel_speed_max": self.vehicle.wheel_speed_max,
            "v_max_reverse": self.v_max_reverse,
            "a_max_reverse": self.a_max_reverse,
        }
