r"""A yaw-rate gyro: its error model (:class:`YawGyro`) and simulation (:class:`YawGyroSensor`).

Why a gyro
----------
Wheel encoders measure how far each wheel *turned*; the heading change the odometry derives
from them, (d_R − d_L)/L, is wrong whenever a wheel slips (it turns without the chair
moving) or its radius is not the nominal one. A slip burst before a marker is then a
heading jump no encoder sees, and even a filter that is given the true pose at every
marker exceeds 0.15 m between markers in a third of the runs under the issue's 5 % slip
bursts (README, "A robust marker EKF"). A gyro measures the chair's rotation itself,
so neither slip nor the radii enter its heading. The paper's RobChair carries an
inertial sensor (a Crossbow RGA300CA, §3); :class:`smc.ekf.MarkerEKF` fuses a yaw gyro
when given one.

Error model
-----------
Over a controller period of length Δt in which the chair turns by Δθ (rad), the gyro's
integrated output is

    g = (1 + s) Δθ + b Δt + n,     n ~ N(0, N² Δt),
    b ← b + w,                     w ~ N(0, σ_w² Δt)      (each period),

with the scale-factor error s ~ N(0, σ_s²) and the initial bias b ~ N(0, σ_b²) drawn
once per run, N the angle random walk (rate noise density, rad/s/√Hz) and σ_w the rate
random walk (rad/s/√s). The defaults are those of a low-cost MEMS yaw-rate sensor
(noise 0.015 °/s/√Hz, as e.g. Bosch's BMI088 or Analog Devices' ADXRS453 data sheets
give): the bias is the residual left by averaging the output while the chair stands still
before it starts (0.05 °/s: the turn-on offset, up to 1 °/s, is removed that way), and the
scale factor is uncalibrated, σ = 1 %. Over a 60 s route the noise alone is 2e-3 rad
of heading (N √T); the bias, uncorrected, 0.05 rad; the scale error 1 % of every turn —
which is why the filter estimates b and s as two more states.

Quantisation, the measuring range and the sensitivity to accelerations are not modelled
(the chair's 1 rad/s comfort limit is far inside any gyro's range).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from comfort_planner.io.inputs import finite_number

__all__ = ["YawGyro", "YawGyroSensor", "GyroBiasStep", "GyroScaleStep"]


@dataclass(frozen=True)
class GyroBiasStep:
    """The gyro's bias jumps by ``rate`` at ``t_s`` (a temperature or shock step).

    Parameters
    ----------
    t_s : float
        When, s from the start (≥ 0): from the first gyro period that starts then.
    rate : float
        The bias change, rad/s (|rate| ≤ 0.1 rad/s, 5.7 °/s).
    """

    t_s: float
    rate: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_s", finite_number("t_s", self.t_s, low=0.0))
        object.__setattr__(self, "rate", finite_number("rate", self.rate, low=-0.1, high=0.1))


@dataclass(frozen=True)
class GyroScaleStep:
    """The gyro's scale-factor error jumps by ``scale`` at ``t_s``.

    Parameters
    ----------
    t_s : float
        When, s from the start (≥ 0).
    scale : float
        The relative scale change (0.05 = +5 %), in [−0.5, 0.5].
    """

    t_s: float
    scale: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_s", finite_number("t_s", self.t_s, low=0.0))
        object.__setattr__(self, "scale", finite_number("scale", self.scale, low=-0.5, high=0.5))


@dataclass(frozen=True)
class YawGyro:
    """Error model of a yaw-rate gyro (module notes); the filter's model and the simulation's.

    Parameters
    ----------
    noise_density : float
        N, white rate noise, rad/s/√Hz (angle random walk, rad/√s); default 2.6e-4
        (0.015 °/s/√Hz).
    bias_std : float
        σ_b, standard deviation of the bias at the start, rad/s; default 8.7e-4
        (0.05 °/s, the residual of a standstill calibration).
    bias_walk : float
        σ_w, rate random walk of the bias, rad/s/√s; default 2e-5.
    scale_std : float
        σ_s, standard deviation of the scale-factor error (dimensionless); default 0.01.
    """

    noise_density: float = math.radians(0.015)
    bias_std: float = math.radians(0.05)
    bias_walk: float = 2.0e-5
    scale_std: float = 0.01

    def __post_init__(self) -> None:
        for name in ("noise_density", "bias_std", "bias_walk", "scale_std"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.scale_std >= 0.2:
            raise ValueError(f"scale_std must be below 0.2, got {self.scale_std!r}")

    def as_dict(self) -> dict:
        """Plain-JSON form (SI units)."""
        return {
            "noise_density_rad_s_per_sqrt_hz": self.noise_density,
            "bias_std_rad_s": self.bias_std,
            "bias_walk_rad_s_per_sqrt_s": self.bias_walk,
            "scale_std": self.scale_std,
        }


class YawGyroSensor:
    """Simulated gyro over B chairs: the integrated output over each period.

    Parameters
    ----------
    gyro : YawGyro
        The error model.
    steps : tuple of GyroBiasStep or GyroScaleStep
        Injected faults (:mod:`smc.faults`): each changes the true bias or scale from
        the first period that starts at or after its ``t_s`` (s since :meth:`reset`).
    """

    def __init__(self, gyro: YawGyro, steps: tuple[GyroBiasStep | GyroScaleStep, ...] = ()) -> None:
        self.gyro = gyro
        #: Injected faults (:class:`GyroBiasStep`, :class:`GyroScaleStep`), in time order.
        self.steps = tuple(sorted(steps, key=lambda f: f.t_s))
        self.reset(np.zeros((1, 3)))

    def reset(self, pose0: np.ndarray) -> None:
        """Forget the previous run; the errors are drawn at the first :meth:`sense`.

        Parameters
        ----------
        pose0 : numpy.ndarray
            Initial poses (B, 3), m, m, rad (not used: the errors are drawn for the chairs
            of the first :meth:`sense`; the argument mirrors the ruler's ``reset``).
        """
        self._theta: np.ndarray | None = None
        self.bias: np.ndarray | None = None  #: true bias (B,), rad/s, once drawn
        self.scale: np.ndarray | None = None  #: true scale-factor error (B,), once drawn
        self._clock = 0.0
        self._next = 0

    def sense(
        self, true_pose: np.ndarray, dt: float | None, rng: np.random.Generator
    ) -> np.ndarray | None:
        """The output integrated since the previous call, (B,), rad; None at the first.

        Parameters
        ----------
        true_pose : numpy.ndarray
            True poses (B, 3) now, m, m, rad.
        dt : float or None
            Time since the previous call, s (ignored at the first call).
        rng : numpy.random.Generator
            Source of the gyro's errors.
        """
        theta = np.asarray(true_pose, dtype=float)[:, 2]
        g = self.gyro
        if self._theta is None:
            self.bias = g.bias_std * rng.standard_normal(theta.shape[0])
            self.scale = g.scale_std * rng.standard_normal(theta.shape[0])
            self._theta = theta.copy()
            return None
        turn = np.remainder(theta - self._theta + math.pi, 2.0 * math.pi) - math.pi
        self._theta = theta.copy()
        # injected steps take effect from the first period that starts at or after t_s
        while self._next < len(self.steps) and self._clock >= self.steps[self._next].t_s - 1e-9:
            f = self.steps[self._next]
            if isinstance(f, GyroBiasStep):
                self.bias = self.bias + f.rate
            else:
                self.scale = self.scale + f.scale
            self._next += 1
        self._clock += dt
        noise = g.noise_density * math.sqrt(dt) * rng.standard_normal(theta.shape[0])
        out = (1.0 + self.scale) * turn + self.bias * dt + noise
        self.bias = self.bias + g.bias_walk * math.sqrt(dt) * rng.standard_normal(theta.shape[0])
        return out
