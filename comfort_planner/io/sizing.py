"""How much work a plan may ask for: documented maxima, checked before allocating.

Every quantity that sets the size of an array or a loop is checked here, before the work
starts, against a maximum chosen so that a case within all of them runs in seconds to a
few minutes and a few hundred MB on a 2-core machine. Beyond a maximum the call raises
:class:`SizeError`, whose one-line message gives the figure, the maximum and what to
change; the CLIs print it and exit 2.

=========================  ==============  ============================================
quantity                   maximum         checked by
=========================  ==============  ============================================
input file                 8 MiB           :func:`comfort_planner.io.inputs.read_input_text`
waypoints per route        1,000           :func:`waypoints.parse_route`
\\|coordinate\\| (m)         2^23 m          :func:`check_coordinates` (float spacing
                                           ≤ 1e-9 m, :data:`COORDINATE_RESOLUTION_M`)
CasADi grid intervals      20,000          :func:`check_grid` (path length / ds)
samples of a trajectory    1,000,000       :func:`check_samples` (trip time / dt)
obstacle vertices          200,000         :func:`check_vertices`
GeoJSON/WKT nesting        32 brackets     :func:`check_nesting`
=========================  ==============  ============================================

A 720 m route at the default ``ds = 0.25`` m is 2,981 intervals (3.7 s cold); the grid
maximum is about 5 km of route at the default spacing. One million samples at the
default 10 ms is 2.8 h of motion; each sample is ~15 float64 columns, so ~120 MB.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from comfort_planner.errors import SizeError

__all__ = [
    "MAX_INPUT_BYTES",
    "MAX_WAYPOINTS",
    "MAX_GRID_INTERVALS",
    "MAX_SAMPLES",
    "MAX_OBSTACLE_VERTICES",
    "MAX_NESTING",
    "COORDINATE_RESOLUTION_M",
    "MAX_ABS_COORDINATE_M",
    "check_coordinates",
    "check_grid",
    "check_samples",
    "check_trip",
    "check_vertices",
    "check_nesting",
]

#: Largest input file (waypoints, markers, obstacles, trajectory), bytes.
MAX_INPUT_BYTES = 8 * 1024 * 1024
#: Largest number of waypoints in a route.
MAX_WAYPOINTS = 1000
#: Largest CasADi grid (path length / ds intervals).
MAX_GRID_INTERVALS = 20_000
#: Largest number of samples of a trajectory (trip time / dt).
MAX_SAMPLES = 1_000_000
#: Largest total number of obstacle vertices.
MAX_OBSTACLE_VERTICES = 200_000
#: Deepest nesting of brackets and braces (GeoJSON) or parentheses (WKT). A GeoJSON
#: MultiPolygon inside a FeatureCollection is 8 deep, a WKT MULTIPOLYGON 3.
MAX_NESTING = 32
#: Coarsest float resolution (spacing between adjacent doubles) accepted for a
#: coordinate, m. The path and the checks are accurate to ~1e-9 m; a coordinate whose
#: float spacing is coarser cannot carry them.
COORDINATE_RESOLUTION_M = 1e-9
#: Largest |coordinate| whose float spacing is ≤ :data:`COORDINATE_RESOLUTION_M`: 2^23 m
#: (8,388 km; spacing 9.3e-10 m just below it).
MAX_ABS_COORDINATE_M = float(2**23)


def check_coordinates(values: Any, what: str = "coordinate") -> None:
    """Refuse coordinates (m) whose float resolution is coarser than 1e-9 m.

    Parameters
    ----------
    values : array_like
        Coordinates, m (any shape; must be finite).
    what : str
        Names the values in the message, e.g. ``"waypoint C x"``.

    Raises
    ------
    SizeError
        If some ``|value| > 2^23`` m, i.e. ``numpy.spacing(value) > 1e-9`` m (infinity
        included), or some value is NaN (named as such).
    """
    a = np.abs(np.asarray(values, dtype=float))
    if a.size and not np.all(a <= MAX_ABS_COORDINATE_M):
        if np.isnan(a).any():  # callers refuse these first; say what it is if they did not
            raise SizeError(f"{what} is not a number (NaN): every coordinate must be finite")
        worst = float(a.max())
        raise SizeError(
            f"{what} {worst:.6g} m is too large: beyond ±{MAX_ABS_COORDINATE_M:.0f} m a float "
            f"resolves only {float(np.spacing(min(worst, 1e300))):.1e} m (coarser than "
            f"{COORDINATE_RESOLUTION_M:g} m); shift the coordinates to a local origin"
        )


def check_grid(length_m: float, ds_m: float) -> int:
    """Number of CasADi grid intervals for a path, or :class:`SizeError` beyond the maximum.

    Parameters
    ----------
    length_m : float
        Path length, m (a lower bound, e.g. the sum of the waypoint chords, is fine).
    ds_m : float
        Grid spacing, m.

    Returns
    -------
    int
        ``ceil(length / ds)``.
    """
    if not (math.isfinite(length_m) and length_m >= 0.0 and math.isfinite(ds_m) and ds_m > 0.0):
        raise SizeError(f"cannot size a grid of {length_m!r} m at ds = {ds_m!r} m")
    n = length_m / ds_m
    if n > MAX_GRID_INTERVALS:
        need = length_m / MAX_GRID_INTERVALS
        raise SizeError(
            f"the route is {length_m:.6g} m long: at ds={ds_m:g} m the grid would have "
            f"{n:.3g} intervals, more than the maximum {MAX_GRID_INTERVALS}; use "
            f"ds={_round_up(need)} or more, or split the route"
        )
    return max(1, math.ceil(n))


def check_samples(duration_s: float, dt_s: float, what: str = "the trajectory") -> int:
    """Number of samples of ``duration_s`` at ``dt_s``, or :class:`SizeError`.

    Parameters
    ----------
    duration_s : float
        Duration to sample, s (finite, ≥ 0).
    dt_s : float
        Sampling step, s (> 0).
    what : str
        What is sampled, for messages.
    """
    if not (math.isfinite(duration_s) and duration_s >= 0.0 and dt_s > 0.0):
        raise SizeError(f"cannot sample {what} of {duration_s!r} s at dt = {dt_s!r} s")
    n = duration_s / dt_s
    if n > MAX_SAMPLES:
        need = duration_s / MAX_SAMPLES
        hint = (  # dt goes up to 1 s (and the verification always samples at 10 ms)
            f"use dt={_round_up(need)} or more, or a shorter route"
            if need <= 1.0 and dt_s != 0.01
            else "shorten the route or its dwells"
        )
        raise SizeError(
            f"{what} lasts {duration_s:.6g} s: at {dt_s:g} s steps that is {n:.3g} samples, "
            f"more than the maximum {MAX_SAMPLES}; {hint}"
        )
    return math.floor(n) + 2


def check_trip(length_m: float, v_max: float, dt_s: float) -> None:
    """Before planning: the trip lasts at least ``length / v_max``; refuse it if even that
    many samples at ``dt_s`` exceed :data:`MAX_SAMPLES` (and at the 10 ms of verification).

    Parameters
    ----------
    length_m : float
        Length of the route, m.
    v_max : float
        Speed limit, m/s (> 0).
    dt_s : float
        Sampling step, s.
    """
    from comfort_planner.limits import LIMIT_RANGES

    t_min = length_m / v_max
    top = LIMIT_RANGES["v_max"][1]  # the largest v_max Limits accepts
    # The finer step first: the speed it asks for satisfies the coarser one too.
    for dt in sorted({dt_s, 0.01}):
        if t_min / dt > MAX_SAMPLES:
            need = _round_up(length_m / (MAX_SAMPLES * dt))
            advice = (
                f"raise it to v_max={need} m/s or more, or shorten the route"
                if float(need) <= top
                else f"shorten the route (no v_max up to the maximum {top:g} m/s is enough)"
            )
            raise SizeError(
                f"at v_max={v_max:g} m/s the {length_m:.6g} m route lasts at least "
                f"{t_min:.3g} s, {t_min / dt:.3g} samples at {dt:g} s, more than the maximum "
                f"{MAX_SAMPLES}; {advice}"
            )


def check_vertices(count: int, source: str) -> None:
    """Refuse more than :data:`MAX_OBSTACLE_VERTICES` obstacle vertices.

    Parameters
    ----------
    count : int
        Number of obstacle vertices.
    source : str
        Where they come from (the map file), for messages.
    """
    if count > MAX_OBSTACLE_VERTICES:
        raise SizeError(
            f"{source}: {count} obstacle vertices, more than the maximum "
            f"{MAX_OBSTACLE_VERTICES}; simplify the map (e.g. shapely simplify)"
        )


def check_nesting(text: str, source: str) -> None:
    """Refuse GeoJSON/WKT text nested deeper than :data:`MAX_NESTING` brackets.

    One linear scan, before any parser recurses into it (a deeply nested document ends
    in ``RecursionError`` in the JSON parser and in a segmentation fault in GEOS's WKT
    reader). The scan counts what the parser reads: in GeoJSON (text whose first
    non-blank character is ``{``) the brackets inside strings are skipped, in WKT the
    comment lines (first non-blank character ``#``, skipped by
    :func:`~comfort_planner.verification.obstacles.load_obstacles`); otherwise a name
    such as ``"]]]"`` or a comment ``# )))`` would take levels off and let a deeper
    document through. Every other bracket counts, which can only over-estimate the depth.

    Parameters
    ----------
    text : str
        The GeoJSON or WKT text.
    source : str
        Where it comes from (the map file), for messages.
    """
    is_json = text.lstrip()[:1] == "{"
    lines = (
        [text] if is_json else [ln for ln in text.splitlines() if not ln.lstrip().startswith("#")]
    )
    depth = worst = 0
    in_string = escaped = False
    for line in lines:
        for ch in line:
            if in_string:  # only in GeoJSON
                if escaped:
                    escaped = False
                elif ch == "\\":
                    escaped = True
                elif ch == '"':
                    in_string = False
            elif ch in "[{(":
                depth += 1
                if depth > worst:
                    worst = depth
                    if worst > MAX_NESTING:
                        raise SizeError(
                            f"{source}: nested more than {MAX_NESTING} levels deep; flatten the "
                            "geometry collections"
                        )
            elif ch in "]})":
                depth -= 1
            elif ch == '"' and is_json:
                in_string = True


def _round_up(x: float) -> str:
    """``x`` rounded up to 2 significant digits, as text."""
    if x <= 0.0:
        return "0"
    e = math.floor(math.log10(x)) - 1
    return f"{math.ceil(x / 10.0**e) * 10.0**e:.3g}"
