r"""Random parts of a real trial, drawn per trial (issue 24): what makes repeated runs differ.

A trial of the real chair differs from the previous one in things nobody controls:

* **start placement** — the chair is put on the start mark by hand: its true pose differs
  from the one the odometry starts from by a few centimetres and about a degree;
* **tyre radius** — pressure and load differ from day to day, per wheel;
* **castor orientation** — the front castors point wherever they were left; at the start
  they swivel round (a trailing castor aligns over about its trail length of travel) and,
  while misaligned, their rolling resistance and swivel friction push the chair sideways;
* **command timing** — the controller's set-points reach the wheel loops with a jitter of
  the (non hard real-time) computer and bus;
* the rough floor, the wheel slip and the encoder phases (already drawn per trial).

:class:`TrialVariation` gathers them (all 0 / None: today's chair). The plant draws them
from a generator spawned from the simulation's at construction (only when any is set, so
that runs without variation keep their random streams).

Castor model (:class:`CastorModel`)
-----------------------------------
Two castors at (x_c, ±w) in the body frame, trail t, normal load N each. The pivot moves
with u_i = (v − ω y_i, ω x_c); a trailing castor rolls without side slip, so its swivel
angle ψ_i (direction of the wheel's heading in the body frame) obeys
dψ/dt = −(|u_i|/t) sin(ψ_i − β_i), β_i = atan2(u_y, u_x), whose solution for a constant
u_i is tan((ψ − β)/2) ∝ exp(−|u_i| Δt / t) (used exactly over each controller period).
The force on the chair at the pivot is the castor's rolling resistance c_c N along the
wheel's heading, opposing its motion, plus the swivel friction M_s/t across it while it
turns: F_i = −c_c N (cos ψ, sin ψ) sign(u·e_ψ) − (M_s/t) sign(ψ̇) (−sin ψ, cos ψ). Its
longitudinal part and its yaw moment x_c F_y − y_i F_x act on the wheels as generalised
forces Q_R,L = F_x R/2 ± τ_y R/L (held over the period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CastorModel", "TrialVariation"]


@dataclass(frozen=True)
class CastorModel:
    """Two trailing front castors (SI units; typical powered-chair values).

    Parameters
    ----------
    x : float
        Pivot ahead of the drive axle, m (0.45).
    half_width : float
        Lateral pivot position ±, m (0.25).
    trail : float
        Castor trail, m (0.05).
    load : float
        Fraction of the chair's weight on each castor (0.2).
    rolling : float
        Rolling-resistance coefficient of a castor wheel (0.03, small hard wheel).
    swivel_friction : float
        Swivel bearing friction torque, N·m (0.5).
    scrub : float
        Lateral friction coefficient of a castor wheel dragged sideways while it
        swivels round, its swivel rate limited to ``swivel_rate``; 0 (default): it
        swivels freely.
    swivel_rate : float
        Largest swivel rate with ``scrub``, rad/s (3).
    """

    x: float = 0.45
    half_width: float = 0.25
    trail: float = 0.05
    load: float = 0.2
    rolling: float = 0.03
    swivel_friction: float = 0.5
    scrub: float = 0.0
    swivel_rate: float = 3.0

    def __post_init__(self) -> None:
        for name in ("x", "half_width", "trail", "load", "swivel_rate"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        for name in ("rolling", "swivel_friction", "scrub"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be >= 0, got {v!r}")


@dataclass(frozen=True)
class TrialVariation:
    """Per-trial random draws (module notes); 0/None disables each.

    Parameters
    ----------
    start_position_std : float
        Placement error of the start, m, per axis (the odometry starts at the mark).
    start_heading_std : float
        Its heading error, rad.
    radius_std : float
        Relative per-trial change of each tyre's radius (pressure, load).
    command_jitter : float
        The period's set-points reach the wheel loops after a delay uniform in
        [0, command_jitter] s, quantised to Tc.
    castor : CastorModel or None
        Castors with a random initial orientation (uniform) per trial.
    """

    start_position_std: float = 0.0
    start_heading_std: float = 0.0
    radius_std: float = 0.0
    command_jitter: float = 0.0
    castor: CastorModel | None = None

    def __post_init__(self) -> None:
        for name in ("start_position_std", "start_heading_std", "radius_std", "command_jitter"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be >= 0, got {v!r}")
        if self.radius_std > 0.05 or self.start_position_std > 1.0 or self.command_jitter > 1.0:
            raise ValueError(
                "trial variation beyond plausible bounds (radius_std <= 0.05, "
                "start_position_std <= 1 m, command_jitter <= 1 s)"
            )

    @property
    def active(self) -> bool:
        """Whether anything varies (else the plant draws nothing: seeded runs without
        variation keep their random streams)."""
        return bool(
            self.start_position_std or self.start_heading_std or self.radius_std
            or self.command_jitter or self.castor is not None
        )  # fmt: skip

    @classmethod
    def plausible(cls) -> TrialVariation:
        """Placement 2 cm per axis and 1° (a chair put on a taped start mark by hand),
        tyres 0.1 % per wheel (pressure and load from day to day; UMBmark-type radius
        errors are 0.1–0.5 %), set-points up to 5 ms late (one Tc: Linux and GenoM, the
        paper's §3, are not hard real-time) and castors left at a random angle."""
        return cls(
            start_position_std=0.02,
            start_heading_std=math.radians(1.0),
            radius_std=0.001,
            command_jitter=0.005,
            castor=CastorModel(),
        )


def castor_forces(
    c: CastorModel,
    psi: np.ndarray,
    v: np.ndarray,
    omega: np.ndarray,
    dt: float,
    mass: float,
    wheel_r: float,
    track: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Advance the castor angles over one period and the forces they put on the wheels
    (module notes).

    Parameters
    ----------
    c : CastorModel
        The castors.
    psi : numpy.ndarray, shape (B, 2)
        Swivel angles (right, left) in the body frame, rad.
    v, omega : numpy.ndarray, shape (B,)
        Body speed, m/s, and yaw rate, rad/s (held over the period).
    dt : float
        The period, s.
    mass : float
        The chair's mass, kg.
    wheel_r : float
        Drive wheel radius, m.
    track : float
        Drive wheel track, m.

    Returns
    -------
    psi_new : numpy.ndarray, shape (B, 2)
        The swivel angles at the end of the period, rad.
    q : numpy.ndarray, shape (B, 2)
        Generalised forces on the right and left drive wheels, N·m, held over the
        period.
    """
    g = 9.81
    N = c.load * mass * g
    ys = np.array([-c.half_width, c.half_width])  # right castor at y = −w, left at +w
    ux = v[:, None] - omega[:, None] * ys[None, :]
    uy = np.broadcast_to((omega * c.x)[:, None], ux.shape)
    speed = np.hypot(ux, uy)
    beta = np.arctan2(uy, ux)
    # exact alignment for constant u over dt: tan(e/2) decays with exp(−|u| dt / t)
    e = np.remainder(psi - beta + math.pi, 2 * math.pi) - math.pi
    half = np.clip(np.tan(0.5 * e), -1e12, 1e12) * np.exp(-speed * dt / c.trail)
    e_new = 2.0 * np.arctan(half)
    dpsi = np.remainder(beta + e_new - psi + math.pi, 2 * math.pi) - math.pi
    scrub = np.zeros_like(dpsi, dtype=bool)
    if c.scrub > 0.0:  # the castor cannot swivel faster than swivel_rate: it scrubs sideways
        lim = c.swivel_rate * dt
        scrub = np.abs(dpsi) > lim
        dpsi = np.clip(dpsi, -lim, lim)
    psi_new = psi + dpsi
    moving = speed > 1e-4
    head = np.stack([np.cos(psi_new), np.sin(psi_new)], -1)
    along = np.sign(ux * head[..., 0] + uy * head[..., 1])
    f = -c.rolling * N * head * (along * moving)[..., None]
    side = np.stack([-np.sin(psi_new), np.cos(psi_new)], -1)
    turning = np.where(np.abs(dpsi) > 1e-6, np.sign(dpsi), 0.0)  # Coulomb: only while it swivels
    f += -(c.swivel_friction / c.trail) * side * (turning * moving)[..., None]
    if c.scrub > 0.0:  # sliding friction across the castor wheel, against its side velocity
        vside = -ux * np.sin(psi_new) + uy * np.cos(psi_new)
        f += -(c.scrub * N) * side * (np.sign(vside) * scrub * moving)[..., None]
    fx = f[..., 0].sum(axis=1)
    tau_y = (c.x * f[..., 1] - ys[None, :] * f[..., 0]).sum(axis=1)
    q = np.stack([fx * wheel_r / 2 + tau_y * wheel_r / track,
                  fx * wheel_r / 2 - tau_y * wheel_r / track], axis=1)  # fmt: skip
    return psi_new, q
