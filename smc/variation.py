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
    """Two trailing front castors (SI units; typical powered-chair values)."""

    x: float = 0.45  #: pivot ahead of the drive axle, m
    half_width: float = 0.25  #: lateral pivot position ±, m
    trail: float = 0.05  #: castor trail, m
    load: float = 0.2  #: fraction of the weight on each castor
    rolling: float = 0.03  #: castor rolling-resistance coefficient (small hard wheel)
    swivel_friction: float = 0.5  #: swivel bearing friction torque, N·m
    #: Scrub: lateral friction coefficient of a castor wheel dragged sideways while it
    #: swivels round (its swivel rate limited to ``swivel_rate``); 0: it swivels freely.
    scrub: float = 0.0
    swivel_rate: float = 3.0  #: largest swivel rate, rad/s (castor inertia and friction)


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

    @property
    def active(self) -> bool:
        return bool(self.start_position_std or self.start_heading_std or self.radius_std
                    or self.command_jitter or self.castor is not None)  # fmt: skip

    @classmethod
    def plausible(cls) -> TrialVariation:
        """The values measured in DESIGN.md (issue 24): 2 cm / 1° placement, 0.1 % tyres,
        5 ms jitter, castors."""
        return cls(start_position_std=0.02, start_heading_std=math.radians(1.0),
                   radius_std=0.001, command_jitter=0.005, castor=CastorModel())  # fmt: skip


def castor_forces(c: CastorModel, psi, v, omega, dt, mass, wheel_r, track):
    """Advance the castor angles over dt and return (ψ_new (B,2), Q (B,2) N·m on the
    wheels (right, left), held over the period)."""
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
    f += -(c.swivel_friction / c.trail) * side * (np.sign(dpsi) * moving)[..., None]
    if c.scrub > 0.0:  # sliding friction across the castor wheel, against its side velocity
        vside = -ux * np.sin(psi_new) + uy * np.cos(psi_new)
        f += -(c.scrub * N) * side * (np.sign(vside) * scrub * moving)[..., None]
    fx = f[..., 0].sum(axis=1)
    tau_y = (c.x * f[..., 1] - ys[None, :] * f[..., 0]).sum(axis=1)
    q = np.stack([fx * wheel_r / 2 + tau_y * wheel_r / track,
                  fx * wheel_r / 2 - tau_y * wheel_r / track], axis=1)  # fmt: skip
    return psi_new, q
