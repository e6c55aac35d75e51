"""Comfort-optimal trajectory planning for wheelchairs (ISO 2631-1 a_w per segment).

The pipeline reads like the problem::

    route = waypoints.load_route("waypoints/AL.csv")     # validated waypoints
    path = smooth_path(route)                            # G3 η³-spline path
    traj = time_parameterize(path, Limits())             # CasADi min-time under a_w
    segment_comfort(traj)                                # ISO 2631 figures (Fig. 6)

or in one call ``plan(route, Limits())``. The whole pipeline with its verdict — verified
limits, obstacles, closed-loop tracking — is one call too::

    result = run_case(Case("waypoints/AL.csv", "casadi", Limits()))
    result.status, result.trajectory, result.report

Units are SI and angles radians throughout.
"""

from __future__ import annotations

import os

from .boundary import REST, PathState, Stop
from .comfort import SegmentComfort, plan_report, segment_comfort
from .geometry import PathLike, PathSample
from .limits import ROBCHAIR, Limits, Wheelchair
from .pipeline import Case, CaseResult, RouteText, Status, TimingOptions, run_case
from .profile import TimeProfile
from .timing import METHODS, PlanningError, TimeParameterizer, get_method
from .trajectory import CSV_COLUMNS, Trajectory, TrajectorySamples
from .verification import Verification, verify

__all__ = [
    "plan",
    "time_parameterize",
    "smooth_path",
    "Limits",
    "Wheelchair",
    "ROBCHAIR",
    "PathLike",
    "PathSample",
    "TimeProfile",
    "Trajectory",
    "TrajectorySamples",
    "CSV_COLUMNS",
    "TimeParameterizer",
    "PlanningError",
    "METHODS",
    "get_method",
    "SegmentComfort",
    "segment_comfort",
    "plan_report",
    "Verification",
    "verify",
    "path_from_polyline",
    "PathState",
    "REST",
    "Stop",
    "replan",
    "splice",
    "Case",
    "CaseResult",
    "RouteText",
    "Status",
    "TimingOptions",
    "run_case",
]


def smooth_path(route, options=None):
    """G3 η³-spline path through ``route`` (see :func:`comfort_planner.path.smooth_path`).

    Parameters
    ----------
    route : waypoints.Route
        The validated waypoints (m, rad).
    options : comfort_planner.path.PathOptions, optional
        Shape choices (default the module's defaults).
    """
    from . import path as _path

    return _path.smooth_path(route) if options is None else _path.smooth_path(route, options)


def path_from_polyline(xy, **options):
    """A G3 path through a polyline built elsewhere.

    See :func:`comfort_planner.polyline.path_from_polyline` for the options.

    Parameters
    ----------
    xy : numpy.ndarray or shapely.LineString
        Polyline vertices, shape ``(n, 2)``, m, or a LineString.
    """
    from . import polyline as _polyline

    return _polyline.path_from_polyline(xy, **options)


def time_parameterize(
    path: PathLike,
    limits: Limits | None = None,
    method: TimeParameterizer | None = None,
    start: PathState = REST,
    end: PathState | None = REST,
    stops=(),
    *,
    certify: bool = True,
) -> Trajectory:
    """Time the motion along a path built by any planner.

    The path is checked first (:func:`comfort_planner.geometry.check_path`): a tangent
    kink raises ``PathError``; at a curvature jump the motion stops (v = 0), the only
    way v²κ stays continuous; the jumps are listed in ``info["path_check"]``.

    Parameters
    ----------
    path : PathLike
        Arc-length parameterised path (``length``, ``segment_bounds``,
        ``segment_names``, ``evaluate(s)``), SI units.
    limits : Limits, optional
        Comfort and actuator limits (default :class:`Limits`).
    method : TimeParameterizer, optional
        Timing method (default the CasADi planner, ``get_method("casadi")``).
    start, end : PathState, optional
        Speed (m/s) and tangential acceleration (m/s²) at the two ends, default rest
        (:data:`REST`); ``end=None`` leaves the end free (a planning horizon).
    stops : sequence of Stop, optional
        Waypoints where the chair comes to rest, each with a dwell (s).
    certify : bool
        Certified or refused (default): the trajectory is checked by the independent
        :func:`verify` (from its sampled t, x, y at 10 ms) and returned only if every
        limit holds. ``False`` returns it whatever the verdict, flagged:
        ``info["certified"]`` is then ``False`` and ``info["verification"]`` lists the
        checks (a baseline such as toppra, which cannot bound jerk, needs this).

    Returns
    -------
    Trajectory
        With ``info["certified"]`` (bool) and ``info["verification"]`` (the checks).

    Raises
    ------
    PlanningError
        If the method finds no trajectory within the limits; (status
        ``"infeasible_boundary"``) a boundary state cannot be met (the reason is named);
        or (``certify=True``, status ``"limits"``) the trajectory found fails the
        verification: the message names every limit that failed, its value and the
        segment where it peaks.
    comfort_planner.path.PathError
        If the path's tangent has a kink.
    comfort_planner.contract.PathContractError
        If ``path`` does not keep the :class:`PathLike` contract (checked first, see
        :func:`comfort_planner.contract.check_path_contract`).
    """
    import dataclasses

    from .contract import check_path_contract
    from .stops import parameterize_with_stops
    from .verification import adopt_verdicts
    from .verification import certify as certify_or_raise

    check_path_contract(path)

    limits = Limits() if limits is None else limits
    method = get_method("casadi") if method is None else method
    traj = parameterize_with_stops(path, limits, method, start, end, tuple(stops))
    checked = certify_or_raise(traj) if certify else verify(traj)
    info = {**traj.info, "certified": checked.ok, "verification": checked.as_dict()}
    out = dataclasses.replace(traj, info=info)
    adopt_verdicts(out, traj)
    return out


def replan(trajectory, t, path=None, limits=None, method=None, **options):
    """Re-time the rest of a motion from its state at time ``t``.

    See :func:`comfort_planner.replanning.replan`.

    Parameters
    ----------
    trajectory : Trajectory
        The motion being driven.
    t : float
        Clock at which the new plan takes over, s.
    path : PathLike, optional
        A new path from the chair's pose at ``t``; default the rest of ``trajectory``'s.
    limits : Limits, optional
        Default ``trajectory.limits``.
    method : TimeParameterizer, optional
        Default the CasADi planner.
    **options
        ``horizon`` (m) and ``end``, as :func:`comfort_planner.replanning.replan`.
    """
    from . import replanning as _replan

    return _replan.replan(trajectory, t, path, limits, method, **options)


def splice(prefix, tail):
    """The driven prefix and a re-planned tail as one trajectory.

    See :func:`comfort_planner.replanning.splice`.

    Parameters
    ----------
    prefix : Trajectory
        The motion that was being driven.
    tail : Trajectory
        A result of :func:`replan` on ``prefix``.
    """
    from . import replanning as _replan

    return _replan.splice(prefix, tail)


def plan(
    route,
    limits: Limits | None = None,
    method: TimeParameterizer | None = None,
    path_options=None,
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
    path_options : comfort_planner.path.PathOptions, optional
        Shape choices for the smooth path.

    Returns
    -------
    Trajectory
    """
    if isinstance(route, (str, os.PathLike)):
        from waypoints import load_route

        route = load_route(route)
    from .stops import stops_from_route

    path = smooth_path(route, path_options)
    return time_parameterize(path, limits, method, stops=stops_from_route(route))
