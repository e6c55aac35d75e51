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

from .comfort import SegmentComfort, plan_report, segment_comfort
from .geometry import PathLike, PathSample
from .limits import ROBCHAIR, Limits, Wheelchair
from .pipeline import Case, CaseResult, RouteText, Status, TimingOptions, run_case
from .profile import TimeProfile
from .timing import METHODS, PlanningError, TimeParameterizer, get_method
from .trajectory import CSV_COLUMNS, Trajectory, TrajectorySamples
from .verify import Verification, verify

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
    "Case",
    "CaseResult",
    "RouteText",
    "Status",
    "TimingOptions",
    "run_case",
]


def smooth_path(route, options=None):
    """G3 η³-spline path through ``route`` (see :func:`comfort_planner.path.smooth_path`)."""
    from . import path as _path

    return _path.smooth_path(route) if options is None else _path.smooth_path(route, options)


def path_from_polyline(xy, **options):
    """A G3 path through a polyline built elsewhere.

    See :func:`comfort_planner.polyline.path_from_polyline` for the options.
    """
    from . import polyline as _polyline

    return _polyline.path_from_polyline(xy, **options)


def time_parameterize(
    path: PathLike, limits: Limits | None = None, method: TimeParameterizer | None = None
) -> Trajectory:
    """Time the motion along a path built by any planner.

    Parameters
    ----------
    path : PathLike
        Arc-length parameterised path (``length``, ``segment_bounds``,
        ``segment_names``, ``evaluate(s)``), SI units.
    limits : Limits, optional
        Comfort and actuator limits (default :class:`Limits`).
    method : TimeParameterizer, optional
        Timing method (default the CasADi planner, ``get_method("casadi")``).

    Returns
    -------
    Trajectory

    Raises
    ------
    PlanningError
        If the method finds no trajectory within the limits.
    """
    limits = Limits() if limits is None else limits
    method = get_method("casadi") if method is None else method
    return method.parameterize(path, limits)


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
    return time_parameterize(smooth_path(route, path_options), limits, method)
