"""One tracking verification: reference in, simulated run, Table-2 report out.

This is what ``track`` runs and what ``plan --track`` calls:

>>> options = TrackOptions(init_error=(-1.0, -1.0, 0.0))  # doctest: +SKIP
>>> result = track_trajectory(reference, options)        # doctest: +SKIP
>>> result.report()["settle_time_s"]                     # doctest: +SKIP
>>> write_track_csv(result, "track.csv")                 # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from smc.controller import (
    Controller,
    KanayamaController,
    KanayamaGains,
    ReachingLaw,
    SMTTController,
    SMTTGains,
    SurfaceKind,
)
from smc.ekf import MarkerEKF
from smc.metrics import (
    SETTLE_THRESHOLD_M,
    ErrorSource,
    EstimationMetrics,
    SegmentTrackedComfort,
    TrackingMetrics,
    TruthSettling,
    estimation_metrics,
    segment_tracked_comfort,
    settle_times,
    truth_settling,
)
from smc.metrics import tracking_metrics as _metrics
from smc.odometry import Estimator, Odometry
from smc.plant import PlantParameters
from smc.reference import PlanInfo, Reference
from smc.simulation import CommandShaping, SimulationResult, check_steps, simulate
from smc.verdict import (
    FROM_PLAN,
    PAPER_AW_MAX,
    FromPlan,
    NavigationStatus,
    TrackThresholds,
    TrackVerdict,
    judge_run,
    settle_index,
)

__all__ = [
    "ControllerKind",
    "LimitSource",
    "UsedLimit",
    "UsedLimits",
    "resolve_limits",
    "segment_table",
    "TrackOptions",
    "TrackResult",
    "make_controller",
    "track_trajectory",
    "track_batch",
    "write_track_csv",
    "table2_line",
    "TRACK_CSV_COLUMNS",
]


class ControllerKind(Enum):
    """Tracking law to verify with."""

    #: SM-TT with the corrected, mirror-symmetric surface (default).
    SMTT = "smtt"
    #: SM-TT exactly as printed (eq. 11 with sgn(ye)); for reproduction only.
    SMTT_PAPER = "smtt-paper"
    #: Kanayama et al. (1990), for comparison.
    KANAYAMA = "kanayama"


@dataclass(frozen=True)
class TrackOptions:
    """How to verify a trajectory in closed loop.

    Parameters
    ----------
    controller : ControllerKind
        Tracking law.
    reaching : ReachingLaw
        Reaching law of the SM-TT laws (ignored by Kanayama).
    init_error : tuple of float
        Initial (xe, ye, θe) in the desired frame, m, m, rad.
    seed : int
        Random seed of the simulation.
    period : float
        Controller period Ts, s.
    plant : PlantParameters
        The simulated chair; default :meth:`PlantParameters.realistic` (typical
        wheel-radius and track mismatch, slip, a rough floor).
    smtt_gains, kanayama_gains
        Controller gains.
    estimator : callable or None
        ``estimator(plant) -> Estimator``; None = odometry. Marker navigation:
        :class:`smc.navigation.MarkerNavigation`.
    settle_threshold : float
        Settling bound on ‖(xe, ye)‖, m.
    extra_time : float
        Simulated time after the reference ends, s.
    latency : int
        Controller periods between sensing and actuation (default 1: the encoders read at
        t_k give a command that the drives apply from t_{k+1}, the time to compute it and
        send it over the chair's bus; 0 is the paper's idealisation). Measured under the
        per-segment verdict on closed-loop certified plans (issue 21, reference fed at
        5 ms): SM-TT holds it up to 7 periods on A–L and 6 on path1, Kanayama up to 8
        on both (docs: "Closed-loop comfort").
    k_factor : float or FromPlan
        Eq. 15 factor on x and y of the tracked a_w: :data:`~smc.verdict.FROM_PLAN`
        (default) takes the plan's (``Limits.k_factor``) from the reference, 1.4 without
        one; a number overrides it.
    thresholds : TrackThresholds
        When the run counts as outside its limits (:meth:`TrackResult.verdict`).
    a_max : float or FromPlan
        Comfort bound of the SM-TT recovery (|dv_c/dt| and |v_c·ω_c|, m/s²), replacing
        ``smtt_gains.accel_limit``: :data:`~smc.verdict.FROM_PLAN` (default) takes the
        plan's ``Limits.a_max``, the gains' own without a plan; a number overrides both.
    shaping : CommandShaping
        What the wheel loops receive between controller instants (default the reference
        at the 5 ms inner rate plus the held correction, :class:`smc.simulation.CommandShaping`).
    """

    controller: ControllerKind = ControllerKind.SMTT
    reaching: ReachingLaw = ReachingLaw.PROPORTIONAL
    init_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0
    period: float = 0.05
    plant: PlantParameters = field(default_factory=PlantParameters.realistic)
    smtt_gains: SMTTGains = field(default_factory=SMTTGains)
    kanayama_gains: KanayamaGains = field(default_factory=KanayamaGains)
    estimator: Callable[[PlantParameters], Estimator] | None = None
    settle_threshold: float = SETTLE_THRESHOLD_M
    extra_time: float = 0.0
    latency: int = 1
    k_factor: float | FromPlan = FROM_PLAN
    thresholds: TrackThresholds = field(default_factory=TrackThresholds)
    a_max: float | FromPlan = FROM_PLAN
    shaping: CommandShaping = CommandShaping.REFERENCE_5MS

    def __post_init__(self) -> None:
        e = tuple(float(v) for v in self.init_error)
        if len(e) != 3 or not all(math.isfinite(v) for v in e):
            raise ValueError(f"init_error must be three finite numbers, got {self.init_error!r}")
        object.__setattr__(self, "init_error", e)
        object.__setattr__(self, "controller", ControllerKind(self.controller))
        object.__setattr__(self, "reaching", ReachingLaw(self.reaching))
        if not self.settle_threshold > 0.0:
            raise ValueError("settle_threshold must be positive")
        if isinstance(self.latency, bool) or int(self.latency) != self.latency or self.latency < 0:
            raise ValueError(f"latency must be a non-negative integer, got {self.latency!r}")
        object.__setattr__(self, "latency", int(self.latency))
        object.__setattr__(self, "shaping", CommandShaping(self.shaping))
        for name in ("k_factor", "a_max"):
            v = getattr(self, name)
            if v is not FROM_PLAN and not (
                isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0
            ):
                raise ValueError(f"{name} must be a positive number or FROM_PLAN, got {v!r}")


class LimitSource(Enum):
    """Where a limit the tracker used came from."""

    #: The plan the reference came from (:attr:`smc.reference.Reference.plan`).
    PLAN = "plan"
    #: Given explicitly in the options (or the controller gains).
    OPTIONS = "options"
    #: The paper's default (no plan, nothing given).
    DEFAULT = "default"


@dataclass(frozen=True)
class UsedLimit:
    """A limit the tracker used and where it came from.

    Attributes
    ----------
    value : float or None
        The value (None: not checked).
    source : LimitSource
        Its origin.
    """

    value: float | None
    source: LimitSource


@dataclass(frozen=True)
class UsedLimits:
    """The k factor, a_w bound and recovery a_max a run was tracked and judged with.

    Attributes
    ----------
    k_factor : UsedLimit
        Eq. 15 factor of the tracked a_w.
    aw_max : UsedLimit
        The per-segment a_w bound of the verdict, m/s² (``options.thresholds``).
    a_max : UsedLimit
        The SM-TT recovery's acceleration bound, m/s².
    """

    k_factor: UsedLimit
    aw_max: UsedLimit
    a_max: UsedLimit

    def as_dict(self) -> dict:
        """Plain-JSON form: ``{"k_factor": {"value": 1.4, "source": "plan"}, …}``."""
        return {
            name: {"value": getattr(self, name).value, "source": getattr(self, name).source.value}
            for name in ("k_factor", "aw_max", "a_max")
        }


def resolve_limits(
    reference: Reference, options: TrackOptions, thresholds: TrackThresholds | None = None
) -> UsedLimits:
    """The k factor, a_w bound and a_max of ``options``, :data:`~smc.verdict.FROM_PLAN`
    resolved from ``reference.plan`` (the paper's 1.4 and 0.31 and the gains' a_max
    without a plan).

    Parameters
    ----------
    reference : Reference
        The reference tracked (its ``plan`` may carry the limits).
    options : TrackOptions
        The options.
    thresholds : TrackThresholds, optional
        The verdict's thresholds (default ``options.thresholds``).
    """
    plan = reference.plan
    th = options.thresholds if thresholds is None else thresholds

    def pick(value, planned, default) -> UsedLimit:
        if value is not FROM_PLAN:
            return UsedLimit(None if value is None else float(value), LimitSource.OPTIONS)
        if planned is not None:
            return UsedLimit(float(planned), LimitSource.PLAN)
        return UsedLimit(default, LimitSource.DEFAULT)

    a_max = pick(options.a_max, None if plan is None else plan.a_max, None)
    if a_max.value is None:  # no plan, nothing given: the gains' own bound
        a_max = UsedLimit(float(options.smtt_gains.accel_limit), LimitSource.OPTIONS)
    return UsedLimits(
        k_factor=pick(options.k_factor, None if plan is None else plan.k_factor, 1.4),
        aw_max=pick(th.aw_max, None if plan is None else plan.aw_max, PAPER_AW_MAX),
        a_max=a_max,
    )


def make_controller(options: TrackOptions, a_max: float | None = None) -> Controller:
    """The controller ``options`` ask for.

    Parameters
    ----------
    options : TrackOptions
        The tracking options.
    a_max : float, optional
        The SM-TT recovery's acceleration bound, m/s², replacing
        ``options.smtt_gains.accel_limit`` (:func:`resolve_limits`); None keeps the gains'.
    """
    if options.controller is ControllerKind.KANAYAMA:
        return KanayamaController(options.kanayama_gains, period=options.period)
    surface = (
        SurfaceKind.PAPER if options.controller is ControllerKind.SMTT_PAPER
        else SurfaceKind.CORRECTED
    )  # fmt: skip
    gains = options.smtt_gains
    if a_max is not None and a_max != gains.accel_limit:
        import dataclasses

        gains = dataclasses.replace(gains, accel_limit=float(a_max))
    return SMTTController(gains, surface, options.reaching, period=options.period)


@dataclass(frozen=True, eq=False)
class TrackResult:
    """A verified run (batch of one) with its Table-2 figures.

    Attributes
    ----------
    reference : Reference
        What was tracked.
    options : TrackOptions
        How.
    simulation : SimulationResult
        All time series (B = 1).
    settle_time_s : float or None
        Settling time of the controller's error, s (None if never).
    metrics : TrackingMetrics or None
        Figures after settling (None if never settled).
    metrics_whole_run : TrackingMetrics
        Figures over the whole run.
    settle_time_true_s : float or None
        Settling time of the true-pose error, s.
    metrics_true : TrackingMetrics or None
        True-pose figures after that settling.
    estimation : EstimationMetrics or None
        How wrong the pose estimate was over the whole run (true − estimated).
    estimator : Estimator or None
        The estimator after the run (a :class:`~smc.ekf.MarkerEKF` keeps its detection
        log), None if not kept.
    run : int
        Index of this run in the batch the estimator served (:func:`track_batch`).
    segments : tuple of SegmentTrackedComfort
        Planned against tracked comfort of every waypoint segment (the reference's
        :class:`~smc.reference.PlanInfo`). Without one, a single window
        ``"whole reference"`` (from the settling instant when the run starts with an
        error, as :attr:`table_metrics`).
    limits_used : UsedLimits or None
        The k factor, a_w bound and recovery a_max used, and where each came from.
    """

    reference: Reference
    options: TrackOptions
    simulation: SimulationResult
    settle_time_s: float | None
    metrics: TrackingMetrics | None
    metrics_whole_run: TrackingMetrics
    settle_time_true_s: float | None
    metrics_true: TrackingMetrics | None
    estimation: EstimationMetrics | None = None
    estimator: Estimator | None = None
    run: int = 0
    segments: tuple[SegmentTrackedComfort, ...] = ()
    limits_used: UsedLimits | None = None

    @property
    def k_factor(self) -> float:
        """The eq.-15 factor the tracked a_w was computed with."""
        if self.limits_used is None:
            return resolve_limits(self.reference, self.options).k_factor.value
        return float(self.limits_used.k_factor.value)

    @property
    def segment_a_w(self) -> np.ndarray:
        """Tracked a_w of every segment, m/s² (eq. 15, the plan's k)."""
        return np.array([s.a_w for s in self.segments])

    @property
    def worst_segment(self) -> SegmentTrackedComfort | None:
        """The segment with the largest tracked a_w among those judged (all of them if
        none is judged); None without segments."""
        pool = [s for s in self.segments if s.judged and s.samples] or [
            s for s in self.segments if s.samples
        ]
        return max(pool, key=lambda s: s.a_w) if pool else None

    @property
    def table_metrics(self) -> TrackingMetrics:
        """The figures a results table shows: over the whole run when the run starts
        without initial error (as the paper's Tables 2 and 3), else after settling (the
        whole run if it never settles)."""
        if not any(self.options.init_error) or self.metrics is None:
            return self.metrics_whole_run
        return self.metrics

    def verdict(self, thresholds: TrackThresholds | None = None) -> TrackVerdict:
        """Check the run against ``thresholds`` (default ``options.thresholds``).

        Parameters
        ----------
        thresholds : TrackThresholds, optional
            The pass criteria; default ``options.thresholds``.

        Returns
        -------
        TrackVerdict
            Every check (:mod:`smc.verdict`: settling, error after settling, tracked a_w
            of every judged segment against the plan's bound, the true footprint's
            lateral excursion, and the navigation not lost when the integrity monitor
            ran), with its value and limit; ``ok`` when all hold. Its ``navigation`` says
            whether the navigation degraded (a pass, not :attr:`~TrackVerdict.clean`).
        """
        th = self.options.thresholds if thresholds is None else thresholds
        used = resolve_limits(self.reference, self.options, th)
        return judge_run(
            self.simulation,
            self.segments,
            th,
            settle_threshold=self.options.settle_threshold,
            aw_max=used.aw_max.value,
            k_factor=self.k_factor,
            navigation=self.navigation_status(),
        )

    def truth_settling(self) -> TruthSettling:
        """When the estimate and the truth enter the settling band, and how far the true
        pose is from the reference after the controller counts the run as settled
        (:func:`smc.metrics.truth_settling`; simulation only)."""
        return truth_settling(self.simulation, self.options.settle_threshold)

    def navigation_status(self) -> NavigationStatus:
        """The navigation integrity of this run (:class:`~smc.verdict.NavigationStatus`;
        unmonitored without the marker EKF's integrity monitor)."""
        return NavigationStatus.from_summary(self.navigation_summary().get("integrity"))

    def navigation_summary(self) -> dict:
        """Plain-JSON summary of the pose estimation (mode, marker detections)."""
        est = self.estimator
        if isinstance(est, MarkerEKF):
            return est.summary(self.run)
        if est is None or isinstance(est, Odometry):
            return {"mode": "odometry"}
        return {"mode": type(est).__name__}

    def report(self) -> dict:
        """Plain-JSON report (the ``track`` JSON and the ``track`` object of ``plan``'s)."""
        sim, o = self.simulation, self.options
        g = o.smtt_gains
        controller = {"kind": o.controller.value}
        if o.controller is ControllerKind.KANAYAMA:
            kg = o.kanayama_gains
            controller["gains"] = {"kx": kg.kx, "ky": kg.ky, "ktheta": kg.ktheta}
        else:
            controller["surface"] = (
                "paper" if o.controller is ControllerKind.SMTT_PAPER else "corrected"
            )
            controller["reaching"] = o.reaching.value
            controller["gains"] = {
                "k0": g.k0, "k1": g.k1, "k2": g.k2, "p1": g.p1, "p2": g.p2,
                "q1": g.q1, "q2": g.q2, "boundary": g.boundary,
            }  # fmt: skip
        volt = np.concatenate([sim.volt_right_fast[0], sim.volt_left_fast[0]])
        vmax = o.plant.motor.supply_voltage
        return {
            "controller": controller,
            "init_error": list(o.init_error),
            "seed": o.seed,
            "run": self.run,
            "ts_s": sim.period,
            "latency_periods": o.latency,
            "tc_s": sim.tc,
            "duration_s": float(sim.t[-1] - sim.t[0]),
            "errors_from": "estimated pose (what the controller sees)",
            "settle_threshold_m": o.settle_threshold,
            "settle_time_s": self.settle_time_s,
            "metrics": None if self.metrics is None else self.metrics.as_dict(),
            "metrics_whole_run": self.metrics_whole_run.as_dict(),
            "true_pose": {
                "settle_time_s": self.settle_time_true_s,
                "metrics": None if self.metrics_true is None else self.metrics_true.as_dict(),
            },
            # settling judged on the estimate and on the truth (smc.metrics.TruthSettling)
            "settling": self.truth_settling().as_dict(),
            "final_error": {
                "xe": float(sim.xe[0, -1]),
                "ye": float(sim.ye[0, -1]),
                "theta_e": float(sim.theta_e[0, -1]),
            },
            "max_speed_mps": float(np.max(np.abs(sim.v_fast[0]))),
            "voltage_saturated_fraction": float(np.mean(np.abs(volt) >= vmax * (1 - 1e-9))),
            "current_limited_fraction": float(np.mean(sim.current_limited_fast[0])),
            "current_limit_a": o.plant.motor.current_limit,
            "traction_limited_fraction": float(np.mean(sim.traction_limited_fast[0])),
            "traction_limit_mps2": o.plant.body.traction_accel,
            "max_motor_current_a": float(
                max(
                    np.max(np.abs(sim.current_right_fast[0])),
                    np.max(np.abs(sim.current_left_fast[0])),
                )
            ),  # fmt: skip
            "k_factor": self.k_factor,
            "command_shaping": sim.shaping.value,
            "limits_used": None if self.limits_used is None else self.limits_used.as_dict(),
            "plan": None if self.reference.plan is None else self.reference.plan.as_dict(),
            "segments": [seg.as_dict() for seg in self.segments],
            "worst_segment": None if self.worst_segment is None else self.worst_segment.name,
            "worst_segment_a_w": (
                None if self.worst_segment is None else float(self.worst_segment.a_w)
            ),
            "odometry_errors": {
                "wheel_radius_right": o.plant.errors.wheel_radius_right,
                "wheel_radius_left": o.plant.errors.wheel_radius_left,
                "track_width": o.plant.errors.track_width,
                "slip_std": o.plant.errors.slip_std,
                "floor_roughness": o.plant.body.rolling_resistance_std,
                "encoder_counts_per_rev": o.plant.encoder.counts_per_wheel_rev,
            },
            "navigation": self.navigation_summary(),
            "estimation_error": None if self.estimation is None else self.estimation.as_dict(),
            "verdict": self.verdict().as_dict(),
        }


def _none_if_nan(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def track_trajectory(reference: Reference, options: TrackOptions = TrackOptions()) -> TrackResult:
    """Simulate tracking ``reference`` once and compute its Table-2 figures.

    Parameters
    ----------
    reference : Reference
        The trajectory to verify (e.g. ``Reference.from_trajectory(plan, dt)``).
    options : TrackOptions
        Controller, initial error, seed, plant.

    Returns
    -------
    TrackResult
    """
    return track_batch(reference, options, 1)[0]


def track_batch(
    reference: Reference, options: TrackOptions = TrackOptions(), runs: int = 1
) -> tuple[TrackResult, ...]:
    """Simulate ``runs`` trials of ``options`` as one vectorised batch.

    All runs start from ``options.init_error``; they differ in their random draws
    (encoder phases, wheel slip, floor disturbances, marker sensing), which come from one
    generator seeded with ``options.seed`` — run i is column i of the batch, so trial i
    of a batch is not the same draw as a single run with seed ``seed + i``.

    Parameters
    ----------
    reference : Reference
        The sampled trajectory to track.
    options : TrackOptions
        Controller, plant, initial error, seed and pass criteria, shared by all runs.
    runs : int
        Number of runs in the batch (≥ 1).

    Returns
    -------
    tuple of TrackResult
        One per run, ``result.run`` its index; each has ``options`` unchanged.
    """
    if int(runs) != runs or runs < 1:
        raise ValueError(f"runs must be a positive integer, got {runs!r}")
    runs = int(runs)
    used = resolve_limits(reference, options)
    controller = make_controller(options, used.a_max.value)
    # Sized before the per-run arrays (initial errors, estimator state) are allocated.
    check_steps(reference.duration, options.extra_time, controller.period, runs)
    estimator = None if options.estimator is None else options.estimator(options.plant)
    batch = simulate(
        reference,
        controller,
        plant=options.plant,
        estimator=estimator,
        init_error=np.tile(np.asarray(options.init_error, dtype=float), (runs, 1)),
        seed=options.seed,
        extra_time=options.extra_time,
        latency=options.latency,
        shaping=options.shaping,
    )
    k = float(used.k_factor.value)
    settle = settle_times(batch, options.settle_threshold)
    settle_true = settle_times(batch, options.settle_threshold, ErrorSource.TRUE)
    out = []
    for i in range(runs):
        sim = batch.select(i)
        ts = _none_if_nan(settle[i])
        ts_true = _none_if_nan(settle_true[i])
        # With an initial error the segments before the verdict's settling instant hold
        # the recovery: shown, not judged (smc.verdict).
        judged_from = None
        if any(options.init_error):
            first = settle_index(sim, options.settle_threshold)
            judged_from = float("inf") if first is None else float(sim.t[first])
        plan = reference.plan
        if plan is None:  # one window: the whole reference, from the settling instant
            start = judged_from if judged_from is not None and np.isfinite(judged_from) else None
            plan = PlanInfo.whole(reference, start)
        segments = segment_tracked_comfort(
            sim, plan, k=k, judged_from=judged_from, bound=used.aw_max.value
        )
        out.append(
            TrackResult(
                reference=reference,
                options=options,
                simulation=sim,
                settle_time_s=ts,
                metrics=None if ts is None else _metrics(sim, start=ts, k=k),
                metrics_whole_run=_metrics(sim, k=k),
                settle_time_true_s=ts_true,
                metrics_true=(
                    None
                    if ts_true is None
                    else _metrics(sim, start=ts_true, source=ErrorSource.TRUE, k=k)
                ),  # fmt: skip
                estimation=estimation_metrics(sim),
                estimator=estimator,
                run=i,
                segments=segments,
                limits_used=used,
            )
        )
    return tuple(out)


def segment_table(result: TrackResult) -> str:
    """Per-segment text table of a run: planned and tracked a_w (eq. 15 and Wd), the ratio,
    the bound and whether the segment holds it (``recovery`` where not judged).

    Parameters
    ----------
    result : TrackResult
        The run.
    """
    segs = result.segments
    width = max([8, *(len(s.name) for s in segs)])
    lines = [
        f"{'segment':>{width}} {'window s':>15} {'planned':>8} {'tracked':>8} {'ratio':>6} "
        f"{'Wd plan':>8} {'Wd track':>8} {'bound':>6}  verdict   (a_w m/s², eq. 15, "
        f"k = {result.k_factor:g}; true 5 ms accelerations over the planned window)"
    ]
    for sg in segs:
        verdict = "recovery" if not sg.judged else ("ok" if sg.ok else "OVER")
        bound = "-" if sg.bound is None else f"{sg.bound:.3f}"
        lines.append(
            f"{sg.name:>{width}} {sg.t0_s:7.2f}-{sg.t1_s:<7.2f} {sg.planned_a_w:8.4f} "
            f"{sg.a_w:8.4f} {sg.ratio:6.3f} {sg.planned_a_w_weighted:8.4f} "
            f"{sg.a_w_weighted:8.4f} {bound:>6}  {verdict}"
        )
    return "\n".join(lines)


#: Columns of the track CSV (one row per controller instant; SI units).
TRACK_CSV_COLUMNS = (
    "t",
    "x_d", "y_d", "theta_d",
    "x_est", "y_est", "theta_est",
    "x_true", "y_true", "theta_true",
    "xe", "ye", "theta_e",
    "xe_true", "ye_true", "theta_e_true",
    "v_d", "omega_d", "v_c", "omega_c", "v_r", "omega_r",
    "wheel_ref_right", "wheel_ref_left", "wheel_right", "wheel_left",
)  # fmt: skip


def write_track_csv(result: TrackResult, path: str | os.PathLike) -> None:
    """Write the run's controller-rate series with :data:`TRACK_CSV_COLUMNS`.

    ``xe, ye, theta_e`` are the controller's (estimated-pose) errors; ``*_true`` those
    of the true pose; ``v_r, omega_r`` and ``wheel_*`` are true values; ``wheel_ref_*``
    the PI set-points (rad/s).

    Parameters
    ----------
    result : TrackResult
        The run.
    path : str or os.PathLike
        Destination CSV.
    """
    sim = result.simulation
    cols = [sim.t] + [getattr(sim, c)[0] for c in TRACK_CSV_COLUMNS[1:]]
    table = np.column_stack(cols)
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(",".join(TRACK_CSV_COLUMNS) + "\n")
        for row in table:
            f.write(",".join(f"{v:.10g}" for v in row) + "\n")


def table2_line(result: TrackResult) -> str:
    """A one-line Table-2 summary of :attr:`TrackResult.table_metrics` (after settling
    when the run starts with an error and settles, else the whole run).

    Parameters
    ----------
    result : TrackResult
        The run.
    """
    o = result.options
    name = o.controller.value
    if o.controller is not ControllerKind.KANAYAMA:
        name += f" ({o.reaching.value})"
    m = result.table_metrics
    settle = (
        "never settles" if result.settle_time_s is None
        else f"settles at {result.settle_time_s:.2f} s"
    )  # fmt: skip
    window = "whole run" if m is result.metrics_whole_run else "after settling"
    w = result.worst_segment
    worst = "" if w is None else f" | worst segment {w.name} a_w {w.a_w:.4f} m/s²"
    return (
        f"{name}: {settle}; {window}: "
        f"Max xe {m.max_xe:.4f} RMS xe {m.rms_xe:.4f} m | "
        f"Max ye {m.max_ye:.4f} RMS ye {m.rms_ye:.4f} m | "
        f"Max θe {m.max_theta_e:.4f} RMS θe {m.rms_theta_e:.4f} rad | "
        f"a_wx {m.a_wx:.4f} a_wy {m.a_wy:.4f} a_wz {m.a_wz:.4f} a_w {m.a_w:.4f} m/s² "
        f"(k = {result.k_factor:g}){worst} | verdict: {result.verdict().describe()}"
    )
