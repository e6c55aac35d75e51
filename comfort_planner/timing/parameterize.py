"""The one entry point for timing a path: contract, stops, the method, certification.

``time_parameterize(path, limits, method)`` is what :func:`comfort_planner.plan`, the
pipeline, the notebooks and other planners call: it checks the path's contract, cuts it
at stops and curvature jumps (:mod:`comfort_planner.timing.stops`), times each leg with
the method and certifies the result with the independent verification
(:mod:`comfort_planner.verification.checks`). Units are SI, angles radians.
"""

from __future__ import annotations

import copy
import dataclasses

from comfort_planner.limits import Limits
from comfort_planner.paths.contract import check_path_contract
from comfort_planner.paths.geometry import PathLike
from comfort_planner.timing.registry import METHODS, TimeParameterizer, get_method
from comfort_planner.timing.stops import CUSP_DWELL_S, parameterize_with_stops
from comfort_planner.trajectory.states import REST, PathState, Stop
from comfort_planner.trajectory.trajectory import Trajectory
from comfort_planner.verification.checks import adopt_verdicts, verify
from comfort_planner.verification.checks import certify as certify_or_raise

__all__ = ["time_parameterize"]


def time_parameterize(
    path: PathLike,
    limits: Limits | None = None,
    method: TimeParameterizer | str | None = None,
    start: PathState = REST,
    end: PathState | None = REST,
    stops=(),
    *,
    certify: bool = True,
    cusp_dwell_s: float | None = None,
    segment_aw_max=None,
) -> Trajectory:
    """Time the motion along a path built by any planner.

    The path is checked first (:func:`comfort_planner.paths.check.check_path`): a tangent
    kink raises ``PathError``; at a curvature jump the motion stops (v = 0), the only
    way v²κ stays continuous; the jumps are listed in ``info["path_check"]``.

    A path with ``directions`` (a reversing manoeuvre, e.g. from
    :func:`comfort_planner.paths.segments.path_from_segments`) is cut at every cusp into
    legs that start and end at rest, each timed with the limits of its direction
    (:meth:`Limits.for_direction`: ``v_max_reverse``, ``a_max_reverse`` in reverse), and
    the chair rests ``cusp_dwell_s`` at each cusp. The trajectory's samples carry the
    signed body speed and the direction (:class:`TrajectorySamples`).

    Parameters
    ----------
    path : PathLike
        Arc-length parameterised path (``length``, ``segment_bounds``,
        ``segment_names``, ``evaluate(s)``), SI units.
    limits : Limits, optional
        Comfort and actuator limits (default :class:`Limits`).
    method : TimeParameterizer, str or None, optional
        Timing method: an object with ``parameterize(path, limits, start, end)``, or the
        name of a registered one (``"casadi"``, ``"toppra"``, ``"ruckig"``: see
        :data:`~comfort_planner.timing.registry.METHODS`); default the CasADi planner.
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
        checks (a baseline such as toppra, which cannot bound jerk, needs this). It holds
        for every method: one that certifies its own result (CasADi's ``certify``
        option) runs as a copy with that option off.
    cusp_dwell_s : float, optional
        Rest at every cusp, s (default
        :data:`~comfort_planner.timing.stops.CUSP_DWELL_S`, 0.5 s; 0 allowed).
    segment_aw_max : sequence of float, optional
        One a_w bound per segment, m/s², each in (0, ``limits.aw_max``] (the bounds of a
        closed-loop certified plan, :mod:`comfort_planner.app.certification`); CasADi
        only. ``info["segment_aw_max"]`` records them.

    Returns
    -------
    Trajectory
        With ``info["certified"]`` (bool) and ``info["verification"]`` (the checks).

    Raises
    ------
    TypeError
        An argument of the wrong type, naming it and the accepted types: ``limits`` not
        a :class:`Limits` (a dict: build one with ``Limits(**d)``), ``method`` neither a
        method object nor a name, ``start``/``end`` not a :class:`PathState`, ``stops``
        not :class:`Stop` objects, ``certify`` not a bool, or ``path`` an array,
        a string or a shapely geometry (a polyline: :func:`path_from_polyline`).
    ValueError
        ``method`` names no registered method (the known names are listed).
    PlanningError
        If the method finds no trajectory within the limits; (status
        ``"infeasible_boundary"``) a boundary state cannot be met (the reason is named);
        or (``certify=True``, status ``"limits"``) the trajectory found fails the
        verification: the message names every limit that failed, its value and the
        segment where it peaks.
    comfort_planner.errors.PathError
        If the path's tangent has a kink.
    comfort_planner.errors.PathContractError
        If ``path`` does not keep the :class:`PathLike` contract (checked first, see
        :func:`comfort_planner.paths.contract.check_path_contract`).
    ValueError
        If ``segment_aw_max`` is malformed or the method cannot take it.
    """
    _check_path_type(path)
    check_path_contract(path)
    if limits is None:
        limits = Limits()
    elif not isinstance(limits, Limits):
        hint = "; build one with Limits(**d)" if isinstance(limits, dict) else ""
        raise TypeError(
            f"limits must be a comfort_planner.Limits or None, got {type(limits).__name__}{hint}"
        )
    method = _method(method)
    if not isinstance(start, PathState):
        raise TypeError(f"start must be a PathState (v m/s, a m/s²), got {type(start).__name__}")
    if end is not None and not isinstance(end, PathState):
        raise TypeError(
            f"end must be a PathState (v m/s, a m/s²) or None (free), got {type(end).__name__}"
        )
    if isinstance(stops, (str, bytes)) or not hasattr(stops, "__iter__"):
        raise TypeError(f"stops must be a sequence of Stop, got {type(stops).__name__}")
    stops = tuple(stops)
    for stop in stops:
        if not isinstance(stop, Stop):
            raise TypeError(
                f"stops must be Stop(waypoint, dwell_s) objects, got {type(stop).__name__}"
            )
    if not isinstance(certify, bool):
        raise TypeError(f"certify must be True or False, got {type(certify).__name__}")
    if not certify and getattr(method, "certify", False) is True:
        method = copy.copy(method)  # its own certification off too: flagged, not refused
        method.certify = False
    dwell = CUSP_DWELL_S if cusp_dwell_s is None else cusp_dwell_s
    traj = parameterize_with_stops(
        path,
        limits,
        method,
        start,
        end,
        stops,
        cusp_dwell_s=dwell,
        segment_aw_max=segment_aw_max,
    )
    checked = certify_or_raise(traj) if certify else verify(traj)
    info = {**traj.info, "certified": checked.ok, "verification": checked.as_dict()}
    out = dataclasses.replace(traj, info=info)
    adopt_verdicts(out, traj)
    return out


def _check_path_type(path) -> None:
    """TypeError for the inputs most often passed where a path is expected."""
    import numpy as np

    what = type(path).__name__
    if isinstance(path, (np.ndarray, list, tuple)) or type(path).__module__.startswith("shapely"):
        raise TypeError(
            f"path must be a PathLike (length, segment_bounds, segment_names, evaluate), "
            f"got {what}; turn a polyline into one with path_from_polyline(xy)"
        )
    if isinstance(path, (str, bytes)) or hasattr(path, "__fspath__"):
        raise TypeError(
            f"path must be a PathLike, got {what}; load a route file with "
            "waypoints.load_route and smooth it with smooth_path(route)"
        )


def _method(method) -> TimeParameterizer:
    """The timing method from ``None``, a registered name or a method object."""
    if method is None:
        return get_method("casadi")
    if isinstance(method, str):
        if method not in METHODS:
            raise ValueError(f"unknown method {method!r}; known: {', '.join(sorted(METHODS))}")
        return get_method(method)
    if isinstance(method, type):
        raise TypeError(
            f"method must be a method object or a registered name, got the class "
            f"{method.__name__}; pass an instance, e.g. {method.__name__}()"
        )
    if not callable(getattr(method, "parameterize", None)):
        raise TypeError(
            "method must be a TimeParameterizer (an object with parameterize(path, limits, "
            f"start, end)), a registered name ({', '.join(sorted(METHODS))}) or None; got "
            f"{type(method).__name__}"
        )
    return method
