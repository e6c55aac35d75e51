r"""Navigation integrity of the marker EKF (issue 24): states, parameters, the rate monitor.

The filter (:class:`smc.ekf.MarkerEKF`, "Navigation integrity" in its notes) runs these
tests on what a real chair has — the ruler's detections, the encoders and the gyro —
never on the simulated truth:

* **Gyro/encoder heading rate** (:class:`HeadingRateMonitor`, with a gyro): per period
  r_k = g_k − (d_R − d_L)/L against a baseline learnt ``rate_lag`` periods late, window
  tests χ²₁. An alarm is an event only: a slip burst's heading jump looks the same.
* **Encoder-heading branch** (with a gyro): the encoders-only filter runs beside the gyro
  one; when a detection the gyro filter refuses or fits badly fits the branch by a
  likelihood ratio above χ²₁(1 − α), summed over the markers since the last consistent
  fix, and the two headings differ, the filter takes the branch's pose — the markers
  choose the heading source.
* **Gyro-change hypothesis**: the same detections against the prior widened by a gyro
  bias/scale change since the last fix or the one before (generalised likelihood ratio,
  one fitted factor), accepted only if the encoders agree. Below the re-estimate's
  threshold but above χ²₁(1 − ``suspect_alpha``), a change *suspected*: degraded,
  nothing re-estimated.
* **Heading disagreement** (with a gyro): a fix that fits badly after a heading-rate
  alarm since the last fix, which neither hypothesis explains, degrades: one of the two
  heading sources changed (a wheel-radius step shows so).
* **Marker exclusion**: a detection inconsistent with the last fix but consistent with
  the state replayed without it shows the last fix's marker displaced; it is ignored
  from then on.
* **Expected markers**: a map marker passed without a fix; seen within 0.5 m and refused,
  the map or the estimate is wrong (degraded at once, lost when already degraded); not
  seen, degraded (the accuracy is not assured over two marker spacings), lost at 3 in a
  row, or at once when the doubt is not that of misses alone (another test degraded the
  chair, or a fix of the row was not consistent). Degraded as well at 2 markers in a row
  without a *consistent* fix: a fix accepted with d² above ``consistent_level`` moves
  the estimate without vouching for it, so it counts in that row instead of ending it
  (a row that ends in a miss is reported as ``marker-not-detected``, its reason giving
  both counts). One consistent fix between misses neither recovers nor loses the chair:
  a miss at every other marker keeps it degraded.
* **Windowed NIS** over the last fixes.

Every decision is an :class:`IntegrityEvent`; the chair's :class:`NavState` is OK,
DEGRADED or LOST, back to OK after ``recover_fixes`` consistent fixes (the run's worst
is kept). Thresholds are false-alarm probabilities (:class:`IntegrityParameters`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from scipy.stats import chi2

__all__ = ["NavState", "IntegrityParameters", "IntegrityEvent", "HeadingRateMonitor"]


class NavState(IntEnum):
    """Navigation state of one chair (ordered: worse is larger)."""

    OK = 0
    DEGRADED = 1
    LOST = 2

    @property
    def label(self) -> str:
        """``"ok"``, ``"degraded"`` or ``"lost"``."""
        return self.name.lower()

    @classmethod
    def from_label(cls, label: str) -> NavState:
        """The state called ``label`` (``"ok"``, ``"degraded"``, ``"lost"``).

        Parameters
        ----------
        label : str
            One of the labels.
        """
        return cls[label.upper()]


@dataclass(frozen=True)
class IntegrityParameters:
    """Thresholds of the integrity tests (module notes), given as false-alarm
    probabilities; the χ² values are the properties (:attr:`rate_threshold`, …).

    Parameters
    ----------
    rate_alpha : float
        Heading-rate window test: false-alarm probability per window position (χ²₁;
        1e-6: 23.9).
    rate_windows : tuple of int
        Window lengths of the heading-rate test, controller periods (20, 40, 80).
    rate_lag : int
        The monitor's baseline learns only periods older than this, controller periods
        (80 = 4 s; at least the longest window).
    rate_outlier_z : float
        A period whose own normalised residual exceeds this is a wheel-slip outlier,
        left out of the windows.
    gyro_alpha : float
        Gyro-change hypothesis at a marker: false-alarm probability (GLR, χ²₁; 10.8).
    suspect_alpha : float
        A gyro change *suspected*: the same GLR above χ²₁(1 − this) (1e-2: 6.63), with
        d²(â) ≤ 9.21 and the encoders agreeing as for the re-estimate, degrades the
        navigation without re-estimating (``gyro-suspect``): the evidence that the
        accuracy is in doubt, not yet enough to change the state; only the gyro bias
        and scale variances grow by one step (``gyro_bias_step``, ``gyro_scale_step``),
        the uncertainty of the change. At least ``gyro_alpha``.
    gyro_test_probability : float
        An accepted fix with d² above χ²₂ of this (0.95: 5.99) is tested against the
        gyro-change hypothesis and the encoder branch too, not only rejected ones.
    heading_disagreement : bool
        A fix that fits badly (d² above χ²₂(``gyro_test_probability``)) after a
        heading-rate alarm since the last fix, and that neither a gyro change nor the
        encoder branch explains, degrades the navigation (``heading-disagreement``;
        True): the gyro and the encoders disagreed and the markers confirm that one of
        them changed — a wheel-radius step shows so, as the encoders' heading is the one
        that is wrong. The wheel calibration's variances then grow by the square of
        ``wheel_step``, the uncertainty of the change, so that the next markers can
        re-estimate it.
    wheel_step : float
        Size of the wheel-radius change a heading disagreement allows for, per wheel
        (0.02; the calibration prior is 0.03).
    gyro_bias_step : float
        Size of the gyro bias change the hypothesis allows for, rad/s (1 °/s).
    gyro_scale_step : float
        Size of the scale-factor change it allows for (0.05).
    gyro_agree_z : float
        Least |z| of the encoders' discrepancy since the last fix, with the sign the
        gyro change implies, for the hypothesis to be accepted (2); also the least |z|
        for the encoder branch's switch to re-estimate the bias from it.
    gyro_max_factor : float
        Largest fitted factor on the change's covariance (1: at most one step each).
    encoder_branch : bool
        Run the encoders-only filter beside the gyro one and let the markers choose it
        (True). Off saves its CPU (about a third of the monitor's) and loses most of
        what it brings on gyro faults (docs/sphinx/navigation.md).
    branch_alpha : float
        The branch replaces the gyro heading when the markers' 2 × log-likelihood ratio
        for it exceeds χ²₁ of 1 − this (10.8).
    branch_min_gap : float
        ... and the two headings differ by at least this, rad (0.02; a displaced marker
        makes the branch fit with gaps of 0.010–0.017 rad, gyro faults show 0.02–0.07).
    branch_max_along_std : float
        ... and the branch's along-track spread at the detection is at most this, m
        (0.1; after a long gap without fixes it lets a false marker fit).
    exclude_alpha : float
        Marker exclusion: false-alarm probability per test (χ²₂; 13.8).
    exclude_window : float
        How long after a fix a later detection may exclude its marker, s (15).
    nis_window : int
        Windowed NIS over this many accepted fixes, χ² with 2n degrees of freedom (3).
    nis_alpha : float
        Its false-alarm probability (1e-3: 22.5).
    consistent_probability : float
        A fix with d² ≤ χ²₂ of this (0.99: 9.21) counts as consistent (for recovery).
    inconsistent_distance : float
        A rejected detection within this of a map marker's predicted place, m, is that
        marker seen and refused (0.5, the lost bound).
    recover_fixes : int
        Consecutive consistent fixes that end a degradation (2).
    degraded_misses : int
        Consecutive expected markers passed unseen that degrade (1). After one, the last
        consistent fix is two marker spacings back (10 m, 7–10 s at the speeds here): a
        gyro bias step of 0.5 °/s that no fix has shown yet grows to ½ b v t² ≈
        0.2–0.4 m over such a gap, beyond the 0.15 m bound (over one spacing, ≈ 0.1 m),
        so the accuracy is no longer assured. The price,
        measured: 5–11 % of fault-free runs on routes of 5–8 markers meet a random miss
        of the ruler (2 %) and are flagged (docs/sphinx/navigation.md); 2 restores the
        previous behaviour.
    degraded_unconfirmed : int
        Consecutive expected markers without a *consistent* fix that degrade (2): a
        marker passed unseen counts, and so does one whose fix was accepted with d²
        above :attr:`consistent_level` (or repaired) — a fix that moves the estimate
        without vouching for it. Only a consistent fix ends the count.
    lost_misses : int
        Consecutive expected markers without a fix that mean lost (3). A chair degraded
        by another test, or after a fix of the row that was not consistent, is lost at
        the next miss; degraded by misses alone, at this many in a row.
    lost_sigma : float
        The informational ``uncertain`` event when this many σ of the lateral position
        at the bar exceed the ruler's half-length (3).
    """

    rate_alpha: float = 1e-6
    rate_windows: tuple[int, ...] = (20, 40, 80)
    rate_lag: int = 80
    rate_outlier_z: float = 3.0
    gyro_alpha: float = 1e-3
    suspect_alpha: float = 1e-2
    gyro_test_probability: float = 0.95
    heading_disagreement: bool = True
    wheel_step: float = 0.02
    gyro_bias_step: float = math.radians(1.0)
    gyro_scale_step: float = 0.05
    gyro_agree_z: float = 2.0
    gyro_max_factor: float = 1.0
    encoder_branch: bool = True
    branch_alpha: float = 1e-3
    branch_min_gap: float = 0.02
    branch_max_along_std: float = 0.1
    exclude_alpha: float = 1e-3
    exclude_window: float = 15.0
    nis_window: int = 3
    nis_alpha: float = 1e-3
    consistent_probability: float = 0.99
    inconsistent_distance: float = 0.5
    recover_fixes: int = 2
    degraded_misses: int = 1
    degraded_unconfirmed: int = 2
    lost_misses: int = 3
    lost_sigma: float = 3.0

    def __post_init__(self) -> None:
        for name in ("rate_alpha", "gyro_alpha", "suspect_alpha", "branch_alpha",
                     "exclude_alpha", "nis_alpha", "gyro_test_probability",
                     "consistent_probability"):  # fmt: skip
            v = getattr(self, name)
            if not 0.0 < v < 1.0:
                raise ValueError(f"{name} must be a probability in (0, 1), got {v!r}")
        if self.suspect_alpha < self.gyro_alpha:
            raise ValueError(
                f"suspect_alpha ({self.suspect_alpha}) must be at least gyro_alpha "
                f"({self.gyro_alpha}): a suspicion needs less evidence than a re-estimate"
            )
        for name in ("gyro_bias_step", "gyro_scale_step", "wheel_step", "gyro_max_factor",
                     "gyro_agree_z", "branch_max_along_std", "exclude_window",
                     "inconsistent_distance", "lost_sigma", "rate_outlier_z"):  # fmt: skip
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        if not (math.isfinite(self.branch_min_gap) and self.branch_min_gap >= 0.0):
            raise ValueError(f"branch_min_gap must be >= 0 rad, got {self.branch_min_gap!r}")
        windows = tuple(int(w) for w in self.rate_windows)
        if not windows or min(windows) < 2 or max(windows) > 10_000:
            raise ValueError(f"rate_windows must be 2 to 10000 periods, got {self.rate_windows!r}")
        object.__setattr__(self, "rate_windows", windows)
        if not max(windows) <= self.rate_lag <= 10_000:
            raise ValueError(
                f"rate_lag must be from the longest window to 10000, got {self.rate_lag}"
            )
        for name in ("nis_window", "recover_fixes", "degraded_misses", "degraded_unconfirmed",
                     "lost_misses"):  # fmt: skip
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        if self.lost_misses <= self.degraded_misses:
            raise ValueError(
                f"lost_misses ({self.lost_misses}) must exceed degraded_misses "
                f"({self.degraded_misses})"
            )

    @functools.cached_property
    def rate_threshold(self) -> float:
        """χ²₁(1 − ``rate_alpha``) of the heading-rate windows."""
        return float(chi2.ppf(1.0 - self.rate_alpha, 1))

    @functools.cached_property
    def branch_threshold(self) -> float:
        """χ²₁(1 − ``branch_alpha``) of the encoder branch's likelihood ratio."""
        return float(chi2.ppf(1.0 - self.branch_alpha, 1))

    @functools.cached_property
    def gyro_test_level(self) -> float:
        """χ²₂(``gyro_test_probability``): accepted fixes above it are tested too."""
        return float(chi2.ppf(self.gyro_test_probability, 2))

    @functools.cached_property
    def gyro_threshold(self) -> float:
        """χ²₁(1 − ``gyro_alpha``) of the gyro-change GLR."""
        return float(chi2.ppf(1.0 - self.gyro_alpha, 1))

    @functools.cached_property
    def suspect_threshold(self) -> float:
        """χ²₁(1 − ``suspect_alpha``) of the gyro-change GLR for a suspicion."""
        return float(chi2.ppf(1.0 - self.suspect_alpha, 1))

    @functools.cached_property
    def exclude_threshold(self) -> float:
        """χ²₂(1 − ``exclude_alpha``) of the marker exclusion."""
        return float(chi2.ppf(1.0 - self.exclude_alpha, 2))

    @functools.cached_property
    def nis_threshold(self) -> float:
        """χ² with 2 ``nis_window`` degrees of freedom at 1 − ``nis_alpha``."""
        return float(chi2.ppf(1.0 - self.nis_alpha, 2 * self.nis_window))

    @functools.cached_property
    def consistent_level(self) -> float:
        """χ²₂(``consistent_probability``): a fix below it is consistent."""
        return float(chi2.ppf(self.consistent_probability, 2))

    def as_dict(self) -> dict:
        """Plain-JSON form: every parameter and the χ² values used."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["rate_windows"] = list(self.rate_windows)
        out.update(
            rate_chi2=self.rate_threshold, gyro_chi2=self.gyro_threshold,
            suspect_chi2=self.suspect_threshold, branch_chi2=self.branch_threshold,
            exclude_chi2=self.exclude_threshold,
            nis_chi2=self.nis_threshold, consistent_chi2=self.consistent_level,
        )  # fmt: skip
        return out


@dataclass(frozen=True)
class IntegrityEvent:
    """One integrity decision.

    Attributes
    ----------
    t : float
        When, s (the filter's clock, the simulation's time).
    run : int
        The chair of the batch.
    state : NavState
        The chair's state after the decision.
    code : str
        What happened: ``gyro-fault``, ``gyro-suspect``, ``heading-disagreement``,
        ``marker-excluded``, ``marker-inconsistent``, ``marker-not-detected``, ``nis``,
        ``no-consistent-fix``, ``recovered``, ``rate-alarm``, ``uncertain``.
    reason : str
        One line saying why, with the statistic and its threshold.
    marker : int
        The map marker concerned (−1: none).
    level : NavState
        What this decision itself says (``ok`` for a note such as ``rate-alarm`` or
        ``uncertain``, whatever state the chair was already in); ``state`` is at least
        this.
    """

    t: float
    run: int
    state: NavState
    code: str
    reason: str
    marker: int = -1
    level: NavState = NavState.OK

    def as_dict(self) -> dict:
        """Plain-JSON form."""
        return {"t_s": self.t, "state": self.state.label, "level": self.level.label,
                "code": self.code, "reason": self.reason, "marker": self.marker}  # fmt: skip


class HeadingRateMonitor:
    r"""Gyro/odometry heading-rate consistency, vectorised over B chairs.

    r_k = g_k − (d_R − d_L)/L = φ_kᵀβ + e_k, φ_k = (Δt, ds_k/L, g_k) (gyro bias, radius
    difference, gyro scale minus track error), var e_k = N²Δt + σ_w² (|d_R| + |d_L|)/L².
    β is a random walk tracked by a 3-state Kalman filter fed with the periods older than
    the longest window (so a step is tested before the baseline absorbs it); σ_w² (slip
    per metre) is estimated online (winsorised EWMA). For each window of the last n
    periods T_n = (Σr − (Σφ)ᵀβ̂)² / ((Σφ)ᵀP(Σφ) + N²ΣΔt + σ_w² Σ(|d_R|+|d_L|)/L²) ~ χ²₁.
    Periods with |z| > ``outlier_z`` (slip) are left out. Cumulative sums give the
    discrepancy since any instant (:meth:`mark`, :meth:`since`). It uses only the raw
    sensors, never the filter's state.

    Parameters
    ----------
    batch : int
        Chairs B.
    noise_density : float
        The gyro's angle random walk N, rad/√s.
    track_m : float
        Nominal track L, m.
    bias_prior : float
        Prior std of the gyro bias, rad/s.
    diff_prior, scale_prior : float
        Prior std of the radius difference and of the gyro scale minus track error
        (0.03 each).
    bias_walk : float
        The gyro bias's random walk, rad/s/√s.
    diff_walk : float
        Random walk of the two geometry coefficients per metre, 1/m (1e-7).
    windows : tuple of int
        Window lengths, periods.
    threshold : float, optional
        Alarm level on T (default χ²₁(1 − 1e-6)).
    outlier_z : float
        A period beyond this many σ is a slip outlier.
    wheel_var0 : float
        Initial slip variance per metre, m²/m (5e-6).
    var_tau : float
        Time constant of its online estimate, s (10).
    lag : int, optional
        Periods between a period and its use by the baseline (default the longest
        window).
    """

    def __init__(self, batch, *, noise_density, track_m, bias_prior, diff_prior=0.03,
                 scale_prior=0.03, bias_walk=2e-5, diff_walk=1e-7, windows=(20, 40, 80),
                 threshold=None, outlier_z=4.0, wheel_var0=5e-6, var_tau=10.0,
                 lag=None):  # fmt: skip
        self.N2 = noise_density**2
        self.L = track_m
        self.P0 = np.diag([bias_prior**2, diff_prior**2, scale_prior**2])
        self.P = np.broadcast_to(self.P0, (batch, 3, 3)).copy()
        self.beta = np.zeros((batch, 3))
        self.qb, self.qd = bias_walk**2, diff_walk
        self.windows = tuple(sorted(windows))
        self.lag = self.windows[-1] if lag is None else max(int(lag), self.windows[-1])
        self.thr = float(chi2.ppf(1.0 - 1e-6, 1)) if threshold is None else threshold
        self.z_out = outlier_z
        self.sw = np.full(batch, wheel_var0)
        self.var_tau = var_tau
        self.B = batch
        self.buf: list = []
        self.outliers = np.zeros(batch, dtype=int)
        self.since_restart = np.zeros(batch, dtype=int)
        self.t = 0.0
        self.tmax = np.zeros(batch)
        # cumulative sums (r, φ₀, φ₁, φ₂, wf, Δt) of the non-outlier periods, and marks
        self.cum = np.zeros((batch, 6))
        self.marked = np.zeros((batch, 6))
        self.marked_beta = np.zeros((batch, 3))
        self.marked_P = np.broadcast_to(self.P0, (batch, 3, 3)).copy()
        self.marked2, self.marked2_beta = self.marked.copy(), self.marked_beta.copy()
        self.marked2_P = self.marked_P.copy()
        self._cum0 = np.zeros((batch, 6))

    def _q(self, dt, ds):
        q = np.zeros(ds.shape + (3, 3))
        q[:, 0, 0] = self.qb * dt
        q[:, 1, 1] = q[:, 2, 2] = self.qd * np.abs(ds)
        return q

    def _baseline(self, r, phi, wf, dt, ds, mask):
        P = self.P + self._q(dt, ds)
        sig2 = self.N2 * dt + self.sw * wf
        Pphi = np.einsum("bij,bj->bi", P, phi)
        S = np.einsum("bi,bi->b", phi, Pphi) + sig2
        eps = r - np.einsum("bi,bi->b", phi, self.beta)
        ok = mask & (eps**2 <= self.z_out**2 * S)
        K = Pphi / S[:, None]
        Pn = P - K[:, :, None] * Pphi[:, None, :]
        Pn = 0.5 * (Pn + np.swapaxes(Pn, 1, 2))
        self.P = np.where(mask[:, None, None], np.where(ok[:, None, None], Pn, P), self.P)
        self.beta = np.where(ok[:, None], self.beta + K * eps[:, None], self.beta)
        a = min(1.0, dt / self.var_tau)
        excess = np.minimum(eps**2, 9.0 * S) - (S - self.sw * wf)
        est = np.maximum(excess, 0.0) / np.maximum(wf, 1e-12)
        upd = ok & (wf > 1e-6)
        self.sw = np.maximum(np.where(upd, (1 - a) * self.sw + a * est, self.sw), 1e-8)

    def _plag(self, dt):
        return self.P + self._q(dt * len(self.buf), np.zeros(self.B))

    def step(
        self, d_right: np.ndarray, d_left: np.ndarray, gyro: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One period: feed it, test the windows.

        Parameters
        ----------
        d_right, d_left : numpy.ndarray, shape (B,)
            The period's wheel travels from the encoders, m.
        gyro : numpy.ndarray, shape (B,)
            The gyro's integrated output over the period, rad.
        dt : float
            The period, s.

        Returns
        -------
        alarm, T, discrepancy, window : numpy.ndarray, shape (B,)
            Whether T exceeds the threshold, the largest T over the windows, that
            window's discrepancy (rad) and its length (s).
        """
        L = self.L
        ds = 0.5 * (d_right + d_left)
        r = gyro - (d_right - d_left) / L
        phi = np.stack([np.full_like(ds, dt), ds / L, gyro], axis=1)
        wf = (np.abs(d_right) + np.abs(d_left)) / L**2
        P_lag = self._plag(dt)
        s2 = np.einsum("bi,bij,bj->b", phi, P_lag, phi) + self.N2 * dt + self.sw * wf
        eps = r - np.einsum("bi,bi->b", phi, self.beta)
        out = eps**2 > self.z_out**2 * s2
        self.outliers += out
        keep = ~out
        self.cum = self.cum + np.where(
            keep[:, None], np.column_stack([r, phi, wf, np.full_like(r, dt)]), 0.0
        )
        self.buf.append([r, phi, wf, dt, ds, out, np.ones(self.B, bool), self.cum.copy()])
        if len(self.buf) > self.lag:
            r0, phi0, wf0, dt0, ds0, _, fresh, self._cum0 = self.buf.pop(0)
            self._baseline(r0, phi0, wf0, dt0, ds0, fresh)
        self.since_restart += 1
        self.t += dt
        best_T = np.zeros(self.B)
        best_D = np.zeros(self.B)
        best_w = np.zeros(self.B)
        self.window_z = {}
        P_lag = self._plag(dt)
        nbuf = len(self.buf)
        for n in self.windows:  # window sums from the cumulative sums, O(1) each
            if n > nbuf:
                break
            prev = self.buf[nbuf - n - 1][7] if n < nbuf else self._cum0
            d = self.cum - prev
            D = d[:, 0] - np.einsum("bi,bi->b", d[:, 1:4], self.beta)
            V = (np.einsum("bi,bij,bj->b", d[:, 1:4], P_lag, d[:, 1:4]) + self.N2 * d[:, 5]
                 + self.sw * d[:, 4])  # fmt: skip
            T = np.where(self.since_restart >= n, D**2 / np.maximum(V, 1e-30), 0.0)
            self.window_z[n] = np.where(
                self.since_restart >= n, D / np.sqrt(np.maximum(V, 1e-30)), 0.0
            )
            better = T > best_T
            best_T = np.where(better, T, best_T)
            best_D = np.where(better, D, best_D)
            best_w = np.where(better, d[:, 5], best_w)
        self.tmax = np.maximum(self.tmax, best_T)
        return best_T > self.thr, best_T, best_D, best_w

    def restart(self, which: np.ndarray) -> None:
        """After an alarm or a re-estimate: windows restart, the baseline re-learns (its
        covariance widened by its prior, the lagged periods fed in at once).

        Parameters
        ----------
        which : numpy.ndarray of bool, shape (B,)
            The chairs to restart.
        """
        self.since_restart[which] = 0
        self.P[which] = self.P[which] + self.P0
        for item in self.buf:
            r0, phi0, wf0, dt0, ds0, _, fresh, _ = item
            self._baseline(r0, phi0, wf0, dt0, ds0, which & fresh)
            item[6] = fresh & ~which

    def mark(self, which: np.ndarray) -> None:
        """Remember the sums and the baseline now (at a fix) for :meth:`since`; the
        previous mark becomes the second one.

        Parameters
        ----------
        which : numpy.ndarray of bool, shape (B,)
            The chairs that had a fix.
        """
        # the previous mark becomes the second one (a change before the last fix)
        self.marked2 = np.where(which[:, None], self.marked, self.marked2)
        self.marked2_beta = np.where(which[:, None], self.marked_beta, self.marked2_beta)
        self.marked2_P = np.where(which[:, None, None], self.marked_P, self.marked2_P)
        self.marked = np.where(which[:, None], self.cum, self.marked)
        # the baseline as it is now: a later restart must not absorb the evidence since
        self.marked_beta = np.where(which[:, None], self.beta, self.marked_beta)
        self.marked_P = np.where(which[:, None, None], self.P, self.marked_P)

    def since(self, back: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Discrepancy since the last (``back`` = 1) or the previous (2) :meth:`mark`,
        against the baseline frozen at that mark.

        Parameters
        ----------
        back : int
            1 or 2.

        Returns
        -------
        D, z, dT, sum_g : numpy.ndarray, shape (B,)
            The discrepancy (rad), D/√V, the time since (s) and the gyro's integrated
            output since (rad).
        """
        mk, beta, P = ((self.marked, self.marked_beta, self.marked_P) if back == 1 else
                       (self.marked2, self.marked2_beta, self.marked2_P))  # fmt: skip
        d = self.cum - mk
        D = d[:, 0] - np.einsum("bi,bi->b", d[:, 1:4], beta)
        V = (np.einsum("bi,bij,bj->b", d[:, 1:4], P, d[:, 1:4]) + self.N2 * d[:, 5]
             + self.sw * d[:, 4])  # fmt: skip
        return D, D / np.sqrt(np.maximum(V, 1e-30)), d[:, 5], d[:, 3]
