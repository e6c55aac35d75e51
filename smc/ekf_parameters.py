"""Noise model, priors and gate of the marker EKF (:class:`~smc.ekf.MarkerEKF`).

The derivation of the defaults is in the notes of :mod:`smc.ekf`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import chi2

from smc.integrity import IntegrityParameters

__all__ = [
    "EKFParameters",
    "ResolvedNoise",
]


@dataclass(frozen=True)
class ResolvedNoise:
    """The values :class:`MarkerEKF` uses (:meth:`EKFParameters.resolved`).

    Parameters
    ----------
    wheel_noise : float
        k_w, travel variance per metre of each wheel, m²/m.
    heading_noise : float
        k_θ, heading variance per radian turned, rad²/rad.
    heading_walk : float
        k_h, heading variance per metre driven, rad²/m.
    fix_hold : float
        How long a fix is held before the reported pose takes it, s.
    radius_difference_std : float
        Prior standard deviation of δ_R − δ_L (dimensionless; used when calibrating).
    """

    wheel_noise: float
    heading_noise: float
    heading_walk: float
    fix_hold: float
    radius_difference_std: float


@dataclass(frozen=True)
class EKFParameters:
    """Noise model and gate of :class:`MarkerEKF`.

    Parameters
    ----------
    wheel_noise : float, optional
        k_w, variance of each wheel's travel error per metre it travels, m²/m; default
        5e-6 when calibrating, 2e-5 for the 3-state filter.
    heading_noise : float, optional
        k_θ, extra heading variance per radian turned, rad²/rad (track-width error);
        default 2.5e-5 when calibrating, 1e-4 for the 3-state filter.
    heading_walk : float, optional
        k_h, heading variance per metre driven, rad²/m (slip bursts, see the module
        notes); default 3e-4 when calibrating, 0 for the 3-state filter.
    initial_std : tuple of float
        Standard deviations of the initial (x, y, θ), m, m, rad.
    gate_probability : float
        Chi-square quantile of the innovation gate (2 degrees of freedom), in (0, 1).
    calibrate : bool
        Estimate the odometry's systematic errors online as three more states
        (δ_R, δ_L, δ_T): true wheel travels d_w (1 + δ_w), true track L (1 + δ_T)
        (see "Online calibration" in the module notes). On by default; off gives the
        3-state filter of the previous round.
    calibration_std : tuple of float
        Initial standard deviations of (δ_R, δ_L, δ_T) (dimensionless).
    radius_difference_std : float, optional
        Prior standard deviation of the radius *difference* δ_R − δ_L (dimensionless):
        δ_R and δ_L start correlated, ρ = (σ_R² + σ_L² − σ_Δ²)/(2 σ_R σ_L), so the
        common scale keeps its wide prior while the difference — which a slip burst
        before a marker mimics — is held to σ_Δ (see "Prior of the radius difference").
        Must lie in [|σ_R − σ_L|, σ_R + σ_L]; default 0.015 (clipped into that range).
    calibration_walk : float
        Random-walk variance of each calibration state per metre driven, 1/m.
    reacquire_after : int
        After this many consecutive rejected detections, the position and heading
        uncertainty is widened by ``reacquire_std`` and the detection gated again
        (re-acquisition); 0 disables it.
    reacquire_std : tuple of float
        Standard deviations added to (x, y, θ) on re-acquisition, m, m, rad.
    adapt_probability : float
        d² level χ²₂(p) to which the adaptive inflation brings a detection, in (0, 1).
    adapt_max : float
        Largest factor α on the heading process noise since the last fix; 1 (default)
        disables the adaptive inflation (see "Adaptive process noise").
    missed_after : float
        The inflation is armed when the estimate passed a map marker this long ago, s,
        without a fix from it.
    retract_window : float
        How long after a fix a rejected detection may retract it, s (0 disables; see
        "Retraction").
    retract_ratio : float
        Likelihood ratio (≥ 1) by which a later detection must fit the fix's prior better
        to replace it; within it both are dropped (1: the better fit wins).
    fix_hold : float or None
        For this long after a fix, s, :attr:`MarkerEKF.pose` still reports the pose
        without it (the fix's prior, dead-reckoned): a false marker retracted within that
        time never reaches the controller (see "Holding a fix"). ``None``: 0.25 s when
        calibrating (at most ``retract_window``), else 0 (the 3-state filter as
        before); never more than ``retract_window``. An early detection (ν_ℓ < 0) is
        held |ν_ℓ|/v longer (at most ``retract_window``).
    gyro_bias_std : float, optional
        With a gyro (:class:`MarkerEKF` ``gyro=``): prior standard deviation of its bias,
        rad/s. ``None``: twice the gyro's ``bias_std`` — the margin a filter designed
        from a data sheet needs (see "Gyro-aided heading"); the report's ``gyro`` block
        gives the value used. Ignored without a gyro.
    integrity : IntegrityParameters or None
        The navigation-integrity monitor (:mod:`smc.integrity`): innovation tests that
        re-estimate a gyro change, exclude an inconsistent marker and set the navigation
        state ok / degraded / lost. ``None``: no monitor (the filter as before issue 24;
        the report's ``integrity`` block is then ``null``).
    """

    wheel_noise: float | None = None
    heading_noise: float | None = None
    heading_walk: float | None = None
    initial_std: tuple[float, float, float] = (0.01, 0.01, 0.005)
    gate_probability: float = 0.999
    calibrate: bool = True
    calibration_std: tuple[float, float, float] = (0.03, 0.03, 0.015)
    radius_difference_std: float | None = None
    calibration_walk: float = 1.0e-7
    reacquire_after: int = 0
    reacquire_std: tuple[float, float, float] = (0.3, 0.3, 0.15)
    adapt_probability: float = 0.95
    adapt_max: float = 1.0
    missed_after: float = 1.0
    retract_window: float = 2.0
    retract_ratio: float = 1.0
    fix_hold: float | None = None
    gyro_bias_std: float | None = None
    integrity: IntegrityParameters | None = field(default_factory=IntegrityParameters)

    def __post_init__(self) -> None:
        # The None fields stay None (so dataclasses.replace(p, calibrate=False) gets the
        # 3-state defaults, not the calibrating ones); resolved() gives the values used.
        r = self.resolved()
        for name in ("wheel_noise", "heading_noise", "heading_walk", "fix_hold"):
            v = getattr(r, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if r.fix_hold > self.retract_window:
            raise ValueError(
                f"fix_hold ({r.fix_hold} s) cannot exceed retract_window "
                f"({self.retract_window} s): the held pose is replayed from the fix's prior"
            )
        std = tuple(float(v) for v in self.initial_std)
        if len(std) != 3 or not all(math.isfinite(v) and v > 0.0 for v in std):
            raise ValueError(f"initial_std must be three positive numbers, got {std!r}")
        object.__setattr__(self, "initial_std", std)
        if not 0.0 < self.gate_probability < 1.0:
            raise ValueError(f"gate_probability must be in (0, 1), got {self.gate_probability}")
        for name in ("calibration_std", "reacquire_std"):
            v = tuple(float(a) for a in getattr(self, name))
            if len(v) != 3 or not all(math.isfinite(a) and a >= 0.0 for a in v):
                raise ValueError(f"{name} must be three numbers >= 0, got {v!r}")
            object.__setattr__(self, name, v)
        if self.radius_difference_std is not None:
            sd, (sr, sl, _) = float(self.radius_difference_std), self.calibration_std
            if not (math.isfinite(sd) and abs(sr - sl) <= sd <= sr + sl):
                raise ValueError(
                    f"radius_difference_std must be in [|σ_R − σ_L|, σ_R + σ_L] = "
                    f"[{abs(sr - sl)}, {sr + sl}] (calibration_std), got {sd!r}"
                )
        if not (math.isfinite(self.calibration_walk) and self.calibration_walk >= 0.0):
            raise ValueError(f"calibration_walk must be >= 0, got {self.calibration_walk!r}")
        if int(self.reacquire_after) != self.reacquire_after or self.reacquire_after < 0:
            raise ValueError(f"reacquire_after must be an integer >= 0, got {self.reacquire_after}")
        if not 0.0 < self.adapt_probability < 1.0:
            raise ValueError(f"adapt_probability must be in (0, 1), got {self.adapt_probability}")
        if not (math.isfinite(self.retract_window) and self.retract_window >= 0.0):
            raise ValueError(f"retract_window must be >= 0 s, got {self.retract_window!r}")
        if not (math.isfinite(self.retract_ratio) and self.retract_ratio >= 1.0):
            raise ValueError(f"retract_ratio must be finite and >= 1, got {self.retract_ratio!r}")
        if not (math.isfinite(self.missed_after) and self.missed_after > 0.0):
            raise ValueError(f"missed_after must be a positive time, s, got {self.missed_after!r}")
        if not (math.isfinite(self.adapt_max) and self.adapt_max >= 1.0):
            raise ValueError(f"adapt_max must be a finite number >= 1, got {self.adapt_max!r}")
        if self.gyro_bias_std is not None and not (
            math.isfinite(self.gyro_bias_std) and self.gyro_bias_std > 0.0
        ):
            raise ValueError(
                f"gyro_bias_std must be a positive rate, rad/s, got {self.gyro_bias_std!r}"
            )

    @property
    def gate(self) -> float:
        """Gate on the squared Mahalanobis distance, χ²₂(gate_probability)."""
        return float(chi2.ppf(self.gate_probability, df=2))

    @property
    def adapt_level(self) -> float:
        """d² above which the process noise is inflated, χ²₂(adapt_probability)."""
        return float(chi2.ppf(self.adapt_probability, df=2))

    def resolved(self) -> ResolvedNoise:
        """The noise model and hold actually used: each ``None`` field replaced by its
        default for ``calibrate`` (see the parameters)."""
        cal = self.calibrate

        def pick(value, calibrating, three_state):
            return float(value) if value is not None else (calibrating if cal else three_state)

        return ResolvedNoise(
            # calibrating, the radius mismatch is a state and the travel noise only
            # covers slip; the 3-state filter's random walk covers the mismatch too
            wheel_noise=pick(self.wheel_noise, 5.0e-6, 2.0e-5),
            heading_noise=pick(self.heading_noise, 2.5e-5, 1.0e-4),
            heading_walk=pick(self.heading_walk, 3.0e-4, 0.0),
            fix_hold=pick(self.fix_hold, min(0.25, self.retract_window), 0.0),
            radius_difference_std=self._difference_std(),
        )

    def _difference_std(self) -> float:
        sr, sl, _ = self.calibration_std
        if self.radius_difference_std is not None:
            return float(self.radius_difference_std)
        return float(min(max(0.015, abs(sr - sl)), sr + sl))

    def calibration_prior(self) -> np.ndarray:
        """Initial covariance (3, 3) of (δ_R, δ_L, δ_T): variances from
        ``calibration_std``, δ_R and δ_L correlated so that std(δ_R − δ_L) is
        ``radius_difference_std`` (dimensionless²)."""
        sr, sl, st = self.calibration_std
        sd = self._difference_std()
        cov = (sr * sr + sl * sl - sd * sd) / 2.0  # ρ σ_R σ_L
        return np.array([[sr * sr, cov, 0.0], [cov, sl * sl, 0.0], [0.0, 0.0, st * st]])

    def as_dict(self) -> dict:
        """Plain-JSON form (resolved values)."""
        r = self.resolved()
        return {
            "wheel_noise_m2_per_m": r.wheel_noise,
            "heading_noise_rad2_per_rad": r.heading_noise,
            "heading_walk_rad2_per_m": r.heading_walk,
            "initial_std": list(self.initial_std),
            "gate_probability": self.gate_probability,
            "gate_chi2": self.gate,
            "calibrate": self.calibrate,
            "calibration_std": list(self.calibration_std),
            "radius_difference_std": r.radius_difference_std,
            "reacquire_after": int(self.reacquire_after),
            "reacquire_std": list(self.reacquire_std),
            "adapt_probability": self.adapt_probability,
            "adapt_max": self.adapt_max,
            "missed_after_s": self.missed_after,
            "retract_window_s": self.retract_window,
            "retract_ratio": self.retract_ratio,
            "fix_hold_s": r.fix_hold,
            "gyro_bias_std_rad_s": self.gyro_bias_std,
            "integrity": None if self.integrity is None else self.integrity.as_dict(),
        }
