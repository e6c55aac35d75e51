"""One planning case, end to end: route → path → timing (→ closed-loop certification) →
verification → report → obstacles → closed-loop tracking, with a typed verdict.

This is what ``plan``, the notebooks and ``campaign`` run::

    from comfort_planner import Case, Limits, run_case

    result = run_case(Case("waypoints/AL.csv", "casadi", Limits(aw_max=0.25)))
    result.status            # Status.OK, or the kind of failure
    result.status.exit_code  # the CLI exit code of that verdict
    result.trajectory        # the planned Trajectory (None if planning failed)

A case never raises for a bad route, a failing planner, a collision, a violated limit
or a tracker that does not settle: the result says which (:class:`Status`) and why
(:attr:`CaseResult.error`, one line). Anything else that goes wrong inside a stage is
reported as that stage's failure (loading → ``BAD_INPUT``, planning, verification and
the sweep → ``PLANNER_FAILED``, tracking → ``TRACKING_FAILED``) with the exception's
type in the message, so a batch of cases always goes on.

Within a process, repeated cases reuse work: the route and its smooth path are cached by
the route's content (not its file name), obstacle maps by file and modification time,
and the CasADi NLP of each grid layout is built once (:mod:`comfort_planner.timing.casadi`
caches it per process), so a worker running many cases of one route builds each NLP once.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from enum import Enum
from functools import lru_cache
from typing import TYPE_CHECKING, Any

from comfort_planner.errors import (
    EXIT_COLLISION,
    EXIT_INPUT,
    EXIT_LIMITS,
    EXIT_OK,
    EXIT_PLANNER,
    ObstacleFileError,
    PathError,
    PlanningError,
    SizeError,
)
from comfort_planner.limits import Limits
from comfort_planner.trajectory.states import REST, PathState

if TYPE_CHECKING:  # pragma: no cover - typing only
    from comfort_planner.app.certification import (
        ClosedLoopCertificate,
        ClosedLoopCertification,
    )
    from comfort_planner.paths.smooth import PathOptions
    from comfort_planner.timing.registry import TimeParameterizer
    from comfort_planner.trajectory.trajectory import Trajectory
    from comfort_planner.verification.checks import Verification
    from comfort_planner.verification.footprint import SweepResult
    from comfort_planner.verification.obstacles import Obstacles
    from smc.navigation import TrialsResult
    from smc.track import TrackOptions, TrackResult
    from waypoints import Route

__all__ = [
    "Status",
    "TimingOptions",
    "RouteText",
    "Case",
    "CaseResult",
    "run_case",
    "worst_status",
    "plan",
]


class Status(Enum):
    """Verdict of one case; ``value`` is what tables and files show."""

    #: Planned, verified within its limits, clear of obstacles, tracked (if asked).
    OK = "ok"
    #: The route, the path through it, the obstacle map or an option is unusable.
    BAD_INPUT = "bad_input"
    #: The timing method found no trajectory (solver failure, iteration limit, …).
    PLANNER_FAILED = "planner_failed"
    #: The independent verification of the sampled trajectory found a limit exceeded.
    LIMITS_VIOLATED = "limits_violated"
    #: The swept footprint touches an obstacle.
    COLLISION = "collision"
    #: The closed-loop run (or one of its trials) is outside its thresholds
    #: (:class:`smc.verdict.TrackThresholds`: settling, error after settling, tracked a_w
    #: per segment, the true footprint's excursion, the navigation not lost with the
    #: integrity monitor), or closed-loop certification refused.
    TRACKING_FAILED = "tracking_failed"
    #: A campaign case whose worker process died every time it was run
    #: (:data:`comfort_planner.app.campaign.run.MAX_ATTEMPTS` submissions).
    WORKER_LOST = "worker_lost"

    @property
    def exit_code(self) -> int:
        """Exit code of this verdict (0 ok, 2 bad input, 3 planner, 4 collision, 5 limits or
        tracking)."""
        return _EXIT_CODES[self]

    @property
    def ok(self) -> bool:
        """True for :attr:`OK`."""
        return self is Status.OK


_EXIT_CODES = {
    Status.OK: EXIT_OK,
    Status.BAD_INPUT: EXIT_INPUT,
    Status.PLANNER_FAILED: EXIT_PLANNER,
    Status.LIMITS_VIOLATED: EXIT_LIMITS,
    Status.COLLISION: EXIT_COLLISION,
    Status.TRACKING_FAILED: EXIT_LIMITS,
    Status.WORKER_LOST: EXIT_PLANNER,
}

# Most severe first: what a set of cases reports when several fail differently.
_SEVERITY = (
    Status.BAD_INPUT,
    Status.WORKER_LOST,
    Status.PLANNER_FAILED,
    Status.COLLISION,
    Status.LIMITS_VIOLATED,
    Status.TRACKING_FAILED,
    Status.OK,
)


def worst_status(statuses) -> Status:
    """The most severe of ``statuses`` (bad input > planner failed > collision > limits
    violated > tracking failed > ok); :attr:`Status.OK` for none.

    Parameters
    ----------
    statuses : iterable of Status
        The verdicts to combine.
    """
    found = set(statuses)
    return next(s for s in _SEVERITY if s in found or s is Status.OK)


@dataclass(frozen=True)
class TimingOptions:
    """Options of the CasADi timing method when a case names it (``method="casadi"``).

    Parameters
    ----------
    ds : float
        Grid spacing along the path, m, in [1e-3, 10].
    max_iter : int
        IPOPT iteration limit (≥ 1).
    tuning : str
        How the baselines (toppra, ruckig) tune their bounds: ``"fast"`` (default) or
        ``"full"`` (the exhaustive search), see :class:`comfort_planner.timing.tuning.Tuning`.
    """

    ds: float = 0.25
    max_iter: int = 3000
    tuning: str = "fast"

    def __post_init__(self) -> None:
        if not (isinstance(self.ds, (int, float)) and 1e-3 <= self.ds <= 10.0):
            raise ValueError(f"ds must be between 1e-3 and 10 m, got {self.ds!r}")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ValueError(f"max_iter must be at least 1, got {self.max_iter!r}")
        if self.tuning not in ("fast", "full"):
            raise ValueError(f"tuning must be 'fast' or 'full', got {self.tuning!r}")


@dataclass(frozen=True)
class RouteText:
    """A route CSV's content with the name to report it under (no file needed).

    Parameters
    ----------
    text : str
        ``name,x,y,theta`` CSV text (metres, radians unless ``Case.degrees``).
    source : str
        File name or label used in messages.
    """

    text: str
    source: str = "<string>"


@dataclass(frozen=True)
class Case:
    """Everything one planning run depends on.

    Parameters
    ----------
    route : waypoints.Route or RouteText or str or os.PathLike
        The waypoints, their CSV text, or a CSV file of them.
    method : str or TimeParameterizer
        A registered method name (``"casadi"``, ``"toppra"``, ``"ruckig"``) or a method
        object.
    limits : Limits
        Comfort and actuator limits.
    path_options : comfort_planner.paths.smooth.PathOptions or None
        Shape choices of the smooth path (None: the defaults).
    timing : TimingOptions
        CasADi grid and iteration limit (used when ``method == "casadi"``).
    obstacles : Obstacles or str or os.PathLike or None
        Obstacle map (or a WKT/GeoJSON file of it): the swept footprint must stay clear.
    track : smc.track.TrackOptions or None
        Verify the plan in closed loop with the simulated SM-TT tracker.
    trials : int
        Closed-loop trials with seeds ``track.seed + i`` (≥ 1).
    dt : float
        Sample period of the report's peaks, the sweep and the tracking reference, s,
        in [1e-4, 1]. The verification always samples at 10 ms.
    degrees : bool
        The route file's headings are in degrees.
    start, end : PathState
        Speed (m/s) and acceleration (m/s²) at the first and last waypoint (default
        rest; ``end=None``: free). The route's ``stop``/``dwell_s`` columns add stops.
    certify : comfort_planner.app.certification.ClosedLoopCertification or None
        Certify the plan in closed loop for the chair of ``track`` before it is verified
        and tracked (:func:`~comfort_planner.app.certification.certify_closed_loop`;
        CasADi only): the certified plan replaces the open-loop one; a refusal is
        :attr:`Status.TRACKING_FAILED` (exit 5) with the figures in the report.

    Raises
    ------
    ValueError
        If ``trials`` or ``dt`` is out of range, or ``certify`` is given without ``track``.
    """

    route: Any
    method: Any = "casadi"
    limits: Limits = field(default_factory=Limits)
    path_options: PathOptions | None = None
    timing: TimingOptions = field(default_factory=TimingOptions)
    obstacles: Any = None
    track: TrackOptions | None = None
    trials: int = 1
    dt: float = 0.01
    degrees: bool = False
    start: PathState = REST
    end: PathState | None = REST
    certify: ClosedLoopCertification | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.trials, int) and self.trials >= 1):
            raise ValueError(f"trials must be at least 1, got {self.trials!r}")
        if self.certify is not None and self.track is None:
            raise ValueError("closed-loop certification needs track options (the chair)")
        if not (isinstance(self.dt, (int, float)) and 1e-4 <= self.dt <= 1.0):
            raise ValueError(f"dt must be between 1e-4 and 1 s, got {self.dt!r}")

    @property
    def method_name(self) -> str:
        """The method's name (the string, or the object's ``name``)."""
        return self.method if isinstance(self.method, str) else str(self.method.name)

    @property
    def route_source(self) -> str:
        """The route's file name or label, for messages."""
        if isinstance(self.route, (str, os.PathLike)):
            return str(self.route)
        return str(getattr(self.route, "source", "<route>"))


@dataclass(frozen=True, eq=False)
class CaseResult:
    """What :func:`run_case` found.

    Attributes
    ----------
    case : Case
        The case that was run.
    status : Status
        The verdict.
    error : str
        One line saying why the case is not ok ("" when ok); it names the route and,
        once the method is known, the method.
    route : waypoints.Route or None
        The loaded waypoints (None if they could not be loaded).
    trajectory : Trajectory or None
        The planned trajectory (None if planning failed).
    verification : Verification or None
        The independent check of the sampled trajectory against ``case.limits``.
    report : dict or None
        Plain-JSON report (:func:`comfort_planner.comfort.report.plan_report`) plus
        ``"obstacles"`` (the sweep), ``"track"`` (the closed loop) and ``"status"``.
    clearance : SweepResult or None
        Swept footprint against the obstacles (None without obstacles).
    tracking : TrackResult or TrialsResult or None
        The closed-loop run(s) (None without ``case.track``).
    driven_clearance : tuple of SweepResult
        With obstacles and tracking: the footprint swept along the *true* pose each
        run drove (one per run), which a collision of the driven motion is judged on.
    elapsed_s : float
        Wall time of the whole case, s.
    certification : ClosedLoopCertificate or None
        The closed-loop certificate (``case.certify``), granted or refused; None if not
        asked or if the open-loop plan failed.
    warning : str
        One line when the tracking passed but not cleanly (its navigation degraded:
        :attr:`smc.verdict.TrackVerdict.clean`), "" otherwise.
    """

    case: Case
    status: Status
    error: str = ""
    route: Route | None = None
    trajectory: Trajectory | None = None
    verification: Verification | None = None
    report: dict | None = None
    clearance: SweepResult | None = None
    tracking: TrackResult | TrialsResult | None = None
    driven_clearance: tuple = ()
    elapsed_s: float = 0.0
    certification: ClosedLoopCertificate | None = None
    warning: str = ""

    @property
    def ok(self) -> bool:
        """True when the status is :attr:`Status.OK`."""
        return self.status is Status.OK

    @property
    def settle_time_s(self) -> float | None:
        """Settling time of the (first) closed-loop run, s; None untracked or unsettled."""
        first = _tracks(self.tracking)
        return first[0].settle_time_s if first else None


def run_case(case: Case, stage=None) -> CaseResult:
    """Run one case through the whole pipeline.

    Parameters
    ----------
    case : Case
        What to run.
    stage : callable, optional
        Called with the name of each stage as it starts (``"path"``, ``"timing"``,
        ``"verification"``, ``"obstacles"``, ``"tracking"``), e.g. to show progress.

    Returns
    -------
    CaseResult
        Its :attr:`~CaseResult.status` is the first failure met, in pipeline order:
        bad input, planner failed, collision (tracking is then skipped), then limits
        violated, then tracking failed. A plan that violates its limits is still swept
        and tracked, so its report is complete.
    """
    t0 = time.perf_counter()
    partial: dict[str, Any] = {}

    def done(status: Status, error: str = "") -> CaseResult:
        report = partial.get("report")
        if report is not None:
            report["status"] = status.value
        return CaseResult(
            case=case, status=status, error=error, elapsed_s=time.perf_counter() - t0, **partial
        )

    source = case.route_source
    stage = stage if stage is not None else (lambda name: None)
    # --- inputs ------------------------------------------------------------------
    try:
        stage("path")
        route, path = _route_and_path(case)
        partial["route"] = route
        _size(case, path, route)  # before allocating: grid intervals and samples (sizing.py)
        obstacles = _obstacles(case.obstacles)
        method = _method(case)
    except _BadInput as exc:
        return done(Status.BAD_INPUT, str(exc))
    except Exception as exc:  # noqa: BLE001 - a batch goes on; the stage names the kind
        return done(Status.BAD_INPUT, f"{source}: unexpected {type(exc).__name__}: {exc}")
    name = case.method_name
    # --- timing, verification, report, sweep ---------------------------------------

    try:
        from comfort_planner.timing.stops import parameterize_with_stops, stops_from_route

        stage("timing")
        try:  # boundary states and the route's stops (boundary.py, stops.py)
            traj = parameterize_with_stops(
                path, case.limits, method, case.start, case.end, stops_from_route(route)
            )
        except PlanningError as exc:
            return done(Status.PLANNER_FAILED, f"{source}: {name} failed: {_one_line(exc)}")
        except (PathError, ValueError) as exc:
            return done(Status.BAD_INPUT, f"{source}: {_one_line(exc)}")
        partial["trajectory"] = traj
        certify_failure = None
        if case.certify is not None:
            stage("certification")
            try:
                cert = _certify(case, path, route, method, traj)
            except ValueError as exc:  # a method that cannot bound a_w per segment
                return done(Status.BAD_INPUT, f"{source}: {name}: {_one_line(exc)}")
            partial["certification"] = cert
            if cert.ok:
                traj = cert.trajectory
                partial["trajectory"] = traj
            else:
                certify_failure = f"{source}: {name}: closed-loop certification refused: " + (
                    cert.refusal
                )
        stage("verification")
        verification, report = _verify_and_report(traj, case.dt)
        partial["verification"], partial["report"] = verification, report
        if case.certify is not None:
            report["certification"] = partial["certification"].as_dict()
        if obstacles is not None:
            from comfort_planner.verification.footprint import sweep

            stage("obstacles")
            swept = sweep(traj.sample(case.dt), obstacles, segment_names=path.segment_names)
            partial["clearance"] = swept
            report["obstacles"] = swept.as_dict()
            if swept.first_collision is not None:
                return done(
                    Status.COLLISION, f"{source}: {name}: {swept.first_collision.describe()}"
                )
    except SizeError as exc:  # work beyond a documented maximum is bad input (exit 2)
        return done(Status.BAD_INPUT, f"{source}: {name}: {_one_line(exc)}")
    except Exception as exc:  # noqa: BLE001
        return done(
            Status.PLANNER_FAILED, f"{source}: {name}: unexpected {type(exc).__name__}: {exc}"
        )
    # --- closed loop --------------------------------------------------------------
    track_failure = None
    if case.track is not None:
        try:
            stage("tracking" if case.trials == 1 else f"tracking ({case.trials} trials)")
            tracking = _track(traj, case)
            partial["tracking"] = tracking
            report["track"] = tracking.report()
            # The tracker's own verdict (smc.verdict.TrackThresholds): settles in time,
            # stays within the error bound, tracked a_w within the bound's tolerance.
            verdict = tracking.verdict()
            if not verdict.ok:
                track_failure = f"{source}: {name}: tracking {verdict.describe()}"
            elif not verdict.clean:  # passed, with the navigation degraded: said
                partial["warning"] = f"{source}: {name}: tracking {verdict.describe()}"
            if obstacles is not None:  # the pose the chair drove, not only the plan's
                driven = _driven_sweeps(traj, tracking, obstacles, path.segment_names)
                partial["driven_clearance"] = driven
                report["obstacles"]["driven"] = [d.as_dict() for d in driven]
                hit = next((d for d in driven if d.first_collision is not None), None)
                if hit is not None:
                    return done(
                        Status.COLLISION,
                        f"{source}: {name}: driven (true pose, tracked): "
                        f"{hit.first_collision.describe()}",
                    )
        except Exception as exc:  # noqa: BLE001
            track_failure = f"{source}: {name}: tracking: unexpected {type(exc).__name__}: {exc}"
    # The report's verification is the one truth (an unbounded jerk is "unbounded" there,
    # not the sampling-dependent jump / dt of the finite differences).
    checked = report["verification"]
    if not checked["ok"]:
        failed = ", ".join(
            f"{c['name']} "
            + ("unbounded" if c.get("unbounded") else f"{c['value']:.4g}")
            + f" (limit {c['limit']:.4g})"
            for c in checked["checks"]
            if not c["ok"]
        )
        return done(Status.LIMITS_VIOLATED, f"{source}: {name}: limits violated: {failed}")
    if certify_failure is not None:
        return done(Status.TRACKING_FAILED, certify_failure)
    if track_failure is not None:
        return done(Status.TRACKING_FAILED, track_failure)
    return done(Status.OK)


# ---------------------------------------------------------------------------------------
# Stages
# ---------------------------------------------------------------------------------------


class _BadInput(Exception):
    """A stage's one-line bad-input message."""


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _route_and_path(case: Case):
    """The case's Route and smooth path, cached by content within the process."""
    from waypoints import Route, WaypointError, read_route_text

    spec = case.route
    try:
        if isinstance(spec, Route):
            route = spec
            return route, _cached_path(route, case.path_options)
        if isinstance(spec, RouteText):
            text, source = spec.text, spec.source
        elif isinstance(spec, (str, os.PathLike)):
            source = str(spec)
            text = read_route_text(spec)  # regular files only, size-capped, never blocks
        else:
            kind = type(spec).__name__
            raise _BadInput(f"a route must be a Route, RouteText or file, not {kind}")
        return _cached_route_path(text, source, case.degrees, case.path_options)
    except WaypointError as exc:
        raise _BadInput(str(exc)) from None
    except PathError as exc:
        raise _BadInput(f"{case.route_source}: {exc}") from None


@lru_cache(maxsize=256)
def _cached_route_path(text: str, source: str, degrees: bool, options):
    from waypoints import parse_route

    route = parse_route(text, source, degrees=degrees)
    return route, _cached_path(route, options)


@lru_cache(maxsize=256)
def _cached_path(route, options):
    from comfort_planner.paths.smooth import smooth_path

    return smooth_path(route) if options is None else smooth_path(route, options)


def _size(case: Case, path, route) -> None:
    """Refuse work beyond the documented maxima of :mod:`comfort_planner.io.sizing`: the
    grid, and the samples of the shortest possible trip (top speed) plus its dwells."""
    from comfort_planner.io.sizing import check_grid, check_samples, check_trip

    try:
        if case.method == "casadi":
            check_grid(float(path.length), case.timing.ds)
        check_trip(float(path.length), case.limits.v_max, case.dt)
        dwell = float(sum(w.dwell_s for w in route.waypoints))
        if dwell > 0.0:
            t_min = float(path.length) / case.limits.v_max + dwell
            check_samples(t_min, min(case.dt, 0.01), "the trip with its dwells")
    except SizeError as exc:
        raise _BadInput(f"{case.route_source}: {exc}") from None


def _obstacles(spec) -> Obstacles | None:
    if spec is None:  # no map: the obstacle module (and its shapely use) is not imported
        return None
    from comfort_planner.verification.obstacles import Obstacles

    if isinstance(spec, Obstacles):
        return spec
    if not isinstance(spec, (str, os.PathLike)):
        raise _BadInput(f"obstacles must be an Obstacles map or a file, not {type(spec).__name__}")
    try:
        st = os.stat(spec)
        key = (st.st_mtime_ns, st.st_size)
    except OSError:
        key = None  # load_obstacles says why it cannot be read
    try:
        return _cached_obstacles(str(spec), key)
    except ObstacleFileError as exc:
        raise _BadInput(str(exc)) from None


@lru_cache(maxsize=8)
def _cached_obstacles(path: str, stamp) -> Obstacles:
    from comfort_planner.verification.obstacles import load_obstacles

    return load_obstacles(path)


def _method(case: Case) -> TimeParameterizer:
    from comfort_planner.timing.registry import get_method, method_names

    spec = case.method
    if not isinstance(spec, str):
        if not callable(getattr(spec, "parameterize", None)):
            raise _BadInput(f"method {spec!r} has no parameterize(path, limits)")
        return spec
    if spec == "casadi":
        from comfort_planner.timing.casadi import CasadiTiming

        return CasadiTiming(ds=case.timing.ds, max_iter=case.timing.max_iter)
    if spec not in method_names():
        raise _BadInput(f"unknown method {spec!r}; known: {', '.join(method_names())}")
    from comfort_planner.timing.registry import method_class
    from comfort_planner.timing.tuning import TunedBaseline, Tuning

    cls = method_class(spec)
    if isinstance(cls, type) and issubclass(cls, TunedBaseline):
        return cls(tuning=Tuning(case.timing.tuning))
    return get_method(spec)


def _verify_and_report(traj: Trajectory, dt: float):
    from comfort_planner.comfort.report import plan_report
    from comfort_planner.verification.checks import verify

    # Verified at a fixed 10 ms whatever the output period: the finite-difference
    # tolerances are set for that resolution.
    verification = verify(traj)
    report = plan_report(traj, verification, dt=dt)
    report["boundary"] = {  # boundary states, stops and dwells (boundary.py)
        "start": traj.start.as_dict(),
        "end": None if traj.end is None else traj.end.as_dict(),
        "stops_s": list(traj.stops),
        "dwell": list(traj.info.get("dwell", [])),
    }
    return verification, report


def _certify(case: Case, path, route, method, open_loop: Trajectory) -> ClosedLoopCertificate:
    """The closed-loop certificate of the case's plan (refused or granted)."""
    from comfort_planner.app.certification import ClosedLoopRefused, certify_closed_loop
    from comfort_planner.timing.stops import stops_from_route

    try:
        return certify_closed_loop(
            path,
            case.limits,
            case.track,
            case.certify,
            method=method,
            start=case.start,
            end=case.end,
            stops=stops_from_route(route),
            dt=case.dt,
            open_loop=open_loop,
        )
    except ClosedLoopRefused as exc:
        return exc.certificate


def _track(traj: Trajectory, case: Case):
    from smc.navigation import run_trials
    from smc.reference import Reference
    from smc.track import track_trajectory

    ref = Reference.from_trajectory(traj, case.dt)
    options = _with_plan_limits(case.track, case.limits)
    if case.trials == 1:
        return track_trajectory(ref, options)
    return run_trials(ref, options, case.trials)


def _with_plan_limits(options: TrackOptions, limits: Limits) -> TrackOptions:
    """``options`` judged by the plan's own limits: the tracked a_w with its k factor
    against its a_w bound, and the recovery's acceleration bounded by its a_max (what
    ``plan --track`` sets from its options; here for every caller, a campaign too). The
    reference carries the same limits (``PlanInfo``), which ``TrackOptions``' default
    ``FROM_PLAN`` would take; setting them here also overrides values given explicitly
    in the case's options, as before."""
    import dataclasses

    return dataclasses.replace(
        options,
        k_factor=limits.k_factor,
        a_max=limits.a_max,
        thresholds=dataclasses.replace(options.thresholds, aw_max=limits.aw_max),
        smtt_gains=dataclasses.replace(options.smtt_gains, accel_limit=limits.a_max),
    )


@dataclass(frozen=True)
class _DrivenPoses:
    """True poses of one tracked run in the form :func:`footprint.sweep` reads."""

    t: Any
    x: Any
    y: Any
    theta: Any
    segment: Any


def _driven_sweeps(traj: Trajectory, tracking, obstacles, segment_names) -> tuple:
    """The footprint swept along the true pose of every tracked run (one per run).

    Each instant is attributed to the waypoint segment the reference is in at that time.
    """
    import numpy as np

    from comfort_planner.verification.footprint import sweep

    out = []
    for result in _tracks(tracking):
        sim = result.simulation
        # A trial's simulation is its own batch of one (``run`` indexes the shared
        # estimator, not this array); a whole batch is indexed by its run.
        run = 0 if sim.x_true.shape[0] == 1 else getattr(result, "run", 0)
        t = np.asarray(sim.t, dtype=float)
        ref = traj.at(np.clip(t + traj.start_time, traj.start_time, traj.end_time))
        poses = _DrivenPoses(
            t=t,
            x=np.asarray(sim.x_true[run], dtype=float),
            y=np.asarray(sim.y_true[run], dtype=float),
            theta=np.asarray(sim.theta_true[run], dtype=float),
            segment=np.asarray(ref.segment, dtype=int),
        )
        out.append(sweep(poses, obstacles, segment_names=segment_names))
    return tuple(out)


def _tracks(tracking) -> tuple:
    if tracking is None:
        return ()
    return tuple(getattr(tracking, "results", (tracking,)))


def plan(
    route,
    limits: Limits | None = None,
    method: TimeParameterizer | None = None,
    path_options=None,
    *,
    segment_aw_max=None,
) -> Trajectory:
    """Waypoints to a comfort-optimal trajectory in one call.

    Parameters
    ----------
    route : waypoints.Route or str or os.PathLike
        The waypoints, or a CSV file of them (``name,x,y,theta``; metres, radians).
    limits : Limits, optional
        Comfort and actuator limits (default :class:`Limits`).
    method : TimeParameterizer, optional
        Timing method (default the CasADi planner).
    path_options : comfort_planner.paths.smooth.PathOptions, optional
        Shape choices for the smooth path.
    segment_aw_max : sequence of float, optional
        One a_w bound per segment, m/s², each in (0, ``limits.aw_max``] (CasADi only;
        what closed-loop certification tightens).

    Returns
    -------
    Trajectory
    """
    from comfort_planner.paths.smooth import PathOptions, smooth_path
    from comfort_planner.timing.parameterize import time_parameterize
    from comfort_planner.timing.stops import stops_from_route
    from waypoints import load_route

    if isinstance(route, (str, os.PathLike)):
        route = load_route(route)
    path = smooth_path(route, PathOptions() if path_options is None else path_options)
    return time_parameterize(
        path, limits, method, stops=stops_from_route(route), segment_aw_max=segment_aw_max
    )
