"""Table-2 figures of a closed-loop run: tracking errors, body accelerations, settling.

* Errors (m, m, rad, absolute values): maximum and r.m.s. of xe, ye, θe over a window,
  from the controller's error (estimated pose, as the paper's Table 2 reports what the
  chair measured) or from the true pose (:class:`ErrorSource`).
* Accelerations of the simulated body, sampled at Tc: longitudinal a_x = dv_r/dt and
  lateral a_y = v_r·ω_r of the true motion; a_z = 0 in the plane unless a vertical signal
  is given. ``a_wx, a_wy, a_wz`` are their plain r.m.s. values and ``a_w`` is eq. 15 with
  factor k (as the planner's per-segment figures); the ``*_weighted`` values use the
  ISO 2631-1 weightings (Wd on x, y; Wk on z), filtered causally from the start of the
  run (which starts at rest) and then averaged over the window.
* Estimation error (simulation only; a real chair cannot measure it): distance between
  the true and the estimated position, heading difference, and the true-pose tracking
  error ‖(xe, ye)‖ of the true pose (:func:`estimation_metrics`).
* Settling time: the first instant after which ‖(xe, ye)‖ stays below a threshold
  (5 cm) to the end of the run; ``None`` (NaN in arrays) if the error is above it at the
  end (:func:`settle_times`). The verdict uses the first instant *inside* the band
  (:func:`settle_entry_times`): with markers a late fix that moves the estimate by more
  than 5 cm pushes the first time to the end of the run (47 s on A–L against an entry at
  5.1 s, issue 24), so the entry is the one that means "reached the reference".
* Settling on the truth (:func:`truth_settling`): the same instants for the true pose,
  and how far the true pose is from the reference after the *controller* counts the run
  as settled — with odometry on path1 from a (−1, −1, 0) start the estimate enters the
  band at 5.45 s while the true pose is 0.44–0.90 m off for the rest of the run.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import Enum

import numpy as np

from comfort_planner.comfort.iso2631 import overall_aw, rms
from comfort_planner.comfort.weighting import Weighting, weight_signal
from smc.controller import wrap_angle
from smc.simulation import SimulationResult

__all__ = [
    "ErrorSource",
    "TrackingMetrics",
    "EstimationMetrics",
    "estimation_metrics",
    "position_error",
    "settle_times",
    "settle_entry_times",
    "TruthSettling",
    "truth_settling",
    "tracking_metrics",
    "SETTLE_THRESHOLD_M",
]

#: Settling threshold on ‖(xe, ye)‖, m.
SETTLE_THRESHOLD_M = 0.05


class ErrorSource(Enum):
    """Which pose the tracking errors are computed from."""

    #: The estimated pose the controller sees (what a real chair can report).
    ESTIMATED = "estimated"
    #: The simulated true pose.
    TRUE = "true"


def _errors(result: SimulationResult, source: ErrorSource):
    if source is ErrorSource.TRUE:
        return result.xe_true, result.ye_true, result.theta_e_true
    return result.xe, result.ye, result.theta_e


def settle_times(
    result: SimulationResult,
    threshold: float = SETTLE_THRESHOLD_M,
    source: ErrorSource = ErrorSource.ESTIMATED,
) -> np.ndarray:
    """Settling time of every run, s after the start; NaN where it never settles.

    Parameters
    ----------
    result : SimulationResult
        The batch.
    threshold : float
        Bound on ‖(xe, ye)‖, m.
    source : ErrorSource
        Error of the estimated or the true pose.

    Returns
    -------
    numpy.ndarray, shape (B,)
        ``t_s − t[0]`` with t_s the first controller instant from which
        ‖(xe, ye)‖ < threshold holds at every later instant.
    """
    xe, ye, _ = _errors(result, source)
    inside = np.hypot(xe, ye) < threshold
    n = inside.shape[1]
    # index of the last sample outside, per run (−1 if none)
    last_out = n - 1 - np.argmax(~inside[:, ::-1], axis=1)
    last_out = np.where(inside.all(axis=1), -1, last_out)
    first_in = last_out + 1
    t = result.t - result.t[0]
    out = np.full(xe.shape[0], np.nan)
    ok = first_in < n
    out[ok] = t[first_in[ok]]
    return out


@dataclass(frozen=True)
class TrackingMetrics:
    """Table-2 figures over a time window (SI units).

    Attributes
    ----------
    max_xe, rms_xe, max_ye, rms_ye : float
        Maximum absolute and r.m.s. longitudinal and lateral errors, m.
    max_theta_e, rms_theta_e : float
        Same for the heading error, rad.
    a_wx, a_wy, a_wz : float
        Unweighted r.m.s. of the body accelerations dv/dt, v·ω and vertical, m/s².
    a_w : float
        Eq. 15 of those with factor k, m/s².
    a_wx_weighted, a_wy_weighted, a_wz_weighted, a_w_weighted : float
        The same with ISO 2631-1 frequency weighting (Wd, Wd, Wk), m/s².
    start_s, end_s : float
        The window, s after the start of the run.
    """

    max_xe: float
    rms_xe: float
    max_ye: float
    rms_ye: float
    max_theta_e: float
    rms_theta_e: float
    a_wx: float
    a_wy: float
    a_wz: float
    a_w: float
    a_wx_weighted: float
    a_wy_weighted: float
    a_wz_weighted: float
    a_w_weighted: float
    start_s: float
    end_s: float

    def as_dict(self) -> dict:
        """Plain-JSON form (the report's ``metrics`` objects)."""
        return {k: float(v) for k, v in asdict(self).items()}


def tracking_metrics(
    result: SimulationResult,
    *,
    run: int = 0,
    start: float = 0.0,
    source: ErrorSource = ErrorSource.ESTIMATED,
    k: float = 1.4,
    vertical: np.ndarray | None = None,
) -> TrackingMetrics:
    """Table-2 figures of one run from ``start`` seconds after the start to the end.

    Parameters
    ----------
    result : SimulationResult
        The batch.
    run : int
        Which run of the batch.
    start : float
        Window start, s after ``result.t[0]`` (e.g. the settling time).
    source : ErrorSource
        Error of the estimated (default) or the true pose.
    k : float
        Eq. 15 factor on x and y (1.4 as in the paper).
    vertical : numpy.ndarray, optional
        Vertical body acceleration at the Tc instants ``result.t_fast``, m/s²; 0 if omitted.

    Returns
    -------
    TrackingMetrics
    """
    xe, ye, the = (a[run] for a in _errors(result, source))
    t = result.t - result.t[0]
    tf = result.t_fast - result.t_fast[0]
    end = float(t[-1])
    if not 0.0 <= start <= end:
        raise ValueError(f"window start {start!r} s is outside the run [0, {end}] s")
    sel = t >= start - 1e-9
    self_fast = tf >= start - 1e-9
    fs = 1.0 / result.tc
    ax = result.a_long_fast[run]
    ay = result.a_lat_fast[run]
    az = np.zeros_like(ax) if vertical is None else np.asarray(vertical, dtype=float)
    if az.shape != ax.shape:
        raise ValueError(f"vertical must have shape {ax.shape}, got {az.shape}")
    wx = weight_signal(Weighting.WD, ax, fs)
    wy = weight_signal(Weighting.WD, ay, fs)
    wz = weight_signal(Weighting.WK, az, fs)
    r = [rms(a[self_fast]) for a in (ax, ay, az)]
    rw = [rms(a[self_fast]) for a in (wx, wy, wz)]
    return TrackingMetrics(
        max_xe=float(np.max(np.abs(xe[sel]))),
        rms_xe=rms(xe[sel]),
        max_ye=float(np.max(np.abs(ye[sel]))),
        rms_ye=rms(ye[sel]),
        max_theta_e=float(np.max(np.abs(the[sel]))),
        rms_theta_e=rms(the[sel]),
        a_wx=r[0],
        a_wy=r[1],
        a_wz=r[2],
        a_w=overall_aw(r[0], r[1], r[2], k=k),
        a_wx_weighted=rw[0],
        a_wy_weighted=rw[1],
        a_wz_weighted=rw[2],
        a_w_weighted=overall_aw(rw[0], rw[1], rw[2], k=k),
        start_s=float(start),
        end_s=end,
    )


def position_error(result: SimulationResult) -> np.ndarray:
    """‖(x_true, y_true) − (x_est, y_est)‖ of every run at every controller instant,
    m, shape (B, n).

    Parameters
    ----------
    result : smc.simulation.SimulationResult
        The batched run.
    """
    return np.hypot(result.x_true - result.x_est, result.y_true - result.y_est)


@dataclass(frozen=True)
class EstimationMetrics:
    """How wrong the pose estimate is, over a time window (SI units; simulation only).

    Attributes
    ----------
    max_position, rms_position, final_position : float
        Maximum, r.m.s. and final ‖true − estimated position‖, m.
    max_heading : float
        Maximum |θ_true − θ_est| (wrapped), rad.
    max_true_tracking : float
        Maximum true-pose tracking error ‖(xe, ye)‖ (true pose against the desired
        one), m: what an observer on the floor would measure.
    start_s, end_s : float
        The window, s after the start of the run.
    """

    max_position: float
    rms_position: float
    final_position: float
    max_heading: float
    max_true_tracking: float
    start_s: float
    end_s: float

    def as_dict(self) -> dict:
        """Plain-JSON form (the report's ``estimation_error`` object)."""
        return {k: float(v) for k, v in asdict(self).items()}


def estimation_metrics(
    result: SimulationResult, *, run: int = 0, start: float = 0.0
) -> EstimationMetrics:
    """Estimation-error figures of one run from ``start`` s after the start to the end.

    Parameters
    ----------
    result : SimulationResult
        The batch.
    run : int
        Which run.
    start : float
        Window start, s after ``result.t[0]``.
    """
    t = result.t - result.t[0]
    end = float(t[-1])
    if not 0.0 <= start <= end:
        raise ValueError(f"window start {start!r} s is outside the run [0, {end}] s")
    sel = t >= start - 1e-9
    pe = position_error(result)[run][sel]
    he = np.abs(wrap_angle(result.theta_true[run] - result.theta_est[run]))[sel]
    te = np.hypot(result.xe_true[run], result.ye_true[run])[sel]
    return EstimationMetrics(
        max_position=float(np.max(pe)),
        rms_position=rms(pe),
        final_position=float(pe[-1]),
        max_heading=float(np.max(he)),
        max_true_tracking=float(np.max(te)),
        start_s=float(start),
        end_s=end,
    )


def settle_entry_times(
    result: SimulationResult,
    threshold: float = SETTLE_THRESHOLD_M,
    source: ErrorSource = ErrorSource.ESTIMATED,
) -> np.ndarray:
    """The first instant at which ‖(xe, ye)‖ is below ``threshold``, s after the start,
    per run; NaN where it never is. This is the settling instant of the verdict
    (:class:`smc.verdict.TrackThresholds`), where :func:`settle_times` asks the error to
    stay below the threshold to the end of the run.

    Parameters
    ----------
    result : SimulationResult
        The batch.
    threshold : float
        Bound on ‖(xe, ye)‖, m.
    source : ErrorSource
        Error of the estimated or the true pose.
    """
    xe, ye, _ = _errors(result, source)
    inside = np.hypot(xe, ye) < threshold
    t = result.t - result.t[0]
    first = np.argmax(inside, axis=1)
    return np.where(inside.any(axis=1), t[first], np.nan)


@dataclass(frozen=True)
class TruthSettling:
    """Settling judged on the estimate and on the truth (issue 24; simulation only).

    The controller counts a run as settled when *its* error (estimated pose) enters the
    band; a real chair cannot know how far its true pose then is from the reference.
    This says it. Times in s after the start, distances in m; None where an instant
    never comes.

    Attributes
    ----------
    threshold_m : float
        The band on ‖(xe, ye)‖, m.
    entered_s : float or None
        The controller's error first inside the band (the verdict's settling instant).
    entered_true_s : float or None
        The true pose's error first inside the band.
    settled_s : float or None
        The controller's error inside the band from then to the end (the report's
        ``settle_time_s``).
    settled_true_s : float or None
        The same for the true pose.
    estimate_error_at_entry_m : float or None
        ‖true − estimated position‖ at ``entered_s``.
    true_error_after_entry_m : float or None
        Max ‖(xe, ye)‖ of the true pose from ``entered_s`` to the end.
    true_max_xe_after_entry_m, true_max_ye_after_entry_m : float or None
        Max |xe| and |ye| of the true pose from ``entered_s`` on.
    true_error_after_true_entry_m : float or None
        Max ‖(xe, ye)‖ of the true pose from ``entered_true_s`` on.
    """

    threshold_m: float
    entered_s: float | None
    entered_true_s: float | None
    settled_s: float | None
    settled_true_s: float | None
    estimate_error_at_entry_m: float | None
    true_error_after_entry_m: float | None
    true_max_xe_after_entry_m: float | None
    true_max_ye_after_entry_m: float | None
    true_error_after_true_entry_m: float | None

    def as_dict(self) -> dict:
        """Plain-JSON form (the report's ``settling``)."""
        return asdict(self)


def truth_settling(
    result: SimulationResult, threshold: float = SETTLE_THRESHOLD_M, run: int = 0
) -> TruthSettling:
    """:class:`TruthSettling` of run ``run`` of ``result``.

    Parameters
    ----------
    result : SimulationResult
        The batch.
    threshold : float
        Bound on ‖(xe, ye)‖, m.
    run : int
        Which run.
    """

    def opt(v: float) -> float | None:
        return None if not np.isfinite(v) else float(v)

    t = result.t - result.t[0]
    entry = settle_entry_times(result, threshold)[run]
    entry_true = settle_entry_times(result, threshold, ErrorSource.TRUE)[run]
    te = np.hypot(result.xe_true[run], result.ye_true[run])
    pe = position_error(result)[run]
    after = {}
    if np.isfinite(entry):
        k = int(np.searchsorted(t, entry))
        after = dict(
            estimate_error_at_entry_m=float(pe[k]),
            true_error_after_entry_m=float(te[k:].max()),
            true_max_xe_after_entry_m=float(np.abs(result.xe_true[run, k:]).max()),
            true_max_ye_after_entry_m=float(np.abs(result.ye_true[run, k:]).max()),
        )
    true_after = None
    if np.isfinite(entry_true):
        true_after = float(te[int(np.searchsorted(t, entry_true)) :].max())
    return TruthSettling(
        threshold_m=float(threshold),
        entered_s=opt(entry),
        entered_true_s=opt(entry_true),
        settled_s=opt(settle_times(result, threshold)[run]),
        settled_true_s=opt(settle_times(result, threshold, ErrorSource.TRUE)[run]),
        estimate_error_at_entry_m=after.get("estimate_error_at_entry_m"),
        true_error_after_entry_m=after.get("true_error_after_entry_m"),
        true_max_xe_after_entry_m=after.get("true_max_xe_after_entry_m"),
        true_max_ye_after_entry_m=after.get("true_max_ye_after_entry_m"),
        true_error_after_true_entry_m=true_after,
    )
