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

This module is the facade: every name below is defined in one of the subpackages, which
follow the data flow (``docs/architecture.md``)::

    io, errors, limits  →  paths  →  trajectory  →  comfort, verification  →  timing
                        →  plots  →  (smc)  →  app  →  cli

Names are imported on first use, so ``import comfort_planner`` stays light. Units are SI
and angles radians throughout.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from comfort_planner.errors import (
    PathContractError,
    PathError,
    PlanningError,
    PolylineError,
    SampleError,
    SegmentError,
    SizeError,
)
from comfort_planner.limits import ROBCHAIR, Limits, Wheelchair

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from comfort_planner.app.pipeline import (
        Case,
        CaseResult,
        RouteText,
        Status,
        TimingOptions,
        plan,
        run_case,
    )
    from comfort_planner.comfort.report import plan_report
    from comfort_planner.comfort.segments import SegmentComfort, segment_comfort
    from comfort_planner.paths.geometry import FORWARD, REVERSE, Direction, PathLike, PathSample
    from comfort_planner.paths.polyline import path_from_polyline
    from comfort_planner.paths.segments import (
        Arc,
        Line,
        SegmentLabels,
        SegmentPath,
        Transition,
        path_from_segments,
    )
    from comfort_planner.paths.smooth import PathOptions, smooth_path
    from comfort_planner.timing.casadi import CasadiTiming
    from comfort_planner.timing.parameterize import time_parameterize
    from comfort_planner.timing.registry import METHODS, TimeParameterizer, get_method
    from comfort_planner.timing.replanning import HorizonPlanner, replan, splice, state_at
    from comfort_planner.timing.ruckig import RuckigTiming
    from comfort_planner.timing.toppra import ToppraTiming
    from comfort_planner.trajectory.profile import TimeProfile
    from comfort_planner.trajectory.states import REST, PathState, Stop
    from comfort_planner.trajectory.trajectory import CSV_COLUMNS, Trajectory, TrajectorySamples
    from comfort_planner.verification.checks import Verification, verify, verify_samples

#: Public name -> the module that defines it (imported on first access).
_LAZY: dict[str, str] = {
    **dict.fromkeys(
        ("Case", "CaseResult", "RouteText", "Status", "TimingOptions", "plan", "run_case"),
        "comfort_planner.app.pipeline",
    ),
    "plan_report": "comfort_planner.comfort.report",
    "SegmentComfort": "comfort_planner.comfort.segments",
    "segment_comfort": "comfort_planner.comfort.segments",
    **dict.fromkeys(
        ("PathLike", "PathSample", "Direction", "FORWARD", "REVERSE"),
        "comfort_planner.paths.geometry",
    ),
    "path_from_polyline": "comfort_planner.paths.polyline",
    **dict.fromkeys(
        ("path_from_segments", "Line", "Arc", "Transition", "SegmentLabels", "SegmentPath"),
        "comfort_planner.paths.segments",
    ),
    "PathOptions": "comfort_planner.paths.smooth",
    "smooth_path": "comfort_planner.paths.smooth",
    "CasadiTiming": "comfort_planner.timing.casadi",
    "time_parameterize": "comfort_planner.timing.parameterize",
    **dict.fromkeys(
        ("METHODS", "TimeParameterizer", "get_method"), "comfort_planner.timing.registry"
    ),
    **dict.fromkeys(
        ("HorizonPlanner", "replan", "splice", "state_at"), "comfort_planner.timing.replanning"
    ),
    "RuckigTiming": "comfort_planner.timing.ruckig",
    "ToppraTiming": "comfort_planner.timing.toppra",
    "TimeProfile": "comfort_planner.trajectory.profile",
    **dict.fromkeys(("REST", "PathState", "Stop"), "comfort_planner.trajectory.states"),
    **dict.fromkeys(
        ("CSV_COLUMNS", "Trajectory", "TrajectorySamples"), "comfort_planner.trajectory.trajectory"
    ),
    **dict.fromkeys(
        ("Verification", "verify", "verify_samples"), "comfort_planner.verification.checks"
    ),
}

__all__ = [
    "Limits",
    "Wheelchair",
    "ROBCHAIR",
    "PlanningError",
    "PathError",
    "PathContractError",
    "PolylineError",
    "SegmentError",
    "SampleError",
    "SizeError",
    # imported on first use (_LAZY):
    "Case",
    "CaseResult",
    "RouteText",
    "Status",
    "TimingOptions",
    "plan",
    "run_case",
    "plan_report",
    "SegmentComfort",
    "segment_comfort",
    "PathLike",
    "PathSample",
    "Direction",
    "FORWARD",
    "REVERSE",
    "path_from_polyline",
    "path_from_segments",
    "Line",
    "Arc",
    "Transition",
    "SegmentLabels",
    "SegmentPath",
    "PathOptions",
    "smooth_path",
    "CasadiTiming",
    "time_parameterize",
    "METHODS",
    "TimeParameterizer",
    "get_method",
    "HorizonPlanner",
    "replan",
    "splice",
    "state_at",
    "RuckigTiming",
    "ToppraTiming",
    "TimeProfile",
    "REST",
    "PathState",
    "Stop",
    "CSV_COLUMNS",
    "Trajectory",
    "TrajectorySamples",
    "Verification",
    "verify",
    "verify_samples",
]


def __getattr__(name: str):
    """Import a public name's module on first access (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'comfort_planner' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
