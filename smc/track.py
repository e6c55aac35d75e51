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
    TrackingMetrics,
    TruthSettling,
    estimation_metrics,
    settle_times,
    truth_settling,
)
from smc.metrics import tracking_metrics as _metrics
from smc.odometry import Estimator, Odometry
from smc.plant import PlantParameters
from smc.reference import Reference
from smc.simulation import SimulationResult, check_steps, simulate
from smc.verdict import NavigationStatus, TrackThresholds, TrackVerdict

__all__ = [
    "ControllerKind",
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
        send it over the chair's bus; 0 is the paper's idealisation). Measured with the
        default thresholds (README): SM-TT holds them up to 3 periods on A–L and 2 on
        path1 (then the tracked a_w exceeds its tolerance; the error bound goes at 7),
        Kanayama up to 3 on A–L and 2 on path1 (then it oscillates, a_w 0.7–0.9).
    k_factor : float
        Eq. 15 factor on x and y of the tracked a_w; give the plan's
        (``Limits.k_factor``) so the tracked and the planned a_w compare.
    thresholds : TrackThresholds
        When the run counts as outside its limits (:meth:`TrackResult.verdict`).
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
    k_factor: float = 1.4
    thresholds: TrackThresholds = field(default_factory=TrackThresholds)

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
        if not (math.isfinite(self.k_factor) and self.k_factor > 0.0):
            raise ValueError(f"k_factor must be a positive number, got {self.k_factor!r}")


def make_controller(options: TrackOptions) -> Controller:
    """The controller ``options`` ask for.

    Parameters
    ----------
    options : TrackOptions
        The tracking options.
    """
    if options.controller is ControllerKind.KANAYAMA:
        return KanayamaController(options.kanayama_gains, period=options.period)
    surface = (
        SurfaceKind.PAPER if options.controller is ControllerKind.SMTT_PAPER
        else SurfaceKind.CORRECTED
    )  # fmt: skip
    return SMTTController(options.smtt_gains, surface, options.reaching, period=options.period)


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
            ``ok`` and one reason per failed check (settling, error after settling,
            tracked a_w against the bound with its tolerance, and the navigation lost
            when the integrity monitor says so); its ``navigation`` says whether the
            navigation degraded (:mod:`smc.verdict`).
        """
        th = self.options.thresholds if thresholds is None else thresholds
        reasons = []
        sim, band = self.simulation, self.options.settle_threshold
        err = np.hypot(sim.xe[0], sim.ye[0])
        inside = np.flatnonzero(err < band)
        if inside.size == 0:
            reasons.append(f"never settles (final error {err[-1]:.3f} m, threshold {band:g} m)")
        else:
            first = int(inside[0])
            t_in = float(sim.t[first] - sim.t[0])
            if t_in > th.settle_time_s:
                reasons.append(
                    f"settles at {t_in:.2f} s (error below {band:g} m), later than "
                    f"{th.settle_time_s:g} s"
                )
            worst = float(max(np.max(np.abs(sim.xe[0, first:])), np.max(np.abs(sim.ye[0, first:]))))
            if worst > th.error_after_settling_m:
                reasons.append(
                    f"error after settling {worst:.4f} m above {th.error_after_settling_m:g} m"
                )
        if th.aw_max is not None:
            aw = self.table_metrics.a_w
            bound = th.aw_max * (1.0 + th.aw_tolerance)
            if not aw <= bound:
                reasons.append(
                    f"tracked a_w {aw:.3f} m/s² (k = {self.options.k_factor:g}) above the "
                    f"bound {th.aw_max:g} m/s² + {100 * th.aw_tolerance:g} % = {bound:.3f}"
                )
        nav = self.navigation_status()
        if nav.failure is not None:  # lost navigation is not a pass, whatever the errors say
            reasons.append(nav.failure)
        return TrackVerdict(ok=not reasons, reasons=tuple(reasons), thresholds=th, navigation=nav)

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
            "k_factor": o.k_factor,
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
    controller = make_controller(options)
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
    )
    k = options.k_factor
    settle = settle_times(batch, options.settle_threshold)
    settle_true = settle_times(batch, options.settle_threshold, ErrorSource.TRUE)
    out = []
    for i in range(runs):
        sim = batch.select(i)
        ts = _none_if_nan(settle[i])
        ts_true = _none_if_nan(settle_true[i])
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
            )
        )
    return tuple(out)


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
    return (
        f"{name}: {settle}; {window}: "
        f"Max xe {m.max_xe:.4f} RMS xe {m.rms_xe:.4f} m | "
        f"Max ye {m.max_ye:.4f} RMS ye {m.rms_ye:.4f} m | "
        f"Max θe {m.max_theta_e:.4f} RMS θe {m.rms_theta_e:.4f} rad | "
        f"a_wx {m.a_wx:.4f} a_wy {m.a_wy:.4f} a_wz {m.a_wz:.4f} a_w {m.a_w:.4f} m/s² "
        f"(k = {o.k_factor:g}) | verdict: {result.verdict().describe()}"
    )
