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
  than 5 cm pushes the first time to the end of the run (on A–L with markers 32 s median
  against an entry at 5.2 s; 47 s with the held 50 ms command, issue 24), so the entry is
  the one that means "reached the reference".
* Tracked comfort per waypoint segment (:func:`segment_tracked_comfort`): eq. 15 with
  the plan's k of the chair's *true* body accelerations at every Tc = 5 ms plant step —
  ``a_long_fast`` (dv/dt of the drive state, analytic, not a difference) and
  ``a_lat_fast = v_fast·omega_fast`` — over each segment's *planned* time window
  ``[t_i, t_{i+1})`` (the last one closed), beside the planned value. A sample j belongs
  to segment i if ``t_i ≤ t_fast[j] < t_{i+1}``; per axis the segment's value is the
  plain mean of the squared samples. Nothing is differentiated: twice-differentiated
  50 ms poses miss the 20 Hz command staircase, and at 5 ms the wheel slip noise would
  dominate. Checked against an exact sub-step integration of the drive model (issue 21),
  the point samples are 0.1–0.4 % above the exact mean square (slightly conservative).
  The Wd-weighted values are given beside it for ISO 2631-1 readers; the bound applies to
  the unweighted eq.-15 value, which is what the paper and the planner constrain.
* True footprint lateral excursion (:func:`footprint_lateral_excursion`): how far the
  true footprint sticks out sideways beyond the reference footprint — what a doorway on
  the reference path sees (the along-track error does not narrow a door; the heading
  does, 0.85·θe at the front corners).
* Settling on the truth (:func:`truth_settling`): the same instants for the true pose,
  and how far the true pose is from the reference after the *controller* counts the run
  as settled — with odometry on path1 from a (−1, −1, 0) start the estimate enters the
  band at 5.45 s while the true pose is 0.44–0.90 m off for the rest of the run.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from comfort_planner.comfort.iso2631 import overall_aw, rms
from comfort_planner.comfort.weighting import Weighting, weight_signal
from smc.controller import wrap_angle
from smc.reference import PlanInfo, window_mask
from smc.simulation import SimulationResult

if TYPE_CHECKING:  # pragma: no cover - typing only
    from comfort_planner.verification.footprint import Footprint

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
    "SegmentTrackedComfort",
    "segment_tracked_comfort",
    "segment_tracked_a_w",
    "footprint_lateral_excursion",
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


@dataclass(frozen=True)
class SegmentTrackedComfort:
    """Planned against tracked comfort of one waypoint segment (SI units).

    Attributes
    ----------
    name : str
        Segment name.
    t0_s, t1_s : float
        Its planned time window, s on the reference's clock.
    judged : bool
        Whether the verdict judges it: False for a segment that begins before the
        controller's error first settles (it holds the recovery from an initial error,
        not the plan's motion).
    bound : float or None
        The a_w bound it is judged against (the plan's aw_max, or a certified plan's
        segment bound is not used here: the promise is the plan's aw_max), m/s²; None
        when not checked.
    planned_a_w, planned_a_w_weighted : float
        The plan's a_w of the segment, eq. 15 and Wd-weighted, m/s².
    a_wx, a_wy : float
        Tracked r.m.s. of dv/dt and v·ω over the window, without k, m/s².
    a_w : float
        Tracked eq. 15 with the plan's k, m/s².
    a_w_weighted : float
        Tracked, Wd on both axes (causal from the start of the run), then eq. 15, m/s².
    samples : int
        Number of 5 ms samples in the window.
    """

    name: str
    t0_s: float
    t1_s: float
    judged: bool
    bound: float | None
    planned_a_w: float
    planned_a_w_weighted: float
    a_wx: float
    a_wy: float
    a_w: float
    a_w_weighted: float
    samples: int

    @property
    def ok(self) -> bool:
        """Within the bound, or not judged (recovery, no bound, no sample)."""
        if not self.judged or self.bound is None or self.samples == 0:
            return True
        return self.a_w <= self.bound

    @property
    def ratio(self) -> float:
        """Tracked over planned a_w (NaN for a planned 0)."""
        return self.a_w / self.planned_a_w if self.planned_a_w > 0.0 else float("nan")

    def as_dict(self) -> dict:
        """Plain-JSON form (the report's ``segments`` entries); NaN becomes null."""
        out = {}
        for k, v in asdict(self).items():
            out[k] = None if isinstance(v, float) and not np.isfinite(v) else v
        out["ok"] = self.ok
        return out


def _window_index(t_fast: np.ndarray, plan: PlanInfo) -> list[np.ndarray]:
    n = len(plan.segment_names)
    return [
        window_mask(t_fast, a, b, i == n - 1)
        for i, (a, b) in enumerate(zip(plan.segment_t0, plan.segment_t1, strict=True))
    ]


def segment_tracked_a_w(result: SimulationResult, plan: PlanInfo, k: float) -> np.ndarray:
    """Tracked eq.-15 a_w of every run and segment, m/s², shape (B, segments).

    Parameters
    ----------
    result : SimulationResult
        The batch.
    plan : smc.reference.PlanInfo
        The segment windows (the reference's clock, as ``result.t_fast``).
    k : float
        Eq. 15 factor on x and y.
    """
    t = np.asarray(result.t_fast)
    e = np.asarray(result.a_long_fast) ** 2 + np.asarray(result.a_lat_fast) ** 2
    out = np.full((e.shape[0], len(plan.segment_names)), np.nan)
    for i, sel in enumerate(_window_index(t, plan)):
        if sel.any():
            out[:, i] = k * np.sqrt(np.mean(e[:, sel], axis=1))
    return out


def segment_tracked_comfort(
    result: SimulationResult,
    plan: PlanInfo,
    *,
    k: float,
    run: int = 0,
    judged_from: float | None = None,
    bound: float | None = None,
) -> tuple[SegmentTrackedComfort, ...]:
    """Tracked comfort of every waypoint segment of one run (module notes).

    Parameters
    ----------
    result : SimulationResult
        The batch.
    plan : smc.reference.PlanInfo
        The segment windows and planned figures.
    k : float
        Eq. 15 factor on x and y (the plan's).
    run : int
        Which run of the batch.
    judged_from : float, optional
        Time (s, the reference's clock) from which segments are judged: a segment that
        begins earlier is marked ``judged=False`` (the recovery of an initial error).
        None: all segments are judged.
    bound : float, optional
        The a_w bound the segments are judged against, m/s² (None: not checked).

    Returns
    -------
    tuple of SegmentTrackedComfort
        One per segment, in path order.
    """
    t = np.asarray(result.t_fast)
    ax = np.asarray(result.a_long_fast[run])
    ay = np.asarray(result.a_lat_fast[run])
    fs = 1.0 / result.tc
    wx = weight_signal(Weighting.WD, ax, fs)
    wy = weight_signal(Weighting.WD, ay, fs)
    planned = plan.planned_a_w(k)
    planned_w = plan.planned_a_w_weighted(k)
    out = []
    for i, sel in enumerate(_window_index(t, plan)):
        count = int(np.count_nonzero(sel))
        if count:
            rx, ry = rms(ax[sel]), rms(ay[sel])
            rwx, rwy = rms(wx[sel]), rms(wy[sel])
        else:
            rx = ry = rwx = rwy = float("nan")
        t0 = plan.segment_t0[i]
        out.append(
            SegmentTrackedComfort(
                name=plan.segment_names[i],
                t0_s=t0,
                t1_s=plan.segment_t1[i],
                judged=judged_from is None or t0 >= judged_from - 1e-9,
                bound=bound,
                planned_a_w=planned[i],
                planned_a_w_weighted=planned_w[i],
                a_wx=rx,
                a_wy=ry,
                a_w=overall_aw(rx, ry, k=k),
                a_w_weighted=overall_aw(rwx, rwy, k=k),
                samples=count,
            )
        )
    return tuple(out)


def footprint_lateral_excursion(xe, ye, theta_e, footprint: Footprint | None = None) -> np.ndarray:
    """How far the true footprint sticks out sideways beyond the reference footprint, m.

    The footprint's corners ``(x_c, ±w/2)`` (``x_c`` its front and rear edges) are
    rotated by θe and shifted by (xe, ye) in the desired frame; the excursion is
    ``max |y_corner| − w/2`` over the corners: what a doorway on the reference path sees.
    The along-track error xe does not enter; for θe = 0 it is |ye|.

    Parameters
    ----------
    xe, ye : array_like
        True-pose tracking error in the desired frame, m (xe is not used).
    theta_e : array_like
        True heading error, rad.
    footprint : comfort_planner.verification.footprint.Footprint, optional
        The chair's outline (default ``DEFAULT_FOOTPRINT``, 1.10 × 0.68 m).
    """
    if footprint is None:
        from comfort_planner.verification.footprint import DEFAULT_FOOTPRINT

        footprint = DEFAULT_FOOTPRINT
    ye = np.asarray(ye, dtype=float)
    the = np.asarray(theta_e, dtype=float)
    w2 = footprint.half_width_m
    c, s = np.cos(the), np.sin(the)
    out = np.full(np.broadcast(ye, the).shape, -np.inf)
    for xc in (footprint.length_front_m, -footprint.length_rear_m):
        for yc in (w2, -w2):
            out = np.maximum(out, np.abs(ye + xc * s + yc * c) - w2)
    return out
