r"""Extended Kalman filter on (x, y, θ) fusing odometry with magnetic-marker detections.

State and prediction
--------------------
The state is the axle-centre pose ``q = (x, y, θ)`` (m, m, rad) with covariance P, for
each of B chairs. Every controller period the odometric wheel travels (d_R, d_L) move
it along the arc ds = (d_R + d_L)/2, dθ = (d_R − d_L)/L (:func:`~smc.odometry.arc_step`):

    q⁺ = f(q, u),   P⁺ = F P Fᵀ + W Σ_u Wᵀ + diag(0, 0, k_θ |dθ|)

with F = ∂f/∂q (:func:`~smc.odometry.arc_step_jacobian`), W = ∂f/∂(ds, dθ)
(:func:`arc_step_input_jacobian`) and Σ_u the covariance of (ds, dθ) from independent
wheel-travel errors of variance k_w |d_w| each (a random walk per metre driven) plus a
heading random walk k_h |ds| on dθ; k_θ |dθ| covers the track-width error.

The heading walk is what slip bursts add: a burst (loss ε of one wheel's ground travel
for τ seconds, the encoder still counting) turns the chair by ε v τ / L and moves it
back by only half that times L/2 — the burst is mostly a heading jump. At a rate r per
second per wheel, speed v, the heading variance per metre is 2 (r/v)(ε v τ/L)²; for the
issue's 5 % bursts of 0.5 s at 0.1 per s, v ≈ 0.9 m/s: 2 · 0.11 · 0.037² ≈ 3e-4 rad²/m,
the default ``heading_walk`` of the calibrating filter. It widens the lateral and
heading uncertainty between markers but hardly the along-track one on straights, which
is what rejects false markers (their ℓ-innovation is metres).

Measurement
-----------
A ruler detection reports the lateral position z_λ of a marker along the bar and, on
the ruler's sampling grid, how long ago it crossed the bar (``age``). The crossing
happened a fraction b = (age + resolution/2)/Ts of the last period ago, so the pose at
the crossing is the current state moved *back* along the last odometric arc,

    q_c = f(q, (−b ds, −b dθ))        (exactly inverts the forward arc step).

At that instant the marker was on the bar: its ruler-frame coordinates (see
:mod:`smc.msr`) were ℓ = 0 and λ = z_λ. Both are used, z = (0, z_λ), with

    h(q) = (ℓ(q_c), λ(q_c)),
    ℓ = cos θ_c (mx − x_c) + sin θ_c (my − y_c) − d,
    λ = −sin θ_c (mx − x_c) + cos θ_c (my − y_c),

    ∂(ℓ, λ)/∂q_c = [[−cos θ_c, −sin θ_c,  λ      ],
                    [ sin θ_c, −cos θ_c, −(ℓ + d)]],

    H = ∂h/∂q = ∂(ℓ, λ)/∂q_c · ∂q_c/∂q        (∂q_c/∂q = arc_step_jacobian(θ, −b ds, −b dθ)).

The longitudinal pseudo-measurement ℓ = 0 is what corrects the along-track error
(the jumps of x_e in Fig. 13); its noise is the ruler's ``long_std`` plus the timing
uncertainty: b is uniform over ``resolution``/Ts, whose effect ∂h/∂b is added to R
(for both components). The lateral noise is ``noise_std² + pitch²/12``.

Online calibration
------------------
With ``EKFParameters.calibrate`` the state is augmented with (δ_R, δ_L, δ_T): the
prediction uses the calibrated travels d_w (1 + δ_w) and track L (1 + δ_T), so
ds = (d_R' + d_L')/2, dθ = (d_R' − d_L')/L' and

    ∂(ds, dθ)/∂(δ_R, δ_L, δ_T) = [[d_R/2, d_L/2, 0], [d_R/L', −d_L/L', −dθ/(1 + δ_T)]],

which enters F through W = ∂f/∂(ds, dθ); the calibration states are a random walk
(``calibration_walk`` per metre). They do not enter h directly (the back-step's
dependence on them over one period is neglected): they are observed through their
correlation with the pose built up while driving between markers.

Calibration is on by default (priors: next section). With the radius mismatch a state,
the travel noise only has to cover random slip: k_w = 5e-6 m²/m and k_θ = 2.5e-5
rad²/rad (the 3-state filter, ``calibrate=False``, keeps 2e-5 and 1e-4, whose random walk
must also cover the mismatch, and no heading walk). What the first marker can tell: its
single lateral reading, quantised to the sensor pitch (15 mm), is all the filter knows of
the radius difference until the second marker, so the error there is set by that reading
and by the prior (see the README and the next section).

Prior of the radius difference
------------------------------
δ_R and δ_L start with standard deviations σ_R = σ_L = 3 % (``calibration_std``), so the
common scale (δ_R + δ_L)/2 — the +2 % of both tyres, which the longitudinal ℓ of every
marker observes — is found from the first markers. Their *difference* Δδ = δ_R − δ_L
gets a prior of its own, σ_Δ = ``radius_difference_std`` = 1.5 %, by correlating them:

    Σ_RL = [[σ_R², ρ σ_R σ_L], [ρ σ_R σ_L, σ_L²]],   ρ = (σ_R² + σ_L² − σ_Δ²) / (2 σ_R σ_L)

(0.875 by default; the common scale keeps a std of 2.9 %). The reason is what the first
marker can tell. Over the s metres from the start (the heading known), a radius
difference turns the chair by κ = Δδ/L per metre and puts the marker at

    λ_Δ = κ (s²/2 + d s)

on the bar (d = ruler offset), while a slip burst at s_b — a heading jump j ≈ 0.04 rad
that the encoders do not see — puts it at λ_j = j (s − s_b + d). One lateral reading
cannot tell the two apart, and the filter splits it by the prior variances. At path1's
first marker (s ≈ 0.95 m, d = 0.55 m) the Δδ part of the lateral variance is
(σ_Δ/L · 0.97 m)², against ≈ 0.022² m² from the heading walk and the initial pose:
with independent 3 % priors (σ_Δ = 4.2 %, 0.066 m) ≈ 90 % of a burst's 3 cm offset was
learnt as Δδ ≈ 1.7 % (measured: 1.68 %). Dead reckoning on with that turns the chair by
0.025 rad/m: > 0.3 m (the bar's half-length) before the next marker 3.5 m on, and the
filter is lost — the measured cause of most lost runs under slip bursts. With
σ_Δ = 1.5 % (0.024 m) the share is ≈ 55 % (Δδ ≈ 1 %), ≈ 0.1 m at the next marker,
inside the bar, where the second reading corrects it. The cost: a true 2 % difference
is not all learnt at the first marker. Measured over 6 seeds × 10 runs per path (both
paths, 120 runs per case; lost = > 0.5 m): σ_Δ = 1.2 / 1.3 / 1.4 / **1.5** / 1.6 / 2 /
3 / 4.2 % lose 9 / 11 / 12 / **10** / 15 / 16 / 19 / 23 runs under 5 % slip bursts,
while under +2 % right radius 48 / 31 / 20 / **15** / 16 / 14 / 13 / 15 runs exceed
0.15 m (3–5 lost at every σ_Δ; at 1.5 % all 4 are runs in which the ruler missed a
marker). 1.5 % is the knee: nearly the radius accuracy of the wide prior with nearly
the slip robustness of the narrowest.

The track prior is 1.5 % (typical track errors are 1–4 % of an uncalibrated chair): a
burst in a turn is otherwise learnt as a track error in the same way.

Retraction
----------
A false marker that falls inside a true marker's gate just before it (the prior is
widest there) is accepted, and the true marker a moment later is rejected against the
moved estimate. Each chair therefore keeps the prior of its last accepted fix (state,
covariance) and the wheel travels since. When a detection within ``retract_window``
seconds is rejected, the travels are replayed from that prior (the same prediction) and
the detection gated against it. If it is associated with the same map marker, the two
detections compete for one marker under one prior, and their likelihood ratio is
exp((d²_fix − d²_new)/2) (same marker, nearly the same S):

* d²_new < d²_fix − 2 ln ρ (``retract_ratio`` ρ ≥ 1): the fix is retracted and the new
  detection applied to the replayed prior instead;
* |d²_new − d²_fix| ≤ 2 ln ρ: neither is trusted; the state is the replayed prior;
* otherwise the fix stands and the detection stays rejected.

The default ρ = 1 lets the better fit win. Measured: ρ = 20 (drop both when neither is
20 times likelier) changes nothing on path1/path2 but loses more A–L runs with 1 false
marker per metre, where a false detection often lands within 0.15 s and a few
centimetres of a true one while the calibration's 3 % scale prior still leaves the
along-track uncertainty at decimetres: the pair is then "ambiguous" and the true fix
was dropped.

:attr:`DetectionLog.retracted` marks retracted fixes.

Holding a fix
-------------
A retraction comes 0.1–0.2 s after the false fix it undoes, and for that time the
estimate — and the controller's error — had jumped by up to the bar's half-length. So
for ``fix_hold`` seconds after a fix (0.25 s by default when calibrating) the reported
pose (:attr:`MarkerEKF.pose`) is still the fix's prior dead-reckoned through the wheel
travels since, i.e. the estimate without the fix; the filter's own state has the fix
(later detections are gated against it, and may retract it). A false fix retracted
within the hold is never seen outside; a true one reaches the controller 0.25 s later
(12 cm of dead reckoning at 0.5 m/s). Only the latest fix is held: a second fix within
the hold (two detections accepted in one period, or markers closer than the hold)
releases the first one at once.

An *early* detection — ν_ℓ < 0: the prior put the marker |ν_ℓ| ahead of the bar — is
held longer, for fix_hold + |ν_ℓ|/v (v the odometric speed, at least 0.2 m/s; at most
``retract_window``): if it was a false marker before the true one, the true one comes
once the chair has covered about that distance, and retracts it within the hold. True
detections have |ν_ℓ| of a few centimetres (< 0.04 s more); after a missed marker, with
the along-track uncertainty at 0.3 m in a turn, a false marker 0.65 m early was accepted
and retracted 0.6 s later, after a 0.25 s hold had already reported it (A–L, seed 5:
0.77 m).

Adaptive process noise (opt-in, ``adapt_max`` > 1)
---------------------------------------------------
The heading part of the process noise accumulated since the last fix,
Q_t = Σ_k F…F W_k diag(0, σ²_dθ,k) W_kᵀ F…Fᵀ (the wheels' difference, i.e. what a burst
adds), is kept apart from P. When a detection's d² exceeds χ²₂(``adapt_probability``),
the prior P + (α − 1) Q_t is used with the least α ∈ [1, ``adapt_max``] that brings d²
down to that level (bisection on log α; d² decreases monotonically in α), associating
against P + (α_max − 1) Q_t when the plain gate rejects. It is armed only for a chair whose
estimate passed a map marker under the bar (predicted ℓ crossing 0 with |λ| within the
bar) without a fix from it for ``missed_after`` seconds, and disarmed by the next fix.
Off by default: measured, it did not lose fewer runs under slip bursts than the heading
walk alone, and with false markers at 1 per metre it accepted more of them.

Re-acquisition (``reacquire_after`` > 0, off by default): after that many consecutive
rejected detections the pose covariance is widened by ``reacquire_std`` and the detection
is gated again.

Gyro-aided heading (``gyro=``, :mod:`smc.gyro`)
-----------------------------------------------
Slip bursts and a radius difference are both errors of the *encoder* heading
(d_R − d_L)/L, and the first marker cannot tell them apart (above). With a yaw-rate
gyro the period's heading change comes from its integrated output g instead,

    dθ = (g − b Δt) / (1 + s),    ds = (d_R' + d_L')/2  (the wheels, calibrated),

with the gyro's bias b (rad/s) and scale-factor error s appended to the state
(priors ``gyro_bias_std`` and the gyro's ``scale_std``; b a random walk adding
σ_w² Δt per period, σ_w = ``bias_walk``). Then

    ∂dθ/∂b = −Δt/(1 + s),   ∂dθ/∂s = −dθ/(1 + s),   var(dθ) = N² Δt/(1 + s)²,

the wheels' dθ-rows of ∂(ds, dθ)/∂(δ_R, δ_L, δ_T) vanish, and k_θ and k_h (which model
the encoder heading) are not used: a slip burst now only shortens ds by ε v τ/2 (≈ 1 cm),
which the markers' ℓ corrects. δ_T then has no effect and stays at its prior; δ_R − δ_L
enters ds only in turns, weakly. The marker's h does not involve b and s: they are
observed, like the radii, through the heading's correlation with the lateral readings.

The bias prior is twice the gyro's ``bias_std`` by default. Measured over 6 seeds × 10
runs per path and case (480 runs, the no-fault case included;
``benchmarks/bench_ekf.py``): with the data sheet's σ_b itself, one run whose bias was
drawn 3.5 σ_b away learnt it too slowly, drifted 0.003 rad/s in heading, then had a
false marker accepted just before a true one and
three true markers rejected in a row (0.25 m); with 2 σ_b every run stays below 0.1 m
(3 σ_b, tried once outside the bench, likewise).

Association and gating
----------------------
The map marker a detection belongs to is not reported. Every map marker m gives an
innovation ν_m = z − h_m(q) with covariance S_m = H_m P H_mᵀ + R_m; the detection is
associated with the marker of least Mahalanobis distance d²_m = ν_mᵀ S_m⁻¹ ν_m (the
nearest in the predicted ruler frame, weighted by the uncertainty) and the update is
applied only if d² ≤ χ²₂(p), the ``gate_probability`` quantile of the chi-square
distribution with 2 degrees of freedom (``scipy.stats.chi2.ppf``; 13.8 for p = 0.999:
a true marker is rejected with probability 0.1 % when the filter is consistent). A
false marker lies far from every map marker along the track, so its ℓ-innovation is
many standard deviations and it is rejected. The update uses the Joseph form
P = (I − KH) P (I − KH)ᵀ + K R Kᵀ.

Navigation integrity (``EKFParameters.integrity``, :mod:`smc.integrity`)
------------------------------------------------------------------------
The gate protects the filter from false markers, not from its own faults: a gyro bias
that steps by 0.5 °/s mid-route, a marker 5 cm from its map entry. After the plain gating
of a detection, the detections the filter refused, or accepted with d² above χ²₂(0.95)
(then undone to their prior first), are tested against three explanations, in this
order, and the first that holds repairs the state:

1. *The encoders' heading is right* (with a gyro). An encoders-only filter (pose and
   wheel calibration, 6 states) runs beside this one on the same travels and takes the
   same fixes. Λ = (d²_g + ln det S_g) − (d²_e + ln det S_e), summed over the detections
   of distinct markers since the last consistent fix, above χ²₁(1 − 1e-3); the two
   headings at least 0.02 rad apart; the branch's own d² ≤ 9.21 and along-track σ
   ≤ 0.1 m; Λ above the exclusion statistic below if that one holds. Then the pose and
   calibration are the branch's (updated with the detection), the gyro bias and scale
   variances grow by one step (1 °/s, 5 %) and the bias moves by the encoders'
   discrepancy since the last fix over its duration when that is significant.
2. *The gyro changed since the last fix* (or the one before): the prior widened by
   a G, G = g gᵀ the covariance of one bias and one scale step propagated by F since
   that fix (two columns, carried through the fix's update for the one before); a fitted
   by golden section on log a ∈ [1e-4, 1]; GLR = [d²(0) + ln det S(0)] − [d²(â) +
   ln det S(â)] plus the encoders' log-likelihood ratio; accepted above χ²₁(1 − 1e-3)
   with d²(â) ≤ 9.21 and the encoders' discrepancy of the predicted sign (|z| ≥ 2).
3. *The last fix's marker is displaced*: the travels since the last fix are replayed from
   its prior without it and the detection re-associated; T = d²_fix + min(d², gate) +
   ln det S − d²_without − ln det S_without > χ²₂(1 − 1e-3) (the present detection's d²
   capped at the gate: beyond it, it may just be false) excludes that marker for the run.

Each repair degrades the navigation. Two doubts degrade it without a repair, when none
of the three holds: the GLR of 2 above χ²₁(1 − 1e-2) with the same conditions (a gyro
change *suspected*, ``gyro-suspect``: enough to doubt the accuracy, not to change the
state; the gyro bias and scale variances grow by one step), and an accepted fix above
χ²₂(0.95) after a heading-rate alarm since the last fix (``heading-disagreement``: the
gyro and the encoders disagreed and the markers confirm that one changed, as a
wheel-radius step shows; each wheel's radius variance grows by the square of
``wheel_step``). Expected markers (the estimate's ℓ crossing 0 under the bar), the
windowed NIS and the recovery rule are in :mod:`smc.integrity`. The monitor's CPU
(path1, 8 runs, gyro): ×1.40 of the filter without it, of which the branch ×0.12.

:class:`MarkerEKF` implements the :class:`~smc.odometry.Estimator` protocol: its
``observe`` simulates the ruler over the true pose (:class:`~smc.msr.MagneticRulerSensor`)
and feeds the reading to :meth:`MarkerEKF.update`, which only sees what a real ruler
reports. Every processed detection is logged (:attr:`MarkerEKF.log`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from comfort_planner.limits import ROBCHAIR
from smc.ekf_parameters import EKFParameters
from smc.gyro import GyroBiasStep, GyroScaleStep, YawGyro, YawGyroSensor
from smc.integrity import HeadingRateMonitor, IntegrityEvent, NavState
from smc.msr import (
    FALSE_MARKER,
    MagneticRuler,
    MagneticRulerSensor,
    RulerReading,
    ruler_coordinates,
)
from smc.odometry import arc_step, arc_step_jacobian
from waypoints import Marker

__all__ = [
    "MarkerEKF",
    "DetectionLog",
    "arc_step_input_jacobian",
    "marker_measurement",
]


#: Least speed used to turn an early detection's along-track innovation into hold time, m/s.
_HOLD_MIN_SPEED = 0.2


def _sinc_half_and_derivative(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # g(u) = sin(u)/u and g'(u) = (u cos u − sin u)/u²; numpy has no derivative of sinc,
    # and the closed form cancels catastrophically near 0, where the series is used
    g = np.sinc(u / np.pi)
    small = np.abs(u) < 1e-3
    us = np.where(small, 1.0, u)
    dg = np.where(small, -u / 3.0 + u**3 / 30.0, (us * np.cos(us) - np.sin(us)) / us**2)
    return g, dg


def arc_step_input_jacobian(theta: np.ndarray, ds: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
    """∂(end pose)/∂(ds, dθ) of :func:`~smc.odometry.arc_step`, shape ``(B, 3, 2)``.

    With chord = ds·g(dθ/2), g(u) = sin u/u and mid = θ + dθ/2:
    ∂x'/∂ds = g cos(mid), ∂y'/∂ds = g sin(mid), ∂x'/∂dθ = (ds g'/2) cos(mid) −
    (chord/2) sin(mid), ∂y'/∂dθ = (ds g'/2) sin(mid) + (chord/2) cos(mid), ∂θ'/∂dθ = 1.

    Parameters
    ----------
    theta : numpy.ndarray
        Start headings (B,), rad.
    ds : numpy.ndarray
        Travelled distances (B,), m.
    dtheta : numpy.ndarray
        Heading changes (B,), rad.
    """
    theta, ds, dtheta = np.broadcast_arrays(
        np.asarray(theta, float), np.asarray(ds, float), np.asarray(dtheta, float)
    )
    g, dg = _sinc_half_and_derivative(0.5 * dtheta)
    mid = theta + 0.5 * dtheta
    c, s = np.cos(mid), np.sin(mid)
    chord = ds * g
    jac = np.zeros(theta.shape + (3, 2))
    jac[..., 0, 0] = g * c
    jac[..., 1, 0] = g * s
    jac[..., 0, 1] = 0.5 * ds * dg * c - 0.5 * chord * s
    jac[..., 1, 1] = 0.5 * ds * dg * s + 0.5 * chord * c
    jac[..., 2, 1] = 1.0
    return jac


def marker_measurement(
    pose: np.ndarray,
    marker_xy: np.ndarray,
    offset: float,
    back_ds: np.ndarray | float = 0.0,
    back_dtheta: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Predicted ruler measurement of markers and its Jacobian (see the module notes).

    Parameters
    ----------
    pose : numpy.ndarray, shape (B, 3)
        Current state ``(x, y, θ)``, m, m, rad.
    marker_xy : numpy.ndarray, shape (M, 2)
        Map markers, m.
    offset : float
        d, ruler offset ahead of the axle, m.
    back_ds, back_dtheta : array_like, shape (B,) or scalar
        The arc from the current pose back to the crossing, m and rad (≤ 0 for
        forward motion: ``−b·ds``, ``−b·dθ``).

    Returns
    -------
    h : numpy.ndarray, shape (B, M, 2)
        ``(ℓ, λ)`` of every marker in the ruler frame at the crossing pose, m.
    H : numpy.ndarray, shape (B, M, 2, 3)
        ∂h/∂pose.
    """
    h, hc, jb = _measure(np.asarray(pose, dtype=float), marker_xy, offset, back_ds, back_dtheta)
    return h, hc @ jb[:, None]


def _measure(pose, marker_xy, offset, back_ds, back_dtheta):
    # h, ∂h/∂q_c (B, M, 2, 3) and ∂q_c/∂q (B, 3, 3)
    b = pose.shape[0]
    bds = np.broadcast_to(np.asarray(back_ds, dtype=float), (b,))
    bth = np.broadcast_to(np.asarray(back_dtheta, dtype=float), (b,))
    xc, yc, thc = arc_step(pose[:, 0], pose[:, 1], pose[:, 2], bds, bth)
    jb = arc_step_jacobian(pose[:, 2], bds, bth)
    c, s = np.cos(thc)[:, None], np.sin(thc)[:, None]
    dx = marker_xy[None, :, 0] - xc[:, None]
    dy = marker_xy[None, :, 1] - yc[:, None]
    ell = c * dx + s * dy - offset
    lam = -s * dx + c * dy
    m = marker_xy.shape[0]
    hc = np.zeros((b, m, 2, 3))
    hc[..., 0, 0] = -c
    hc[..., 0, 1] = -s
    hc[..., 0, 2] = lam
    hc[..., 1, 0] = s
    hc[..., 1, 1] = -c
    hc[..., 1, 2] = -(ell + offset)
    return np.stack([ell, lam], axis=-1), hc, jb


def _mahalanobis(H, R, nu, P):
    """S = H P Hᵀ + R and d² = νᵀ S⁻¹ ν (any matching leading axes)."""
    S = H @ P @ np.swapaxes(H, -1, -2) + R
    d2 = np.einsum("...i,...i->...", nu, np.linalg.solve(S, nu[..., None])[..., 0])
    return S, d2


@dataclass(frozen=True, eq=False)
class DetectionLog:
    """Every detection the filter processed (read-only arrays of one length N).

    Attributes
    ----------
    t : numpy.ndarray
        Report time, s.
    run : numpy.ndarray of int
        Chair of the batch.
    lateral : numpy.ndarray
        Reported lateral position along the bar, m.
    marker : numpy.ndarray of int
        Map marker it was associated with.
    d2 : numpy.ndarray
        Squared Mahalanobis distance of the innovation.
    accepted : numpy.ndarray of bool
        Passed the gate (the state was updated).
    truth : numpy.ndarray of int
        Ground truth from the simulation: index of the marker that caused it, or
        :data:`~smc.msr.FALSE_MARKER` (bookkeeping only, never used by the filter).
    innovation : numpy.ndarray, (N, 2)
        ν = z − h, (ℓ, λ), m.
    pose_before, pose_after : numpy.ndarray, (N, 3)
        State before and after the detection, m, m, rad.
    inflation : numpy.ndarray
        Factor α ≥ 1 on the process noise accumulated since the last fix with which
        the detection was gated (1: none; see "Adaptive process noise").
    retracted : numpy.ndarray of bool
        An accepted fix undone later: a detection within ``retract_window`` claimed the
        same map marker and fitted the fix's prior better (see "Retraction").
    """

    t: np.ndarray
    run: np.ndarray
    lateral: np.ndarray
    marker: np.ndarray
    d2: np.ndarray
    accepted: np.ndarray
    truth: np.ndarray
    innovation: np.ndarray
    pose_before: np.ndarray
    pose_after: np.ndarray
    inflation: np.ndarray
    retracted: np.ndarray

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def is_false(self) -> np.ndarray:
        """The detection was a false marker (ground truth)."""
        return self.truth == FALSE_MARKER

    def counts(self, run: int | None = None) -> dict:
        """Accepted / rejected detections split by ground truth (one chair or all).

        Parameters
        ----------
        run : int or None
            One chair of the batch, or all (None).
        """
        sel = np.ones(len(self), dtype=bool) if run is None else self.run == run
        acc, fal = self.accepted[sel], self.is_false[sel]
        return {
            "true_accepted": int(np.sum(acc & ~fal)),
            "true_rejected": int(np.sum(~acc & ~fal)),
            "false_accepted": int(np.sum(acc & fal)),
            "false_rejected": int(np.sum(~acc & fal)),
            "wrong_marker": int(np.sum(acc & ~fal & (self.marker[sel] != self.truth[sel]))),
            "false_retracted": int(np.sum(acc & fal & self.retracted[sel])),
            "true_retracted": int(np.sum(acc & ~fal & self.retracted[sel])),
        }


class MarkerEKF:
    """EKF pose estimator fusing odometry and magnetic-ruler detections (batched).

    Parameters
    ----------
    markers : sequence of Marker
        The map: marker positions the filter knows, m.
    ruler : MagneticRuler, optional
        Ruler specification (offset, noise) — the filter's sensor model; default
        ``MagneticRuler()``.
    params : EKFParameters, optional
        Noise model and gate; default ``EKFParameters()``.
    track_m : float
        Nominal wheel track L used by odometry, m.
    world : sequence of Marker, optional
        Markers actually on the floor for the simulated ruler; default the map.
    rng : numpy.random.Generator, optional
        Generator of the simulated ruler. Default: a child spawned
        (``Generator.spawn``) from the simulation's generator at the first
        :meth:`observe` after :meth:`reset` — deterministic for the run's seed and
        without consuming draws of the plant's stream, so the wheel slip is the same
        whatever the ruler does.
    gyro : smc.gyro.YawGyro, optional
        A yaw-rate gyro on the chair (see "Gyro-aided heading"): the heading change of
        each period comes from it instead of the wheels' difference, and its bias and
        scale factor are two more states. Its simulation (:attr:`gyro_sensor`) draws from
        its own child generator, spawned after the ruler's, so the ruler's draws are the
        same with and without it. With a gyro the calls must alternate, as
        :func:`~smc.simulation.simulate` makes them: ``observe`` (start), then ``predict``,
        ``observe`` every period — the period's gyro output is simulated in ``observe``
        and the propagation waits for it; reading :attr:`pose` or calling :meth:`update`
        in between raises. Needs ``params.calibrate`` (without the wheel-scale states a
        radius error is learnt as gyro bias and scale: measured pose NEES ≈ 100).
    gyro_faults : tuple of GyroBiasStep or GyroScaleStep
        Faults of the *simulated* gyro (:mod:`smc.faults`); the filter's model of it
        (``gyro``) is not told.

    Raises
    ------
    ValueError
        With a gyro and ``params.calibrate`` false.
    """

    def __init__(
        self,
        markers: Sequence[Marker],
        ruler: MagneticRuler | None = None,
        params: EKFParameters | None = None,
        *,
        track_m: float = ROBCHAIR.track_m,
        world: Sequence[Marker] | None = None,
        rng: np.random.Generator | None = None,
        gyro: YawGyro | None = None,
        gyro_faults: tuple[GyroBiasStep | GyroScaleStep, ...] = (),
    ) -> None:
        if not track_m > 0.0:
            raise ValueError(f"track_m must be positive, got {track_m!r}")
        self.markers = tuple(markers)
        if not self.markers:
            raise ValueError("the marker map is empty")
        self.ruler = MagneticRuler() if ruler is None else ruler
        self.params = EKFParameters() if params is None else params
        self.track_m = float(track_m)
        self.sensor = MagneticRulerSensor(self.ruler, self.markers if world is None else world)
        self._xy = np.array([[m.x, m.y] for m in self.markers], dtype=float)
        # the floor's marker i is the map's marker _floor_to_map[i] (by name; -3 if the map
        # has no such marker), so that the log's ground truth is a map index
        names = {m.name: i for i, m in enumerate(self.markers)}
        self._floor_to_map = np.array(
            [names.get(m.name, -3) for m in self.sensor.markers] + [FALSE_MARKER], dtype=int
        )
        self._noise = self.params.resolved()
        self._gate = self.params.gate
        self._adapt = self.params.adapt_level
        self._cal = bool(self.params.calibrate)
        if gyro is not None and not self._cal:
            raise ValueError(
                "a gyro needs the calibrating filter (EKFParameters(calibrate=True)): without "
                "the wheel-scale states a radius error is learnt as gyro bias and scale"
            )
        self.gyro = gyro
        self.gyro_sensor = None if gyro is None else YawGyroSensor(gyro, gyro_faults)
        # state: pose, then (δ_R, δ_L, δ_T) when calibrating, then the gyro's (b, s)
        self._n = 3 + 3 * self._cal + 2 * (gyro is not None)
        self._rng_given = rng
        self.reset(np.zeros((1, 3)))

    # ---------------------------------------------------------------- protocol
    def _within_gate(self, d2: np.ndarray) -> np.ndarray:
        """Detections whose squared Mahalanobis distance passes the gate, χ²₂(p)."""
        return d2 <= self._gate

    def reset(self, pose0: np.ndarray) -> None:
        """Start from ``pose0`` (B, 3) with covariance diag(initial_std²).

        Parameters
        ----------
        pose0 : numpy.ndarray
            Initial poses (B, 3): x, y (m), θ (rad).
        """
        pose0 = np.asarray(pose0, dtype=float)
        if pose0.ndim != 2 or pose0.shape[1] != 3:
            raise ValueError(f"pose0 must have shape (B, 3), got {pose0.shape}")
        b = pose0.shape[0]
        n = self._n
        self._x = np.zeros((b, n))
        self._x[:, :3] = pose0
        p0 = np.zeros((n, n))
        p0[:3, :3] = np.diag(np.square(self.params.initial_std))
        if self._cal:
            p0[3:6, 3:6] = self.params.calibration_prior()
        if self.gyro is not None:
            p0[n - 2, n - 2] = self._gyro_bias_prior() ** 2
            p0[n - 1, n - 1] = self.gyro.scale_std**2
            self.gyro_sensor.reset(pose0)
        self._gyro_rng: np.random.Generator | None = None
        self._pending: tuple[np.ndarray, np.ndarray] | None = None
        self._t_obs: float | None = None
        self._P = np.broadcast_to(p0, (b, n, n)).copy()
        self._Q = np.zeros((b, n, n))  # process noise accumulated since the last fix
        self._alpha: list[tuple[float, int, float]] = []
        self._rejects = np.zeros(b, dtype=int)
        # map markers the estimate passed (predicted ℓ crossed 0 under the bar) and when,
        # and chairs that passed one without a fix from it (inflation armed)
        self._ell_prev = np.full((b, self._xy.shape[0]), np.nan)
        self._passed = np.full((b, self._xy.shape[0]), np.nan)
        self._armed = np.zeros(b, dtype=bool)
        self._cal_hist: list[tuple[float, np.ndarray]] = []
        self._ds = np.zeros(b)
        self._dth = np.zeros(b)
        self._t_prev: float | None = None
        self._rng = self._rng_given
        # the prior of each chair's last accepted fix, for retracting it (see "Retraction")
        self._snap = (self._x.copy(), self._P.copy(), self._Q.copy(), np.zeros(b), np.zeros(b))
        self._snap_t = np.full(b, -np.inf)
        self._snap_hold = np.zeros(b)  # how long the reported pose holds the last fix, s
        self._snap_marker = np.full(b, -1)
        self._snap_d2 = np.full(b, np.inf)
        self._snap_event = np.full(b, -1)
        self._snap_step = np.zeros(b, dtype=int)
        self._step = 0
        # wheel travels (and gyro output, period) since the oldest live fix, for replaying
        self._travels: list[tuple] = []
        self._retracted: set[int] = set()
        self.sensor.reset(pose0)
        self._events: list[tuple] = []
        # ---- integrity (issue 24)
        m = self._xy.shape[0]
        ip = self.params.integrity
        # a gyro bias/scale change at the last fix propagated since: covariance g gᵀ of
        # one bias step and one scale step (columns), and g2 for a change at the fix
        # before (carried through that fix's update)
        self._g = self._g2 = self._g0 = None
        if self.gyro is not None and ip is not None:
            self._g0 = np.zeros((n, 2))
            self._g0[n - 2, 0] = ip.gyro_bias_step
            self._g0[n - 1, 1] = ip.gyro_scale_step
            self._g = np.broadcast_to(self._g0, (b, n, 2)).copy()
            self._g2 = self._g.copy()
        self._ikh = np.broadcast_to(np.eye(n), (b, n, n)).copy()
        # the encoder-heading branch: the encoders-only filter run beside the gyro one
        # (pose and wheel calibration, no gyro states), for the markers to choose
        self._xe = self._Pe = self._Qe = None
        if self.gyro is not None and ip is not None and ip.encoder_branch:
            self._xe = self._x[:, :6].copy()
            self._Pe = self._P[:, :6, :6].copy()
            self._Qe = np.zeros((b, 6, 6))
            self._dse, self._dthe = np.zeros(b), np.zeros(b)
        self._lam_acc = np.zeros(b)  # the branch's accumulated log-likelihood ratio (×2)
        self._lam_marker = np.full(b, -1)
        self._mon = None
        if self.gyro is not None and ip is not None:
            self._mon = HeadingRateMonitor(
                b, noise_density=self.gyro.noise_density, track_m=self.track_m,
                bias_prior=self._gyro_bias_prior(), bias_walk=self.gyro.bias_walk,
                windows=ip.rate_windows, threshold=ip.rate_threshold, outlier_z=ip.rate_outlier_z,
                lag=ip.rate_lag,
            )  # fmt: skip
        self._nav = np.zeros(b, dtype=int)
        self._worst = np.zeros(b, dtype=int)
        self._good = np.zeros(b, dtype=int)
        self._misses = np.zeros(b, dtype=int)  # expected markers without a fix, in a row
        self._doubt = np.zeros(b, dtype=int)  # ... without a consistent fix, in a row
        self._degraded_by_misses = np.zeros(b, dtype=bool)  # degraded by misses alone
        self._excluded = np.zeros((b, m), dtype=bool)
        self._exp_t = np.full((b, m), np.nan)
        self._near_t = np.full((b, m), -np.inf)  # last rejected detection near a map marker
        self._near_d2 = np.full((b, m), np.inf)
        self._exp_ell = np.full((b, m), np.nan)
        self._fixed_at = np.full((b, m), -np.inf)
        self._nis: list[list[float]] = [[] for _ in range(b)]
        self._nav_events: list[IntegrityEvent] = []
        self._rate_alarms = np.zeros(b, dtype=int)
        self._alarm_t = np.full(b, np.nan)  # the last rate alarm since the last fix, s
        self._uncertain_noted = np.zeros(b, dtype=bool)

    def predict(self, d_right: np.ndarray, d_left: np.ndarray) -> None:
        """Propagate state and covariance by the wheel travels (B,), m.

        With a gyro the propagation waits for :meth:`observe`, which simulates the
        period's gyro output.

        Parameters
        ----------
        d_right, d_left : numpy.ndarray
            Right and left wheel travel since the last call, (B,), m.

        Raises
        ------
        RuntimeError
            With a gyro, if the previous period's travels were not yet observed.
        """
        d_right = np.asarray(d_right, dtype=float)
        d_left = np.asarray(d_left, dtype=float)
        if self.gyro is None:
            self._advance(d_right, d_left, None, None)
            return
        if self._pending is not None:
            raise RuntimeError("with a gyro, observe() must follow every predict()")
        self._pending = (d_right.copy(), d_left.copy())

    def _advance(self, d_right, d_left, gyro, dt) -> None:
        """One period: keep the travels for replaying a live fix, then propagate."""
        self._step += 1
        t_prev = -np.inf if self._t_prev is None else self._t_prev
        with np.errstate(invalid="ignore"):  # -inf - -inf before the first fix: no snapshot
            age = t_prev - self._snap_t
        window = self.params.retract_window
        if self.params.integrity is not None:
            window = max(window, self.params.integrity.exclude_window)
        live = np.isfinite(self._snap_t) & (age <= window)
        if live.any():
            self._travels.append((self._step, d_right.copy(), d_left.copy(), gyro, dt))
            keep = int(np.min(np.where(live, self._snap_step, self._step)))
            while self._travels and self._travels[0][0] <= keep:
                self._travels.pop(0)
        self._propagate(d_right, d_left, gyro, dt)
        if self._xe is not None:
            self._branch_propagate(d_right, d_left)
        if self._mon is not None:
            fire, T, D, w = self._mon.step(d_right, d_left, gyro, dt)
            # an event only: a slip burst looks the same (the markers decide, see update)
            for b in np.flatnonzero(fire):
                self._rate_alarms[b] += 1
                self._alarm_t[b] = np.nan if self._t_prev is None else self._t_prev
                self._note(
                    b,
                    NavState.OK,
                    "rate-alarm",
                    f"gyro and encoder heading rates disagree: {D[b]:+.4f} rad over "
                    f"{w[b]:.1f} s (T = {T[b]:.1f} > chi2_1 {self._mon.thr:.1f})",
                )
            if fire.any():
                self._mon.restart(fire)

    def _propagate(self, d_right, d_left, gyro=None, dt=None) -> None:
        x = self._x
        n, L, cal = x.shape[1], self.track_m, self._cal  # n: 6 for the encoder branch
        if cal:  # calibrated travels and track
            d_r, d_l, lt = d_right * (1 + x[:, 3]), d_left * (1 + x[:, 4]), L * (1 + x[:, 5])
        else:
            d_r, d_l, lt = d_right, d_left, np.full(d_right.shape, L)
        ds = 0.5 * (d_r + d_l)
        if gyro is None:
            dth = (d_r - d_l) / lt
        else:  # the gyro's heading: g = (1 + s) dθ + b dt + noise
            scale = 1.0 + x[:, n - 1]
            dth = (gyro - x[:, n - 2] * dt) / scale
        th = x[:, 2]
        b = th.shape[0]
        f = np.zeros((b, n, n))
        f[:, :3, :3] = arc_step_jacobian(th, ds, dth)
        w = arc_step_input_jacobian(th, ds, dth)
        if n > 3:
            g = np.zeros((b, 2, n - 3))  # ∂(ds, dθ)/∂(δ_R, δ_L, δ_T, b, s)
            if cal:
                g[:, 0, 0], g[:, 0, 1] = 0.5 * d_right, 0.5 * d_left
                if gyro is None:
                    g[:, 1, 0], g[:, 1, 1] = d_right / lt, -d_left / lt
                    g[:, 1, 2] = -dth / (1 + x[:, 5])
            if gyro is not None:
                g[:, 1, -2] = -dt / scale
                g[:, 1, -1] = -dth / scale
            f[:, :3, 3:] = w @ g
            f[:, 3:, 3:] = np.eye(n - 3)
        kw = self._noise.wheel_noise
        var_r, var_l = kw * np.abs(d_right), kw * np.abs(d_left)
        inv_l = 1.0 / lt
        su = np.empty(ds.shape + (2, 2))
        su[:, 0, 0] = 0.25 * (var_r + var_l)
        if gyro is None:
            su[:, 0, 1] = su[:, 1, 0] = 0.5 * inv_l * (var_r - var_l)
            su[:, 1, 1] = inv_l**2 * (var_r + var_l) + self._noise.heading_walk * np.abs(ds)
            k_theta = self._noise.heading_noise
        else:  # the heading no longer comes from the wheels: only the gyro's noise
            su[:, 0, 1] = su[:, 1, 0] = 0.0
            su[:, 1, 1] = self.gyro.noise_density**2 * dt / scale**2
            k_theta = 0.0
        ft = np.swapaxes(f, 1, 2)
        q = w @ su @ np.swapaxes(w, 1, 2)
        q[:, 2, 2] += k_theta * np.abs(dth)
        # the part that turns the heading (the wheels' difference, or the gyro's noise):
        # what a slip burst adds, and what the adaptive inflation scales
        wt = w[:, :, 1:]
        q_turn = (wt * su[:, 1, 1][:, None, None]) @ np.swapaxes(wt, 1, 2)
        q_turn[:, 2, 2] += k_theta * np.abs(dth)
        P = f @ self._P @ ft
        P[:, :3, :3] += q
        Q = f @ self._Q @ ft
        Q[:, :3, :3] += q_turn
        self._Q = 0.5 * (Q + np.swapaxes(Q, 1, 2))
        if cal:
            P[:, 3:6, 3:6] += self.params.calibration_walk * np.abs(ds)[:, None, None] * np.eye(3)
        if gyro is not None:
            P[:, n - 2, n - 2] += self.gyro.bias_walk**2 * dt
            if self._g is not None:  # the gyro-change columns (integrity)
                self._g = f @ self._g
                self._g2 = f @ self._g2
        xn, yn, tn = arc_step(x[:, 0], x[:, 1], th, ds, dth)
        self._x = x.copy()
        self._x[:, 0], self._x[:, 1], self._x[:, 2] = xn, yn, tn
        self._P = 0.5 * (P + np.swapaxes(P, 1, 2))
        self._ds, self._dth = ds, dth

    def observe(self, t: float, true_pose: np.ndarray, rng: np.random.Generator) -> None:
        """Simulate the ruler over ``true_pose`` at time ``t`` and fuse its detections.

        Parameters
        ----------
        t : float
            Time, s.
        true_pose : numpy.ndarray
            True poses (B, 3) of the plant, m, m, rad.
        rng : numpy.random.Generator
            Source of the simulated sensor noise.
        """
        if self._rng is None:
            self._rng = rng.spawn(1)[0]
        if self.gyro is not None:
            if self._gyro_rng is None:  # after the ruler's: its draws stay the same
                self._gyro_rng = (rng if self._rng_given is None else self._rng_given).spawn(1)[0]
            dt = None if self._t_obs is None else float(t) - self._t_obs
            if dt is not None and self._pending is None:
                raise RuntimeError("with a gyro, predict() must come before every observe()")
            if dt is not None and not dt > 0.0:
                raise RuntimeError(f"with a gyro, time must advance between observe() calls, {dt=}")
            out = self.gyro_sensor.sense(true_pose, dt, self._gyro_rng)
            self._t_obs = float(t)
            if self._pending is not None:
                if out is None:
                    raise RuntimeError(
                        "with a gyro, observe() must come before the first predict()"
                    )
                d_r, d_l = self._pending
                self._pending = None
                self._advance(d_r, d_l, out, dt)
        self.update(self.sensor.sense(t, true_pose, self._rng))

    @property
    def pose(self) -> np.ndarray:
        """Estimated poses (B, 3), m, m, rad (a copy); within ``fix_hold`` of a fix, the
        pose without it (see "Holding a fix")."""
        self._check_not_pending("pose")
        hold = self._noise.fix_hold
        if hold <= 0.0 or self._t_prev is None:
            return self._x[:, :3].copy()
        young = self._t_prev - self._snap_t < self._snap_hold
        if not young.any():
            return self._x[:, :3].copy()
        return np.where(young[:, None], self._prior_replayed(young), self._x[:, :3])

    def _gyro_bias_prior(self) -> float:
        """Prior std of the gyro bias the filter uses, rad/s (``gyro_bias_std``)."""
        sb = self.params.gyro_bias_std
        return float(2.0 * self.gyro.bias_std if sb is None else sb)

    def _check_not_pending(self, what: str) -> None:
        if self._pending is not None:
            raise RuntimeError(
                f"with a gyro, {what} waits for observe(): the last predict() is not applied yet"
            )

    def _prior_replayed(self, chairs: np.ndarray) -> np.ndarray:
        """Poses (B, 3) of ``chairs`` dead-reckoned from their last fix's prior through
        the wheel travels since (the state is left as it was)."""
        save = (self._x, self._P, self._Q, self._ds, self._dth, self._g, self._g2)
        try:
            self._x, self._P, self._Q, self._ds, self._dth = (a.copy() for a in self._snap)
            for k, d_r, d_l, g, dt in self._travels:
                m = chairs & (k > self._snap_step)
                if not m.any():
                    continue
                keep = self._x
                self._propagate(d_r, d_l, g, dt)
                self._x = np.where(m[:, None], self._x, keep)
            return self._x[:, :3].copy()
        finally:
            self._x, self._P, self._Q, self._ds, self._dth, self._g, self._g2 = save

    @property
    def covariance(self) -> np.ndarray:
        """Pose covariance (B, 3, 3), m², m·rad, rad² (a copy)."""
        return self._P[:, :3, :3].copy()

    @property
    def calibration(self) -> np.ndarray | None:
        """Estimated (δ_R, δ_L, δ_T) per chair (B, 3), or None without calibration."""
        return self._x[:, 3:6].copy() if self._cal else None

    @property
    def gyro_calibration(self) -> np.ndarray | None:
        """Estimated gyro bias (rad/s) and scale-factor error per chair (B, 2), or None
        without a gyro."""
        return None if self.gyro is None else self._x[:, -2:].copy()

    @property
    def calibration_history(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Times (k,) of the readings with detections, s, and the calibration estimate
        after each (k, B, 3); None without calibration."""
        if not self._cal:
            return None
        if not self._cal_hist:
            return np.zeros(0), np.zeros((0, self._x.shape[0], 3))
        return (
            np.array([t for t, _ in self._cal_hist]),
            np.stack([c for _, c in self._cal_hist]),
        )

    # ---------------------------------------------------------------- update
    def update(self, reading: RulerReading) -> None:
        """Fuse one ruler reading (every detection slot in turn) into the state.

        Only ``lateral``, ``age``, ``age_resolution`` and ``valid`` are used;
        ``truth`` is copied to :attr:`log`.

        Parameters
        ----------
        reading : smc.msr.RulerReading
            One report of the magnetic ruler.
        """
        self._check_not_pending("update()")
        t = float(reading.t)
        dt = None if self._t_prev is None else t - self._t_prev
        self._t_prev = t
        if self.params.adapt_max > 1.0:
            self._watch_passes(t)
        ip = self.params.integrity
        if ip is not None:
            self._watch_expected(t)
            self._check_lost(t)
        if reading.valid.shape[1] == 0 or not reading.valid.any():
            return
        if dt is None or not dt > 0.0:
            return  # no odometric step to place the crossing on
        res = min(float(reading.age_resolution), dt)
        valid_all = reading.valid
        lateral_all = np.where(valid_all, reading.lateral, 0.0)
        age_all = np.where(valid_all, reading.age, 0.0)
        n_slots = valid_all.shape[1]
        rows = np.arange(valid_all.shape[0])
        if n_slots > 1:
            # several detections in one period: take them in order of their distance to
            # the prior (best first), and let each map marker explain at most one of them
            first = np.stack(
                [np.min(self._innovations(lateral_all[:, j], age_all[:, j], res, dt)[4], axis=1)
                 for j in range(n_slots)],
                axis=1,
            )  # fmt: skip
            order = np.argsort(np.where(valid_all, first, np.inf), axis=1, kind="stable")
        else:
            order = np.zeros((valid_all.shape[0], 1), dtype=int)
        used = np.zeros((valid_all.shape[0], self._xy.shape[0]), dtype=bool)
        eye = np.eye(self._n)
        p = self.params
        widen = np.diag(np.square(p.reacquire_std))
        for rank in range(n_slots):
            j = order[:, rank]
            valid = valid_all[rows, j]
            if not valid.any():
                continue
            before = self._x[:, :3].copy()
            prior = (self._x.copy(), self._P.copy(), self._Q.copy(), self._ds, self._dth)
            todo = valid.copy()
            accept = np.zeros_like(valid)
            best = np.zeros(valid.shape, dtype=int)
            d2b = np.full(valid.shape, np.inf)
            nub = np.zeros((valid.shape[0], 2))
            alph = np.ones(valid.shape)
            ldb = np.zeros(valid.shape)
            for attempt in (0, 1):
                H, R, nu, S, d2 = self._innovations(lateral_all[rows, j], age_all[rows, j], res, dt)
                d2 = np.where(used, np.inf, d2)
                bst = np.argmin(d2, axis=1)
                d2t = d2[rows, bst]
                P_use, alpha = self._P, np.ones(valid.shape)
                hi = todo & (d2t > self._adapt) & (p.adapt_max > 1.0) & self._armed
                if hi.any():
                    bst, alpha = self._inflation(H, R, nu, used, bst, d2t, hi)
                    P_use = self._P + (alpha - 1.0)[:, None, None] * self._Q
                Hb, nut, Rb = H[rows, bst], nu[rows, bst], R[rows, bst]
                Sb, d2t = _mahalanobis(Hb, Rb, nut, P_use)
                ldb = np.where(todo, np.log(np.linalg.det(Sb)), ldb)
                acc = todo & self._within_gate(d2t)
                used[rows[acc], bst[acc]] = True
                K = np.swapaxes(np.linalg.solve(Sb, Hb @ P_use), 1, 2)  # P Hᵀ S⁻¹
                x_new = self._x + (K @ nut[..., None])[..., 0]
                ikh = eye - K @ Hb
                P_new = ikh @ P_use @ np.swapaxes(ikh, 1, 2) + K @ Rb @ np.swapaxes(K, 1, 2)
                P_new = 0.5 * (P_new + np.swapaxes(P_new, 1, 2))
                self._x = np.where(acc[:, None], x_new, self._x)
                self._P = np.where(acc[:, None, None], P_new, self._P)
                self._Q = np.where(acc[:, None, None], 0.0, self._Q)
                if ip is not None:
                    self._ikh = np.where(acc[:, None, None], ikh, self._ikh)
                self._armed &= ~acc
                self._passed[rows[acc], bst[acc]] = np.nan
                alph = np.where(todo, alpha, alph)
                best = np.where(todo, bst, best)
                d2b = np.where(todo, d2t, d2b)
                nub = np.where(todo[:, None], nut, nub)
                accept |= acc
                rejected = todo & ~acc
                self._rejects = np.where(acc, 0, self._rejects + rejected)
                retry = rejected & (self._rejects >= p.reacquire_after)
                if attempt or p.reacquire_after == 0 or not retry.any():
                    break
                # re-acquisition: widen the pose uncertainty and gate the detection again
                self._P[retry, :3, :3] += widen
                todo = retry
            retract = np.zeros_like(valid)
            sw = np.zeros_like(valid)
            cand = valid & ~accept & (t - self._snap_t <= p.retract_window) & (p.retract_window > 0)
            if cand.any():
                retract, amb, bst, d2t, nut, prior_r = self._retract(
                    cand, lateral_all[rows, j], age_all[rows, j], res, dt
                )
                for b in np.flatnonzero(amb):
                    self._retracted.add(int(self._snap_event[b]))
                    self._snap_t[b] = -np.inf  # nothing left to retract
                if retract.any():
                    prior = tuple(
                        np.where(retract.reshape((-1,) + (1,) * (a.ndim - 1)), r, a)
                        for r, a in zip(prior_r, prior, strict=True)
                    )
                    best = np.where(retract, bst, best)
                    d2b = np.where(retract, d2t, d2b)
                    nub = np.where(retract[:, None], nut, nub)
                    alph = np.where(retract, 1.0, alph)
                    accept |= retract
                    self._rejects = np.where(retract, 0, self._rejects)
                    for b in np.flatnonzero(retract):
                        self._retracted.add(int(self._snap_event[b]))
            repaired = np.zeros_like(valid)
            if ip is not None:
                accept, best, d2b, nub, prior, repaired, sw = self._integrity_tests(
                    t, valid, accept, retract, best, d2b, nub, ldb, prior, used,
                    lateral_all[rows, j], age_all[rows, j], res, dt,
                )  # fmt: skip
            if self._xe is not None:  # the branch takes the fixes the filter took
                self._branch_update(
                    accept & ~sw, best, lateral_all[rows, j], age_all[rows, j], res, dt
                )
            if ip is not None:  # a marker seen but refused: the map or the estimate is wrong
                near = (
                    valid & ~accept & (np.hypot(nub[:, 0], nub[:, 1]) <= ip.inconsistent_distance)
                )
                self._near_t[rows[near], best[near]] = t
                self._near_d2[rows[near], best[near]] = d2b[near]
            for b in np.flatnonzero(valid):
                if accept[b]:  # this fix's prior, to retract it if a later one fits better
                    self._snap_event[b] = len(self._events)
                    self._snap_t[b], self._snap_marker[b], self._snap_d2[b] = t, best[b], d2b[b]
                    # an early detection (ν_ℓ < 0: the prior put the marker |ν_ℓ| ahead) is
                    # held until the chair has also covered that distance, by when the
                    # true marker would have competed for it if this one was false
                    v = max(abs(float(self._ds[b])) / dt, _HOLD_MIN_SPEED)
                    early = max(0.0, -float(nub[b, 0])) / v
                    self._snap_hold[b] = min(self._noise.fix_hold + early, p.retract_window)
                    self._snap_step[b] = self._step
                    for a, v in zip(self._snap, prior, strict=True):
                        a[b] = v[b]
                    if ip is not None:
                        self._after_fix(b, t, int(best[b]), float(d2b[b]), bool(repaired[b]))
                self._events.append(
                    (t, int(b), float(reading.lateral[b, j[b]]), int(best[b]), float(d2b[b]),
                     bool(accept[b]), int(self._floor_to_map[reading.truth[b, j[b]]]),
                     nub[b].copy(), before[b],
                     self._x[b, :3].copy(), float(alph[b]))
                )  # fmt: skip
        if self._cal:
            self._cal_hist.append((t, self._x[:, 3:6].copy()))

    # ---------------------------------------------------------------- integrity

    def _integrity_tests(self, t, valid, accept, retract, best, d2b, nub, ldb, prior, used,
                         lat_j, age_j, res, dt):  # fmt: skip
        """The integrity tests of one detection slot (module notes, "Navigation
        integrity"): the encoder branch, the gyro-change hypothesis and the marker
        exclusion, on the detections the plain update refused or fitted badly. Returns
        the updated ``accept, best, d2b, nub, prior`` and which chairs were repaired (a
        re-estimate, a switch or an exclusion) and switched to the branch."""
        ip = self.params.integrity
        rows = np.arange(valid.shape[0])
        sw = np.zeros_like(valid)
        h1 = np.zeros_like(valid)
        excl = np.zeros_like(valid)
        doubts: dict[int, tuple[str, str, int]] = {}  # chair: degrading note, no repair
        cand = valid & ~accept
        # an accepted fix that fits badly is tested too, from its prior (issue 24)
        sus = valid & accept & ~retract & (d2b > ip.gyro_test_level)
        # a displaced last marker, if it explains the detection better, comes first
        # (only detections near a map marker: a far false marker cannot be the
        # evidence of a displaced one, and the replay costs)
        near_mk = np.hypot(nub[:, 0], nub[:, 1]) <= ip.inconsistent_distance
        cand_x = (valid & ~retract & (~accept | (d2b > ip.consistent_level)) & near_mk
                  & (t - self._snap_t <= ip.exclude_window) & (self._snap_marker >= 0))  # fmt: skip
        T_x = np.full(valid.shape, -np.inf)
        if cand_x.any() and self._xe is not None:
            ok_x, _, _, _, _, T_x = self._exclusion(
                cand_x, lat_j, age_j, res, dt, used, d2b, ldb, accept, best, dry=True
            )
            T_x = np.where(ok_x, T_x, -np.inf)
        if self._mon is not None and (cand.any() or sus.any()):
            post, d2_plain = (self._x, self._P, self._Q), d2b.copy()
            if sus.any():
                self._x = np.where(sus[:, None], prior[0], self._x)
                self._P = np.where(sus[:, None, None], prior[1], self._P)
                self._Q = np.where(sus[:, None, None], prior[2], self._Q)
                used[rows[sus], best[sus]] = False
            sw = np.zeros_like(valid)
            if self._xe is not None:  # the markers choose the encoders' heading
                sw, bst_e, d2_e, nu_e, lam = self._branch_choice(
                    cand | sus, lat_j, age_j, res, dt, used, d2_plain, ldb, T_x
                )
            h1, bst, d2t, nut, info, weak, weak_z = self._gyro_hypothesis(
                (cand | sus) & ~sw, lat_j, age_j, res, dt, used
            )
            if sw.any():
                h1 = h1 | sw
                bst, d2t = np.where(sw, bst_e, bst), np.where(sw, d2_e, d2t)
                nut = np.where(sw[:, None], nu_e, nut)
                for b in np.flatnonzero(sw):
                    info[int(b)] = None
            back = sus & ~h1  # the plain update stands (h1 includes the switches)
            if back.any():
                self._x = np.where(back[:, None], post[0], self._x)
                self._P = np.where(back[:, None, None], post[1], self._P)
                self._Q = np.where(back[:, None, None], post[2], self._Q)
                used[rows[back], best[back]] = True
            if h1.any():
                used[rows[h1], bst[h1]] = True
                best = np.where(h1, bst, best)
                d2b = np.where(h1, d2t, d2b)
                nub = np.where(h1[:, None], nut, nub)
                accept |= h1
                self._rejects = np.where(h1, 0, self._rejects)
                self._mon.restart(h1)
                for b in np.flatnonzero(h1):
                    how = f"fits badly (d² {d2_plain[b]:.1f})" if sus[b] else "rejected"
                    if info[b] is None:
                        self._note(
                            b,
                            NavState.DEGRADED,
                            "gyro-fault",
                            f"marker {self.markers[bst[b]].name} {how}; it fits "
                            f"the encoders' heading (d² {d2t[b]:.1f}, log-likelihood "
                            f"ratio {lam[b]:.1f} > {ip.branch_threshold:.1f}): "
                            f"gyro heading replaced, bias and scale widened",
                            int(bst[b]),
                        )
                        continue
                    glr, z, db, dsc = info[b]
                    self._note(
                        b,
                        NavState.DEGRADED,
                        "gyro-fault",
                        f"marker {self.markers[bst[b]].name} {how}, explained by a "
                        f"gyro change (GLR {glr:.1f} > {ip.gyro_threshold:.1f}, "
                        f"encoders agree z = {z:+.1f}): bias {db:+.2e} rad/s, "
                        f"scale {dsc:+.4f} re-estimated",
                        int(bst[b]),
                    )
            # evidence too weak to repair: the state stands, the accuracy is in doubt
            # (noted below unless the exclusion repairs the detection)
            for b in np.flatnonzero((cand | sus) & ~h1 & (weak > ip.suspect_threshold)):
                how = f"fits badly (d² {d2_plain[b]:.1f})" if sus[b] else "rejected"
                doubts[int(b)] = (
                    "gyro-suspect",
                    f"marker {self.markers[bst[b]].name} {how}; a gyro change would "
                    f"explain it (GLR {weak[b]:.1f} > {ip.suspect_threshold:.1f}, encoders "
                    f"agree z = {weak_z[b]:+.1f}), not surely enough to re-estimate it "
                    f"(GLR ≤ {ip.gyro_threshold:.1f})",
                    int(bst[b]),
                )
            # a fix that fits badly after the gyro and the encoders disagreed, and that
            # neither hypothesis explains: one of the two heading sources changed
            alarmed = np.isfinite(self._alarm_t) & ip.heading_disagreement
            for b in np.flatnonzero(sus & ~h1 & alarmed):
                doubts.setdefault(int(b), (
                    "heading-disagreement",
                    f"marker {self.markers[best[b]].name} fits badly (d² "
                    f"{d2_plain[b]:.1f} > {ip.gyro_test_level:.2f}) after the gyro and "
                    f"encoder heading rates disagreed ({self._alarm_t[b]:.2f} s), and "
                    f"neither a gyro change nor the encoders' heading explains it",
                    int(best[b]),
                ))  # fmt: skip
        cand = cand_x & ~h1
        if cand.any():
            excl, bst, d2t, nut, prior_x, T = self._exclusion(
                cand, lat_j, age_j, res, dt, used, d2b, ldb, accept, best
            )
            if excl.any():
                prior = tuple(
                    np.where(excl.reshape((-1,) + (1,) * (a.ndim - 1)), r, a)
                    for r, a in zip(prior_x, prior, strict=True)
                )
                for b in np.flatnonzero(excl & accept):  # undo this detection's plain use
                    used[b, best[b]] = False
                used[rows[excl], bst[excl]] = True
                for b in np.flatnonzero(excl):
                    bad = int(self._snap_marker[b])
                    self._excluded[b, bad] = True
                    self._note(
                        b,
                        NavState.DEGRADED,
                        "marker-excluded",
                        f"marker {self.markers[bad].name} excluded: marker "
                        f"{self.markers[bst[b]].name} fits without its fix "
                        f"(T = {T[b]:.1f} > {ip.exclude_threshold:.1f})",
                        bad,
                    )
                best = np.where(excl, bst, best)
                d2b = np.where(excl, d2t, d2b)
                nub = np.where(excl[:, None], nut, nub)
                accept |= excl
                self._rejects = np.where(excl, 0, self._rejects)
        for b, (code, reason, marker) in doubts.items():
            if not excl[b]:
                reason += self._widen(b, code)
                self._note(b, NavState.DEGRADED, code, reason, marker)
        return accept, best, d2b, nub, prior, h1 | excl, sw

    def _widen(self, b, code):
        """A doubt without a repair: the estimate stands, the suspected source's
        calibration variances grow by one change (the gyro's bias and scale, or each
        wheel's radius) so that the next markers can re-estimate it. Returns what the
        reason adds."""
        ip, n = self.params.integrity, self._n
        if code == "gyro-suspect":
            self._P[b, n - 2, n - 2] += ip.gyro_bias_step**2
            self._P[b, n - 1, n - 1] += ip.gyro_scale_step**2
            return "; bias and scale widened"
        if not self._cal:
            return ""
        self._P[b, 3, 3] += ip.wheel_step**2
        self._P[b, 4, 4] += ip.wheel_step**2
        return f"; wheel radii widened by {ip.wheel_step:.0%}"

    def _note(self, b, level, code, reason, marker=-1):
        level = NavState(level)
        if level >= NavState.DEGRADED and code != "marker-not-detected":
            self._degraded_by_misses[b] = False  # another test found something wrong
        if level > self._nav[b]:
            self._nav[b] = int(level)
        if level > NavState.OK:
            self._good[b] = 0
        self._worst[b] = max(self._worst[b], self._nav[b])
        self._nav_events.append(
            IntegrityEvent(float(self._t_prev), int(b), NavState(int(self._nav[b])), code, reason,
                           int(marker), level)
        )  # fmt: skip

    def _after_fix(self, b, t, marker, d2, repaired):
        ip = self.params.integrity
        if self._g is not None:
            self._g2[b] = self._ikh[b] @ self._g[b]
            self._g[b] = self._g0
        self._ikh[b] = np.eye(self._n)
        if self._mon is not None:
            sel = np.zeros(self._x.shape[0], dtype=bool)
            sel[b] = True
            self._mon.mark(sel)
        self._fixed_at[b, marker] = t
        self._uncertain_noted[b] = False
        self._alarm_t[b] = np.nan
        self._exp_t[b, marker] = np.nan
        self._misses[b] = 0
        hist = self._nis[b]
        hist.append(d2)
        if len(hist) >= ip.nis_window:
            nis = float(sum(hist[-ip.nis_window :]))
            if nis > ip.nis_threshold:
                self._note(
                    b,
                    NavState.DEGRADED,
                    "nis",
                    f"NIS of the last {ip.nis_window} fixes {nis:.1f} > {ip.nis_threshold:.1f}",
                    marker,
                )
                hist.clear()
        if repaired or d2 > ip.consistent_level:
            self._good[b] = 0
            self._doubt[b] += 1  # a fix, but not one that vouches for the estimate
            if self._doubt[b] >= ip.degraded_unconfirmed:
                self._note(
                    b,
                    NavState.DEGRADED,
                    "no-consistent-fix",
                    f"{self._doubt[b]} expected markers in a row without a consistent fix "
                    f"(this one " + ("repaired" if repaired else
                                     f"d² {d2:.1f} > {ip.consistent_level:.1f}") + ")",
                    marker,
                )  # fmt: skip
            return
        self._doubt[b] = 0
        self._lam_acc[b], self._lam_marker[b] = 0.0, -1
        self._good[b] += 1
        if self._nav[b] > NavState.OK and self._good[b] >= ip.recover_fixes:
            self._nav[b] = int(NavState.OK)
            self._degraded_by_misses[b] = False
            self._note(
                b,
                NavState.OK,
                "recovered",
                f"{self._good[b]} consecutive consistent fixes (d² ≤ {ip.consistent_level:.1f})",
                marker,
            )

    def _watch_expected(self, t):
        """Map markers the estimate passed under the bar without a detection of them."""
        ip = self.params.integrity
        ell, lam = ruler_coordinates(self._x[:, :3], self._xy, self.ruler.offset)
        crossed = ((self._exp_ell > 0.0) & (ell <= 0.0)
                   & (np.abs(lam) <= self.ruler.half_length - 0.03) & ~self._excluded
                   & (t - self._fixed_at > 2.0))  # fmt: skip
        self._exp_t = np.where(crossed, t, self._exp_t)
        self._exp_ell = ell
        with np.errstate(invalid="ignore"):
            late = t - self._exp_t > self.params.missed_after
        for b, m in zip(*np.nonzero(late), strict=True):
            self._misses[b] += 1
            self._doubt[b] += 1
            k, doubt = int(self._misses[b]), int(self._doubt[b])
            degraded = k >= ip.degraded_misses or doubt >= ip.degraded_unconfirmed
            level = (NavState.LOST if k >= ip.lost_misses else
                     NavState.DEGRADED if degraded else NavState.OK)  # fmt: skip
            was = NavState(int(self._nav[b]))
            seen = t - self._near_t[b, m] <= self.params.missed_after + 2.0
            # Already in doubt and now without a fix: lost — unless the doubt is that
            # of misses alone (then lost at lost_misses in a row). Evidence of another
            # kind: another test degraded the chair, a fix of the current row was not
            # consistent (doubt > k, whatever the order), or this marker was seen and
            # refused.
            other = not self._degraded_by_misses[b] or doubt > k or seen
            if was >= NavState.DEGRADED and other:
                level = NavState.LOST
            elif was < NavState.DEGRADED and k >= ip.degraded_misses:
                self._degraded_by_misses[b] = True
            if seen:  # it was detected, and refused: not the ruler's miss
                self._note(
                    b,
                    max(level, NavState.DEGRADED),
                    "marker-inconsistent",
                    f"marker {self.markers[m].name} detected but refused (d² "
                    f"{self._near_d2[b, m]:.1f} > gate {self._gate:.1f}): the map or "
                    f"the estimate is wrong ({k} without a fix in a row"
                    + (", while degraded)" if was else ")"),
                    int(m),
                )
                continue
            self._note(
                b,
                level,
                "marker-not-detected",
                f"marker {self.markers[m].name} passed under the bar without a fix "
                f"({k} in a row"
                + (f", {doubt} without a consistent fix" if doubt > k else "")
                + (", while degraded)" if was else ")"),
                int(m),
            )
        self._exp_t = np.where(late, np.nan, self._exp_t)

    def _check_lost(self, t):
        ip = self.params.integrity
        # lateral uncertainty at the bar (what decides whether the next marker is seen)
        th = self._x[:, 2]
        nrm = np.stack([-np.sin(th), np.cos(th)], axis=1)
        d = self.ruler.offset
        lat = (np.einsum("bi,bij,bj->b", nrm, self._P[:, :2, :2], nrm)
               + 2.0 * d * np.einsum("bi,bi->b", nrm, self._P[:, :2, 2])
               + d * d * self._P[:, 2, 2])  # fmt: skip
        sig = np.sqrt(np.maximum(lat, 0.0))
        # beyond the bar the next marker may pass unseen: the accuracy is not assured
        # (degraded); lost needs evidence (expected markers not detected, lost_misses)
        # only once the filter has had the markers to learn its calibration (3 fixes): before,
        # a wide prior (the radius difference's) is the design, not a degradation
        settled = np.array([len(h) >= 3 for h in self._nis])
        lost = ((ip.lost_sigma * sig > self.ruler.half_length) & ~self._uncertain_noted
                & settled)  # fmt: skip
        self._uncertain_noted |= lost
        level = NavState.OK  # informational: the encoders-only filter is wide by design
        for b in np.flatnonzero(lost):
            self._note(
                b,
                level,
                "uncertain",
                f"lateral position at the bar {ip.lost_sigma:g}σ = "
                f"{ip.lost_sigma * sig[b]:.2f} m beyond the ruler's half-length "
                f"{self.ruler.half_length:.2f} m",
            )

    def _branch_swap(self):
        """Exchange the filter's state with the encoder branch's (for _propagate and
        _innovations, which act on the filter's state)."""
        self._x, self._xe = self._xe, self._x
        self._P, self._Pe = self._Pe, self._P
        self._Q, self._Qe = self._Qe, self._Q
        self._ds, self._dse = self._dse, self._ds
        self._dth, self._dthe = self._dthe, self._dth

    def _branch_propagate(self, d_right, d_left):
        self._branch_swap()
        try:
            self._propagate(d_right, d_left, None, None)
        finally:
            self._branch_swap()

    def _branch_innovations(self, lateral, age, res, dt):
        self._branch_swap()
        try:
            return self._innovations(lateral, age, res, dt)
        finally:
            self._branch_swap()

    def _branch_update(self, which, marker, lateral, age, res, dt, force=False):
        """Update the branch with the detection associated with ``marker`` (B,) where
        ``which``; within its own gate unless ``force``."""
        if not which.any():
            return
        rows = np.arange(which.shape[0])
        H, R, nu, S, d2 = self._branch_innovations(lateral, age, res, dt)
        Hb, Rb, nub, Sb = H[rows, marker], R[rows, marker], nu[rows, marker], S[rows, marker]
        ok = which & (force | (d2[rows, marker] <= self._gate))
        if not ok.any():
            return
        P = self._Pe
        K = np.swapaxes(np.linalg.solve(Sb, Hb @ P), 1, 2)
        x_new = self._xe + (K @ nub[..., None])[..., 0]
        ikh = np.eye(6) - K @ Hb
        P_new = ikh @ P @ np.swapaxes(ikh, 1, 2) + K @ Rb @ np.swapaxes(K, 1, 2)
        self._xe = np.where(ok[:, None], x_new, self._xe)
        self._Pe = np.where(ok[:, None, None], 0.5 * (P_new + np.swapaxes(P_new, 1, 2)), self._Pe)
        self._Qe = np.where(ok[:, None, None], 0.0, self._Qe)

    def _branch_choice(self, cand, lateral, age, res, dt, used, d2_g, ld_g, rival):
        """Chairs whose detection the gyro filter refuses or fits badly but the encoder
        branch fits, by a log-likelihood ratio above ``branch_threshold``: their pose and
        wheel calibration are replaced by the branch's (updated with the detection), the
        gyro bias and scale widened by one step each."""
        ip = self.params.integrity
        bsz = cand.shape[0]
        rows = np.arange(bsz)
        H, R, nu, S, d2 = self._branch_innovations(lateral, age, res, dt)
        d2 = np.where(used, np.inf, d2)
        bst = np.argmin(d2, axis=1)
        d2e = d2[rows, bst]
        lde = np.log(np.linalg.det(S[rows, bst]))
        lam = (d2_g + ld_g) - (d2e + lde)  # 2 × log-likelihood ratio, branch over filter
        # evidence for the branch, accumulated over detections of distinct markers since
        # the filter's last consistent fix: a false marker that happens to fit the branch's
        # wider prior is one detection, a gyro fault shows at every marker
        # and only where the branch knows how far along it is: after a long gap without
        # fixes its along-track spread lets a false marker fit (measured: 0.23–0.29 m
        # then, against 0.02–0.05 m at the gyro faults' true markers)
        tight = np.sqrt(S[rows, bst, 0, 0]) <= ip.branch_max_along_std
        fits = cand & (d2e <= ip.consistent_level) & (lam > 0.0) & tight
        new = fits & (bst != self._lam_marker)
        self._lam_acc = np.where(new, self._lam_acc + lam, self._lam_acc)
        self._lam_marker = np.where(new, bst, self._lam_marker)
        D, z, _, _ = self._mon.since(1)
        gap = np.remainder(self._x[:, 2] - self._xe[:, 2] + math.pi, 2 * math.pi) - math.pi
        # the two headings must differ (a false marker that fits the branch's wider prior
        # does not need it), the way the encoders have seen since the last fix
        agree = np.abs(gap) >= ip.branch_min_gap
        sw = fits & (self._lam_acc > ip.branch_threshold) & agree & (self._lam_acc > rival)
        lam = np.where(sw, self._lam_acc, lam)
        self._lam_acc = np.where(sw, 0.0, self._lam_acc)
        if not sw.any():
            return sw, bst, d2e, nu[rows, bst], lam
        self._branch_update(sw, bst, lateral, age, res, dt, force=True)
        n = self._n
        x, P = self._x.copy(), self._P.copy()
        x[sw, :6] = self._xe[sw]
        P[sw] = 0.0
        P[sw, :6, :6] = self._Pe[sw]
        P[sw, n - 2, n - 2] = self._P[sw, n - 2, n - 2] + ip.gyro_bias_step**2
        P[sw, n - 1, n - 1] = self._P[sw, n - 1, n - 1] + ip.gyro_scale_step**2
        if self._mon is not None:  # the bias change the encoders saw since the last fix
            D, z, dT, _ = self._mon.since(1)
            est = sw & (np.abs(z) >= ip.gyro_agree_z) & (dT > 0)
            x[est, n - 2] += D[est] / dT[est]
        self._x, self._P = x, P
        self._Q = np.where(sw[:, None, None], 0.0, self._Q)
        self._mon.restart(sw)
        return sw, bst, d2e, nu[rows, bst], lam

    def _gyro_hypothesis(self, cand, lateral, age, res, dt, used):
        """Rejected detections tested against a gyro bias/scale change since the last fix
        or the one before (a fitted factor a on the propagated change covariance G; GLR
        against a = 0, plus the encoders' log-likelihood ratio)."""
        best = None
        weak = np.full(cand.shape, -np.inf)
        weak_z = np.zeros(cand.shape)
        for back, g in ((1, self._g), (2, self._g2)):
            G = g @ np.swapaxes(g, 1, 2)
            res_k = self._gyro_test(cand, lateral, age, res, dt, used, G, back)
            stronger = res_k[8] > weak
            weak = np.where(stronger, res_k[8], weak)
            weak_z = np.where(stronger, res_k[6], weak_z)
            res_k = res_k[:8]
            if best is None:
                best = res_k
            else:
                better = res_k[5] > best[5]
                best = tuple(np.where(better.reshape((-1,) + (1,) * (a.ndim - 1)), a, o)
                             for a, o in zip(res_k, best, strict=True))  # fmt: skip
        ok, bst, d21, nub, dx, glr, z, P_new = best
        n = self._n
        self._x = np.where(ok[:, None], self._x + dx, self._x)
        self._P = np.where(ok[:, None, None], P_new, self._P)
        self._Q = np.where(ok[:, None, None], 0.0, self._Q)
        info = {int(b): (float(glr[b]), float(z[b]), float(dx[b, n - 2]), float(dx[b, n - 1]))
                for b in np.flatnonzero(ok)}  # fmt: skip
        return ok, bst, d21, nub, info, weak, weak_z

    def _gyro_test(self, cand, lateral, age, res, dt, used, G, back):
        ip = self.params.integrity
        bsz = self._x.shape[0]
        rows = np.arange(bsz)
        H, R, nu, S, d2 = self._innovations(lateral, age, res, dt)
        amax = ip.gyro_max_factor
        _, d2m = _mahalanobis(H, R, nu, (self._P + amax * G)[:, None])
        d2m = np.where(used | self._excluded, np.inf, d2m)
        bst = np.argmin(d2m, axis=1)
        # d² falls as the change's factor grows: beyond the largest change it cannot fit
        cand = cand & (d2m[rows, bst] <= ip.consistent_level)
        n = self._n
        if not cand.any():
            z, none = np.zeros(bsz), np.full(bsz, -np.inf)
            return (cand, bst, np.full(bsz, np.inf), nu[rows, bst], np.zeros((bsz, n)),
                    none, z, self._P, none)  # fmt: skip
        Hb, Rb, nub = H[rows, bst], R[rows, bst], nu[rows, bst]

        def f(a):
            Sa, d2a = _mahalanobis(Hb, Rb, nub, self._P + a[:, None, None] * G)
            return d2a + np.log(np.linalg.det(Sa)), d2a

        f0, _ = f(np.zeros(bsz))
        lo, up = np.full(bsz, math.log(1e-4)), np.full(bsz, math.log(amax))
        gr = (math.sqrt(5.0) - 1.0) / 2.0
        c, d = up - gr * (up - lo), lo + gr * (up - lo)
        fc, fd = f(np.exp(c))[0], f(np.exp(d))[0]
        for _ in range(24):  # golden section on log a (to 1e-4 of its range)
            left = fc < fd
            up = np.where(left, d, up)
            lo = np.where(left, lo, c)
            c, d = up - gr * (up - lo), lo + gr * (up - lo)
            fc, fd = f(np.exp(c))[0], f(np.exp(d))[0]
        a_hat = np.exp(0.5 * (lo + up))
        f1, d21 = f(a_hat)
        glr = f0 - f1
        P_use = self._P + a_hat[:, None, None] * G
        Sb, _ = _mahalanobis(Hb, Rb, nub, P_use)
        K = np.swapaxes(np.linalg.solve(Sb, Hb @ P_use), 1, 2)
        dx = (K @ nub[..., None])[..., 0]
        n = self._n
        D, z, dT, sg = self._mon.since(back)
        d_pred = dx[:, n - 2] * dT + dx[:, n - 1] * sg
        # the encoders' evidence: under the gyro change their discrepancy since the fix is
        # ≈ d_pred, otherwise ≈ 0 (variance V = (D/z)²): log-likelihood ratio term
        zz = np.where(np.abs(z) > 1e-9, z, 1.0)
        V = np.where(np.abs(z) > 1e-9, (D / zz) ** 2, np.inf)
        enc = np.where(np.isfinite(V), (2.0 * D * d_pred - d_pred**2) / V, 0.0)
        glr = glr + enc
        agree = (z * d_pred > 0.0) & (np.abs(z) >= ip.gyro_agree_z)
        ok = (cand & (glr > ip.gyro_threshold) & (d21 <= ip.consistent_level)
              & agree)  # fmt: skip
        ikh = np.eye(n) - K @ Hb
        P_new = ikh @ P_use @ np.swapaxes(ikh, 1, 2) + K @ Rb @ np.swapaxes(K, 1, 2)
        P_new = 0.5 * (P_new + np.swapaxes(P_new, 1, 2))
        score = np.where(ok, glr, -np.inf)
        # the same evidence below the re-estimate's threshold: a suspicion (flag only)
        weak = np.where(cand & (d21 <= ip.consistent_level) & agree, glr, -np.inf)
        return ok, bst, d21, nub, dx, score, z, P_new, weak

    def _joseph_update(self, Hb, Sb, nut, Rb):
        """The state and covariance after one detection (innovation ``nut``, its Jacobian
        ``Hb``, covariance ``Sb`` and noise ``Rb``) for every filter, in Joseph form,
        from the present state; nothing is assigned."""
        K = np.swapaxes(np.linalg.solve(Sb, Hb @ self._P), 1, 2)
        x_new = self._x + (K @ nut[..., None])[..., 0]
        ikh = np.eye(self._n) - K @ Hb
        P_new = ikh @ self._P @ np.swapaxes(ikh, 1, 2) + K @ Rb @ np.swapaxes(K, 1, 2)
        return x_new, 0.5 * (P_new + np.swapaxes(P_new, 1, 2))

    def _replay_from_snapshot(self, cand: np.ndarray):
        """Put the filters of ``cand`` back to the snapshot taken before the last fix and
        propagate them over the travels since (the fix left out); the others keep their
        state. Returns the state before (``(x, P, Q, ds, dθ)``, ``(g, g2)``) for the caller
        to restore or keep."""
        save = (self._x, self._P, self._Q, self._ds, self._dth)
        save_g = (self._g, self._g2)
        self._x, self._P, self._Q, self._ds, self._dth = (a.copy() for a in self._snap)
        for k, d_r, d_l, g, dt_k in self._travels:
            m = cand & (k > self._snap_step)
            if not m.any():
                continue
            keep = (self._x, self._P, self._Q, self._ds, self._dth)
            self._propagate(d_r, d_l, g, dt_k)
            self._x = np.where(m[:, None], self._x, keep[0])
            self._P = np.where(m[:, None, None], self._P, keep[1])
            self._Q = np.where(m[:, None, None], self._Q, keep[2])
            self._ds, self._dth = np.where(m, self._ds, keep[3]), np.where(m, self._dth, keep[4])
        return save, save_g

    def _exclusion(self, cand, lateral, age, res, dt, used, d2_h0, ld_h0, accepted, own,
                   dry=False):  # fmt: skip
        """Detections tested against the state without the last fix (replayed from its
        prior): T = d²_fix + d²_now − d²_now|without; the last fix's marker is excluded
        when T > χ²₂(1 − α) and the detection fits without it."""
        ip = self.params.integrity
        save, save_g = self._replay_from_snapshot(cand)
        rows = np.arange(cand.shape[0])
        H, R, nu, S, d2 = self._innovations(lateral, age, res, dt)
        # this detection's own plain association is free again; the suspect marker is not
        mask = used.copy()
        mask[rows, own] &= ~accepted  # this detection's own plain association is free again
        d2 = np.where(mask, np.inf, d2)
        d2[rows, np.maximum(self._snap_marker, 0)] = np.inf
        bst = np.argmin(d2, axis=1)
        d2t = d2[rows, bst]
        # GLR of "the last fix's marker is off by an unknown (dx, dy)": its own term drops
        # out, the new detection's d² (capped at the gate: beyond it the detection may
        # just be a false marker) and log-det are compared under both priors
        ld1 = np.log(np.linalg.det(S[rows, bst]))
        T = self._snap_d2 + np.minimum(d2_h0, self._gate) + ld_h0 - d2t - ld1
        ok = cand & (T > ip.exclude_threshold) & (d2t <= ip.consistent_level)
        if dry:
            self._x, self._P, self._Q, self._ds, self._dth = save
            self._g, self._g2 = save_g
            return ok, None, None, None, None, T
        prior = (self._x.copy(), self._P.copy(), self._Q.copy(), self._ds, self._dth)
        Hb, Sb, nut, Rb = H[rows, bst], S[rows, bst], nu[rows, bst], R[rows, bst]
        x_new, P_new = self._joseph_update(Hb, Sb, nut, Rb)
        self._x = np.where(ok[:, None], x_new, save[0])
        self._P = np.where(ok[:, None, None], P_new, save[1])
        self._Q = np.where(ok[:, None, None], 0.0, save[2])
        self._ds = np.where(ok, self._ds, save[3])
        self._dth = np.where(ok, self._dth, save[4])
        self._g, self._g2 = save_g
        if self._g is not None:  # the state is now this detection's fix
            self._g = np.where(ok[:, None, None], self._g0, self._g)
        return ok, bst, d2t, nut, prior, T

    @property
    def nav_state(self) -> np.ndarray:
        """Current :class:`~smc.integrity.NavState` per chair (B,), as ints."""
        return self._nav.copy()

    @property
    def integrity_events(self) -> tuple[IntegrityEvent, ...]:
        """Every integrity decision since :meth:`reset`."""
        return tuple(self._nav_events)

    def integrity_summary(self, run: int = 0) -> dict | None:
        """Plain-JSON integrity block of one chair (None without the monitor): final and
        worst state, when and why it first left ``ok``, the excluded markers, the rate
        alarms and slip periods of the heading-rate monitor, every event and the
        parameters.

        Parameters
        ----------
        run : int
            The chair of the batch.
        """
        if self.params.integrity is None:
            return None
        ev = [e for e in self._nav_events if e.run == run]
        first = next((e for e in ev if e.state > NavState.OK), None)
        return {
            "state": NavState(int(self._nav[run])).label,
            "worst": NavState(int(self._worst[run])).label,
            "degraded_at_s": None if first is None else first.t,
            "first_reason": None if first is None else first.reason,
            "excluded_markers": [self.markers[m].name for m in np.flatnonzero(self._excluded[run])],
            "rate_alarms": int(self._rate_alarms[run]),
            "slip_periods": None if self._mon is None else int(self._mon.outliers[run]),
            "events": [e.as_dict() for e in ev],
            "parameters": self.params.integrity.as_dict(),
        }

    def _watch_passes(self, t: float) -> None:
        """Arm the inflation of chairs whose estimate passed a map marker under the bar
        ``missed_after`` seconds ago without a fix from it (see "Adaptive process noise")."""
        h, _, _ = _measure(self._x, self._xy, self.ruler.offset, 0.0, 0.0)
        ell, lam = h[..., 0], h[..., 1]
        crossed = (self._ell_prev > 0.0) & (ell <= 0.0) & (np.abs(lam) <= self.ruler.half_length)
        self._passed = np.where(crossed, t, self._passed)
        late = t - self._passed > self.params.missed_after
        self._armed |= late.any(axis=1)
        self._passed = np.where(late, np.nan, self._passed)
        self._ell_prev = ell

    def _retract(self, cand, lateral, age, res, dt):
        """Replay the odometry since the last accepted fix of the chairs ``cand`` from
        that fix's prior and gate the detection against it (see "Retraction").

        Returns the chairs whose last fix is retracted (the state is then the replayed
        prior updated with this detection), and for them the marker, d², ν and the prior.
        """
        save, save_g = self._replay_from_snapshot(cand)
        rows = np.arange(cand.shape[0])
        H, R, nu, S, d2 = self._innovations(lateral, age, res, dt)
        bst = np.argmin(d2, axis=1)
        d2t = d2[rows, bst]
        # likelihood ratio of the two detections under the same prior: exp((d²_old − d²)/2)
        margin = 2.0 * math.log(self.params.retract_ratio)
        ok = cand & (bst == self._snap_marker) & self._within_gate(d2t)
        # neither decisively better: both dropped, the state is the replayed prior
        amb = ok & (np.abs(d2t - self._snap_d2) <= margin)
        ok &= d2t < self._snap_d2 - margin
        prior = (self._x.copy(), self._P.copy(), self._Q.copy(), self._ds, self._dth)
        Hb, Sb, nut, Rb = H[rows, bst], S[rows, bst], nu[rows, bst], R[rows, bst]
        x_new, P_new = self._joseph_update(Hb, Sb, nut, Rb)
        x_new = np.where(amb[:, None], self._x, x_new)
        P_new = np.where(amb[:, None, None], self._P, P_new)
        Q_new = np.where(amb[:, None, None], self._Q, 0.0)
        keep = ok | amb
        self._x = np.where(keep[:, None], x_new, save[0])
        self._P = np.where(keep[:, None, None], P_new, save[1])
        self._Q = np.where(keep[:, None, None], Q_new, save[2])
        self._ds = np.where(keep, self._ds, save[3])
        self._dth = np.where(keep, self._dth, save[4])
        self._g, self._g2 = save_g
        if self._g is not None:  # the state is now this detection's fix
            self._g = np.where(keep[:, None, None], self._g0, self._g)
        return ok, amb, bst, d2t, nut, prior

    def _inflation(self, H, R, nu, used, bst, d2t, hi):
        """Association and process-noise factor α ∈ [1, adapt_max] of the chairs ``hi``
        (see "Adaptive process noise"): the least α with d²(α) ≤ the adapt level."""
        amax = self.params.adapt_max
        rows = np.arange(bst.shape[0])
        p_max = self._P + (amax - 1.0) * self._Q
        _, d2m = _mahalanobis(H, R, nu, p_max[:, None])
        d2m = np.where(used, np.inf, d2m)
        # a detection outside the gate is associated against the widest prior
        bst = np.where(hi & ~self._within_gate(d2t), np.argmin(d2m, axis=1), bst)
        Hb, Rb, nub = H[rows, bst], R[rows, bst], nu[rows, bst]
        lo, up = np.zeros(bst.shape), np.full(bst.shape, math.log(amax))
        for _ in range(30):  # bisection on log α (d² decreases monotonically with α)
            mid = 0.5 * (lo + up)
            _, d2 = _mahalanobis(Hb, Rb, nub, self._P + np.expm1(mid)[:, None, None] * self._Q)
            big = d2 > self._adapt
            lo, up = np.where(big, mid, lo), np.where(big, up, mid)
        return bst, np.where(hi, np.exp(up), 1.0)

    def _innovations(self, lateral: np.ndarray, age: np.ndarray, res: float, dt: float):
        """H, R, ν, S, d² of one detection per chair against every map marker."""
        r = self.ruler
        bfrac = np.clip((age + 0.5 * res) / dt, 0.0, 1.0)
        bds, bth = -bfrac * self._ds, -bfrac * self._dth
        h, hc, jb = _measure(self._x, self._xy, r.offset, bds, bth)
        H3 = hc @ jb[:, None]
        n = self._x.shape[1]  # 6 for the encoder branch
        if n > 3:  # the calibration and gyro states do not enter h (the back-step's
            # dependence on them, through ds and dθ of one period, is neglected)
            H = np.zeros(H3.shape[:-1] + (n,))
            H[..., :3] = H3
        else:
            H = H3
        # crossing-time uncertainty: b uniform over res/dt, its effect ∂h/∂b = H_c ∂q_c/∂b
        wb = arc_step_input_jacobian(self._x[:, 2], bds, bth)
        dq_db = wb @ np.stack([-self._ds, -self._dth], axis=1)[:, :, None]  # (B, 3, 1)
        dh_db = (hc @ dq_db[:, None])[..., 0]  # (B, M, 2)
        sigma_b2 = (res / dt) ** 2 / 12.0
        R = np.diag([r.long_std**2, r.lateral_variance]) + sigma_b2 * (
            dh_db[..., :, None] * dh_db[..., None, :]
        )
        z = np.stack([np.zeros_like(lateral), lateral], axis=1)
        nu = z[:, None, :] - h  # (B, M, 2)
        S, d2 = _mahalanobis(H, R, nu, self._P[:, None])
        if self.params.integrity is not None:
            d2 = np.where(self._excluded, np.inf, d2)  # markers found inconsistent (issue 24)
        return H, R, nu, S, d2

    # ---------------------------------------------------------------- bookkeeping
    @property
    def log(self) -> DetectionLog:
        """All detections processed since :meth:`reset`."""
        ev = self._events

        def col(i, dtype=float, shape=()):
            a = np.array([e[i] for e in ev], dtype=dtype).reshape((len(ev),) + shape)
            a.setflags(write=False)
            return a

        return DetectionLog(
            t=col(0),
            run=col(1, int),
            lateral=col(2),
            marker=col(3, int),
            d2=col(4),
            accepted=col(5, bool),
            truth=col(6, int),
            innovation=col(7, float, (2,)),
            pose_before=col(8, float, (3,)),
            pose_after=col(9, float, (3,)),
            inflation=col(10),
            retracted=np.array([i in self._retracted for i in range(len(ev))], dtype=bool),
        )

    def summary(self, run: int = 0) -> dict:
        """Plain-JSON navigation summary of one chair: detections by outcome, sensor
        misses, final position standard deviation.

        Parameters
        ----------
        run : int
            Which chair of the batch.
        """
        log = self.log
        counts = log.counts(run)
        p = self._P[run]
        cal = self.calibration
        return {
            "mode": "markers",
            "markers": len(self.markers),
            "ruler": self.ruler.as_dict(),
            "ekf": self.params.as_dict(),
            "detections": {
                **counts,
                "accepted": counts["true_accepted"] + counts["false_accepted"],
                "rejected": counts["true_rejected"] + counts["false_rejected"],
                "missed_by_ruler": int(self.sensor.missed[run]),
                "out_of_range": int(self.sensor.out_of_range[run]),
            },
            "final_position_std_m": float(math.sqrt(max(p[0, 0] + p[1, 1], 0.0))),
            "final_heading_std_rad": float(math.sqrt(max(p[2, 2], 0.0))),
            "calibration": None
            if cal is None
            else {
                "wheel_radius_right": float(cal[run, 0]),
                "wheel_radius_left": float(cal[run, 1]),
                "track_width": float(cal[run, 2]),
            },
            "gyro": None
            if self.gyro is None
            else {
                **self.gyro.as_dict(),
                "filter_bias_prior_std_rad_s": self._gyro_bias_prior(),
                "estimated_bias_rad_s": float(self._x[run, -2]),
                "estimated_scale": float(self._x[run, -1]),
            },
            "integrity": self.integrity_summary(run),
        }
