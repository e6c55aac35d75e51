r"""Navigation integrity of the marker EKF (issue 24): states, tests, heading-rate monitor.

The filter (:class:`smc.ekf.MarkerEKF`) runs these tests on what a real chair has — the
ruler's detections, the encoders and the gyro — never on the simulated truth:

* **Gyro/odometry heading-rate consistency** (:class:`HeadingRateMonitor`, with a gyro):
  per period r_k = g_k − (d_R − d_L)/L against a lagged baseline; window tests χ²₁.
* **Gyro-fault hypothesis at a marker**: a detection the gate rejects is tested against
  the prior widened by an unknown gyro bias/scale change since the last fix
  (generalised likelihood ratio, one free factor, χ²₁), accepted only if the encoders
  agree (the discrepancy since the last fix has the sign the correction implies).
* **Marker exclusion**: a detection inconsistent with the last fix but consistent with
  the state without it (replayed from that fix's prior) shows the last fix's marker is
  displaced: T = d²_fix + d²_new − d²_new|without > χ²₂(1 − α) excludes it for the run.
* **Expected markers**: a map marker the estimate passed under the bar without a
  detection of it within ``missed_after`` is "not detected"; consecutive ones degrade.
* **Position uncertainty**: 3σ of the position beyond the ruler's half-length: lost.

Every decision is an :class:`IntegrityEvent`; the chair's :class:`NavState` is the worst
unresolved one (OK → DEGRADED → LOST; back to OK after ``recover_fixes`` consistent fixes).
"""

from __future__ import annotations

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
    """Thresholds of the integrity tests (false-alarm probabilities, not raw values).

    Parameters
    ----------
    rate_alpha : float
        Heading-rate window test: false-alarm probability per window position (χ²₁).
    rate_windows : tuple of int
        Window lengths of the heading-rate test, controller periods.
    rate_outlier_z : float
        A period whose own normalised residual exceeds this is a wheel-slip outlier.
    gyro_alpha : float
        Gyro-fault hypothesis at a marker: false-alarm probability (GLR, χ²₁).
    gyro_bias_step : float
        Scale of the bias change the hypothesis widens by, rad/s (the factor is fitted).
    gyro_scale_step : float
        Scale of the scale-factor change it widens by (relative).
    gyro_agree_z : float
        Least |z| of the encoders' discrepancy since the last fix, with the sign the
        gyro correction implies, for the hypothesis to be accepted.
    exclude_alpha : float
        Marker exclusion: false-alarm probability per test (χ²₂).
    exclude_window : float
        How long after a fix a later detection may exclude its marker, s.
    nis_window : int
        Windowed NIS over this many accepted fixes, χ²_{2n}.
    nis_alpha : float
        Its false-alarm probability.
    consistent_probability : float
        A fix with d² ≤ χ²₂(p) counts as consistent (for recovery).
    recover_fixes : int
        Consecutive consistent fixes that end a degradation.
    degraded_misses : int
        Consecutive expected markers not detected that degrade.
    lost_misses : int
        Consecutive expected markers not detected that mean lost.
    lost_sigma : float
        Lost when this many σ of the position exceed the ruler's half-length.
    """

    rate_alpha: float = 1e-6
    rate_windows: tuple[int, ...] = (20, 40, 80)
    rate_lag: int = 80
    rate_outlier_z: float = 3.0
    gyro_alpha: float = 1e-3
    gyro_test_probability: float = 0.95
    gyro_bias_step: float = math.radians(1.0)
    gyro_scale_step: float = 0.05
    gyro_agree_z: float = 2.0
    gyro_max_factor: float = 1.0
    encoder_branch: bool = True
    branch_alpha: float = 1e-3
    branch_min_gap: float = 0.02
    branch_max_along_std: float = 0.1
    branch_bias_from_encoders: bool = True
    exclude_alpha: float = 1e-3
    exclude_window: float = 15.0
    nis_window: int = 3
    nis_alpha: float = 1e-3
    consistent_probability: float = 0.99
    inconsistent_distance: float = 0.5
    recover_fixes: int = 2
    degraded_misses: int = 2
    lost_misses: int = 3
    lost_sigma: float = 3.0

    @property
    def rate_threshold(self) -> float:
        return float(chi2.ppf(1.0 - self.rate_alpha, 1))

    @property
    def branch_threshold(self) -> float:
        return float(chi2.ppf(1.0 - self.branch_alpha, 1))

    @property
    def gyro_test_level(self) -> float:
        return float(chi2.ppf(self.gyro_test_probability, 2))

    @property
    def gyro_threshold(self) -> float:
        return float(chi2.ppf(1.0 - self.gyro_alpha, 1))

    @property
    def exclude_threshold(self) -> float:
        return float(chi2.ppf(1.0 - self.exclude_alpha, 2))

    @property
    def nis_threshold(self) -> float:
        return float(chi2.ppf(1.0 - self.nis_alpha, 2 * self.nis_window))

    @property
    def consistent_level(self) -> float:
        return float(chi2.ppf(self.consistent_probability, 2))

    def as_dict(self) -> dict:
        return {
            "rate_alpha": self.rate_alpha, "rate_chi2": self.rate_threshold,
            "rate_windows": list(self.rate_windows), "gyro_alpha": self.gyro_alpha,
            "gyro_chi2": self.gyro_threshold, "exclude_alpha": self.exclude_alpha,
            "exclude_chi2": self.exclude_threshold, "nis_window": self.nis_window,
            "nis_chi2": self.nis_threshold, "recover_fixes": self.recover_fixes,
            "degraded_misses": self.degraded_misses, "lost_misses": self.lost_misses,
            "lost_sigma": self.lost_sigma,
        }  # fmt: skip


@dataclass(frozen=True)
class IntegrityEvent:
    """One integrity decision: time (s), chair, the state after it, a code and a reason."""

    t: float
    run: int
    state: NavState
    code: str
    reason: str
    marker: int = -1

    def as_dict(self) -> dict:
        return {"t_s": self.t, "state": self.state.label, "code": self.code,
                "reason": self.reason, "marker": self.marker}  # fmt: skip


class HeadingRateMonitor:
    r"""Gyro/odometry heading-rate consistency, vectorised over B chairs.

    r_k = g_k − (d_R − d_L)/L = φ_kᵀβ + e_k, φ_k = (Δt, ds_k/L, g_k) (gyro bias, radius
    difference, gyro scale minus track error), var e_k = N²Δt + σ_w² (|d_R| + |d_L|)/L².
    β is a random walk tracked by a 3-state Kalman filter fed with the periods older than
    the longest window (so a step is tested before the baseline absorbs it); σ_w² (slip
    per metre) is estimated online (winsorised EWMA). For each window of the last n
    periods T_n = (Σr − (Σφ)ᵀβ̂)² / ((Σφ)ᵀP(Σφ) + N²ΣΔt + σ_w² Σ(|d_R|+|d_L|)/L²) ~ χ²₁.
    Periods with |z| > ``outlier_z`` (slip) are left out. Cumulative sums give the
    discrepancy since any instant (:meth:`mark`, :meth:`since`).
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

    def step(self, d_right, d_left, gyro, dt):
        """One period; returns (alarm (B,), best T (B,), discrepancy (B,) rad, window s (B,))."""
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
            self.window_z[n] = np.where(self.since_restart >= n, D / np.sqrt(np.maximum(V, 1e-30)), 0.0)
            better = T > best_T
            best_T = np.where(better, T, best_T)
            best_D = np.where(better, D, best_D)
            best_w = np.where(better, d[:, 5], best_w)
        self.tmax = np.maximum(self.tmax, best_T)
        return best_T > self.thr, best_T, best_D, best_w

    def restart(self, which):
        """After an alarm or a re-estimate: windows restart, the baseline re-learns (its
        covariance widened by its prior, the lagged periods fed in at once)."""
        self.since_restart[which] = 0
        self.P[which] = self.P[which] + self.P0
        for item in self.buf:
            r0, phi0, wf0, dt0, ds0, _, fresh, _ = item
            self._baseline(r0, phi0, wf0, dt0, ds0, which & fresh)
            item[6] = fresh & ~which

    def mark(self, which):
        """Remember the sums now (at a fix) for :meth:`since`."""
        # the previous mark becomes the second one (a change before the last fix)
        self.marked2 = np.where(which[:, None], self.marked, self.marked2)
        self.marked2_beta = np.where(which[:, None], self.marked_beta, self.marked2_beta)
        self.marked2_P = np.where(which[:, None, None], self.marked_P, self.marked2_P)
        self.marked = np.where(which[:, None], self.cum, self.marked)
        # the baseline as it is now: a later restart must not absorb the evidence since
        self.marked_beta = np.where(which[:, None], self.beta, self.marked_beta)
        self.marked_P = np.where(which[:, None, None], self.P, self.marked_P)

    def since(self, back=1):
        """Discrepancy since the last (``back`` = 1) or the previous (2) :meth:`mark`:
        (D rad, z = D/√V, ΔT s, Σg rad)."""
        mk, beta, P = ((self.marked, self.marked_beta, self.marked_P) if back == 1 else
                       (self.marked2, self.marked2_beta, self.marked2_P))  # fmt: skip
        d = self.cum - mk
        D = d[:, 0] - np.einsum("bi,bi->b", d[:, 1:4], beta)
        V = (np.einsum("bi,bij,bj->b", d[:, 1:4], P, d[:, 1:4]) + self.N2 * d[:, 5]
             + self.sw * d[:, 4])  # fmt: skip
        return D, D / np.sqrt(np.maximum(V, 1e-30)), d[:, 5], d[:, 3]
