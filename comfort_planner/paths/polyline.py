"""Make a path built elsewhere usable: a polyline (numpy or shapely) as a G3 smooth path.

Another planner (A*, RRT*, a CAD drawing, a map) typically hands over a dense polyline.
:func:`path_from_polyline` turns it into a :class:`PolylinePath`, which implements
:class:`comfort_planner.paths.geometry.PathLike`, so every timing method, the comfort figures,
the swept-footprint check and the tracker accept it::

    path = path_from_polyline(xy)                      # (n, 2) array or LineString, m
    traj = comfort_planner.time_parameterize(path, Limits())

All lengths are metres, angles radians, curvature 1/m and dκ/ds 1/m².

Construction
------------
*Cleaning.* Consecutive vertices closer than :data:`DUPLICATE_TOLERANCE_M` are merged
(shapely line strings often repeat a point). Non-finite coordinates raise
:class:`PolylineError`.

*Corner rounding* (``rounding_m = σ > 0``, for polylines with corners: visibility-graph
or grid planners). The polyline is resampled every σ/4 along its length and
low-passed with a Gaussian of standard deviation σ (m of polyline length,
:func:`scipy.ndimage.gaussian_filter1d`), after extending it at both ends by its point
reflection, so that a straight leg stays exactly straight, the end points stay where
they are and a straight end keeps its heading. A corner is rounded mostly within ±2σ
of it along its legs (the truncated kernel reaches 4σ): a 90° corner is cut by about
0.56σ (distance from the corner to the curve) with a peak curvature of about 1.13/σ.
σ should be well below the shortest leg and the polyline length.

*Short polylines.* Fewer than 6 points are too few for a quintic: the interpolating
spline of degree ``min(n − 1, 3)`` through them is sampled at 3 or more extra points per
edge and the quintic is fitted to those (two vertices so give an exact straight line,
three a parabola-like arc).

*Fit.* A parametric quintic (k = 5) smoothing B-spline is fitted with FITPACK
(:func:`scipy.interpolate.splprep`, chord-length parameter ``u ∈ [0, 1]``) under
``Σ |g(u_i) − p_i|² ≤ n · smoothing²``: ``smoothing`` is the r.m.s. distance (m)
allowed between the points and the curve. ``smoothing = 0`` (default) interpolates
them, the right choice for a polyline sampled from a smooth curve or already rounded;
``smoothing`` of the order of the noise suits a noisy polyline. FITPACK then places few
knots, and the curve may wander within the tolerance along straight legs and at the
free ends (heading and κ there are not imposed) — for corners prefer ``rounding_m``.
The spline has simple knots, so it is C⁴ in ``u``: heading, κ and κ' are continuous
(G3) wherever ``|dg/du| > 0``. Accuracy of κ for a 3/4 circle of radius 2 m sampled
every 5 cm: below 1e-6 relative when interpolating; with ``smoothing = 1 mm`` within
1.3 % in the interior and 2.6 % at the ends.
:func:`scipy.interpolate.make_splprep` fits the same curve but its knot search takes
seconds to minutes on a few thousand vertices, where FITPACK takes milliseconds.

Arc length
----------
Hand-written because scipy has no arc-length reparameterisation of a parametric
spline. ``s(u) = ∫ |g'(u)| du`` is integrated with composite Gauss–Legendre quadrature
on pieces between the knots: each piece is compared at 10 and 20 nodes and halved until
the two agree to :data:`ARC_LENGTH_RTOL` of the path length (``|g'|`` is analytic inside a
knot span, so this converges quickly), and until it turns by less than 0.5 rad (for the
heading, below). ``s → u`` is a cubic Hermite table (:class:`scipy.interpolate.
CubicHermiteSpline` with slope du/ds = 1/|g'|) on the piece ends, polished by Newton steps
on ``S(u) = s`` with ``S`` from a 20-node Gauss–Legendre integral over the piece, until
the step is below 1e-13 m (at most 8 steps; 2–3 in practice).

Accuracy (measured, ``tests/test_polyline.py`` checks looser bounds): the arc-length
table is exact to :attr:`PolylinePath.arc_length_error_m` (sum of the per-piece
differences of the two rules, ~1e-15 m on the test paths); the inversion leaves
``|S(u(s)) − s|`` below 4e-15 m (round-off) over 1e5 random ``s``; ``|d(x, y)/ds| = 1``
to the resolution of a central difference (≤ 2e-9). Against exact geometry, a circle
of radius 2 m sampled every 5 cm comes out with κ within 2e-7 relative, heading within
1e-9 rad and the point at arc length ``s`` within 1e-11 m of the circle's; sampled every
20–50 cm (radius 2.5–6 m), κ within 2e-5 relative.

Cusps: a polyline that reverses
-------------------------------
A planner that reverses (a parking manoeuvre, a three-point turn) hands over a polyline
that doubles back on itself: at a *cusp* vertex it turns by nearly π. Fitted as one
curve such a vertex would be smoothed away (the path reshaped) or refused. Instead, an
interior vertex turning by at least π − :data:`CUSP_TOL_RAD` (160°) is a cusp: the
polyline is split there into legs, each fitted on its own and driven forward or in
reverse in turn (from ``start_direction``), and the result is a
:class:`CuspPolylinePath` with ``directions`` (one segment per leg, or more with
``segment_at``). ``allow_reverse=False`` refuses a cusp, naming the vertex.

Each leg is fitted in travel order after an *even reflection* at each of its cusp ends:
the leg is extended by its mirror image across the line through the cusp normal to the
cusp tangent t_c (the bisector of the arriving direction and the reversed leaving one,
each taken over :data:`CUSP_TANGENT_M` of polyline). The fit of a symmetric polyline is
symmetric, so its tangent at the cusp is exactly ±t_c, and both legs meet there with the
same chair heading (a reverse leg's heading is its travel direction + π); the leg is then
cut out of the fit. A leg without corners of its own (no vertex turning more than
:data:`CORNER_ANGLE_RAD`) is interpolated: the reflection makes a corner of up to 20° at
the cusp that must not trigger the automatic corner rounding. Measured on polylines
sampled every 5 cm from an exact bed-side parking (4.00 m, two cusps): 3.95 m long,
within 1.5 cm of the exact path, the legs' headings at the cusps equal to 1e-11 rad; a
single fit reshaped it to 2.93 m and 36 cm away. A hairpin sharper than 160° that is
not a reversal must be rounded before (or refused with ``allow_reverse=False``).

Heading
-------
``θ`` is continuous along the whole path: the turning ∫κ ds of every piece is
integrated with the same quadrature and accumulated from ``θ(0) = atan2(g'(0))``, and
inside a piece ``θ = θ_piece + wrap(atan2(g') − θ_piece)``, which is exact because a
piece turns by less than 0.5 rad.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from scipy.interpolate import BSpline, CubicHermiteSpline, splev, splprep
from scipy.ndimage import gaussian_filter1d

from comfort_planner.errors import PolylineError
from comfort_planner.paths.geometry import (
    ChainedPath,
    PathSample,
    SubPath,
    evaluate_in_chunks,
    segment_index,
)

__all__ = [
    "PolylinePath",
    "CuspPolylinePath",
    "path_from_polyline",
    "CUSP_TOL_RAD",
    "CUSP_TANGENT_M",
    "DUPLICATE_TOLERANCE_M",
    "ARC_LENGTH_RTOL",
    "MIN_SPEED_RATIO",
    "DEFAULT_MAX_DEVIATION_M",
    "MAX_POLYLINE_VERTICES",
    "MAX_FIT_POINTS",
    "MIN_DEVIATION_M",
    "MAX_DEVIATION_POINTS",
    "MAX_LENGTH_RATIO",
    "CORNER_ANGLE_RAD",
]

#: Default bound on the distance between the smooth path and the polyline, m.
DEFAULT_MAX_DEVIATION_M = 0.5
#: Most vertices :func:`path_from_polyline` takes (after merging duplicates); 10⁵
#: vertices build in a few seconds (benchmarks/bench_polyline.py). Beyond: simplify
#: (:func:`shapely.simplify`) or split the polyline.
MAX_POLYLINE_VERTICES = 100_000
#: Most points the spline is fitted to (the vertices, or the polyline resampled every
#: σ/4 to round its corners: ``4 × length / rounding_m``).
MAX_FIT_POINTS = 200_000
#: Smallest ``max_deviation_m`` accepted, m: the curve is compared with the polyline
#: on lines densified every ``max_deviation_m / 8``, at most
#: :data:`MAX_DEVIATION_POINTS` points, so the smallest bound for a polyline of length
#: L is also ``8 L / MAX_DEVIATION_POINTS`` (4 mm for 1 km).
MIN_DEVIATION_M = 1e-6
#: Most points of the densified lines the deviation is measured on.
MAX_DEVIATION_POINTS = 2_000_000
#: The smooth path is never longer than this multiple of the polyline.
MAX_LENGTH_RATIO = 1.1
#: A vertex turning more than this (rad) is a corner: the default rounds corners.
CORNER_ANGLE_RAD = 0.25
#: A 90° corner rounded with σ is cut by about this many σ (module notes).
_CUT_PER_SIGMA = 0.56
#: An interior vertex turning by at least π − this (rad, 20°) is a cusp (a reversal).
CUSP_TOL_RAD = math.radians(20.0)
#: Length of polyline (m) over which the arriving and leaving directions at a cusp are
#: taken (on each side), so the sampling of the vertices does not turn the cusp tangent.
CUSP_TANGENT_M = 0.1

#: Consecutive vertices closer than this (m) are merged.
DUPLICATE_TOLERANCE_M = 1e-9
#: Relative (to the path length) tolerance of each arc-length quadrature piece.
ARC_LENGTH_RTOL = 1e-14
#: A curve with ``min |g'(u)|`` below this fraction of its mean is a (near-)cusp.
MIN_SPEED_RATIO = 1e-3
#: Largest turning of one table piece, rad (keeps the heading unwrapping exact).
_MAX_PIECE_TURN = 0.5
_DEGREE = 5
_GL_LO = np.polynomial.legendre.leggauss(10)
_GL_HI = np.polynomial.legendre.leggauss(20)
_NEWTON_MAX = 8
_NEWTON_TOL_M = 1e-13
_CHUNK = 8192


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# ----------------------------------------------------------------------------- input


_XY_TYPES = "an (n, 2) array_like of real numbers (m) or a shapely LineString"


def _vertices(xy: Any) -> np.ndarray:
    """(n, 2) float array from a numpy-like polyline or a shapely LineString, sized and
    type-checked before it is converted."""
    from comfort_planner.errors import SizeError
    from comfort_planner.io.sizing import check_coordinates

    if isinstance(xy, shapely.geometry.base.BaseGeometry):
        if not isinstance(xy, shapely.LineString):
            raise PolylineError(f"expected a LineString, got a {xy.geom_type}")
        if xy.is_empty:
            raise PolylineError("the LineString is empty")
        n = shapely.get_num_coordinates(xy)
        if n > MAX_POLYLINE_VERTICES:
            raise SizeError(_too_many(n))
        arr = np.asarray(xy.coords, dtype=float)[:, :2]
    else:
        if xy is None or isinstance(xy, (str, bytes, dict)):
            raise TypeError(f"xy must be {_XY_TYPES}, got {type(xy).__name__}")
        try:
            n = len(xy)
        except TypeError:
            raise TypeError(f"xy must be {_XY_TYPES}, got {type(xy).__name__}") from None
        if n > MAX_POLYLINE_VERTICES:
            raise SizeError(_too_many(n))
        try:
            raw = np.asarray(xy)
        except (TypeError, ValueError):
            raise TypeError(f"xy must be {_XY_TYPES} (not ragged)") from None
        if raw.dtype.kind == "c":
            raise TypeError(f"xy must be real numbers, got complex values ({raw.dtype})")
        if raw.dtype.kind not in "iuf":
            raise TypeError(f"xy must be {_XY_TYPES}, got values of dtype {raw.dtype}")
        arr = raw.astype(float)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise PolylineError(f"polyline must have shape (n, 2), got {arr.shape}")
    finite = np.isfinite(arr).all(axis=1)
    if finite.all():
        check_coordinates(arr, "polyline coordinate")
    return arr


def _too_many(n: int) -> str:
    return (
        f"the polyline has {n} vertices, more than the maximum {MAX_POLYLINE_VERTICES}; "
        "simplify it (shapely.simplify) or split it"
    )


def _check_fit_points(count: float, why: str) -> None:
    from comfort_planner.errors import SizeError

    if not count <= MAX_FIT_POINTS:
        raise SizeError(
            f"{why} needs {count:.3g} fit points, more than the maximum {MAX_FIT_POINTS}; "
            "use a larger rounding_m or max_deviation_m, or split the polyline"
        )


def _distinct(pts: np.ndarray) -> np.ndarray:
    """Finite vertices with consecutive duplicates merged (at least 2 left)."""
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        raise PolylineError(f"vertex {int(np.flatnonzero(bad)[0])} is not finite: {pts[bad][0]}")
    if pts.shape[0] == 0:
        raise PolylineError("polyline has no vertices")
    keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > DUPLICATE_TOLERANCE_M])
    pts = pts[keep]
    if pts.shape[0] < 2:
        raise PolylineError("polyline needs at least 2 distinct vertices")
    return pts


def _round_corners(pts: np.ndarray, sigma: float) -> np.ndarray:
    """Resample every σ/4 and low-pass with a Gaussian of σ (m), ends point-reflected."""
    d = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    n = max(int(math.ceil(4.0 * d[-1] / sigma)), _DEGREE + 1)
    s = np.linspace(0.0, d[-1], n + 1)
    res = np.column_stack([np.interp(s, d, pts[:, 0]), np.interp(s, d, pts[:, 1])])
    # Point reflection at each end (p0 - (p_k - p0)) over the kernel's reach: the filter
    # then maps straight lines to themselves and leaves the end points fixed.
    m = min(16, n)  # 4σ at σ/4 spacing
    left = 2.0 * res[0] - res[1 : m + 1][::-1]
    right = 2.0 * res[-1] - res[-m - 1 : -1][::-1]
    padded = np.vstack([left, res, right])
    out = gaussian_filter1d(padded, sigma / (d[-1] / n), axis=0, mode="nearest", truncate=4.0)
    return out[m : m + n + 1]


def _densify(pts: np.ndarray) -> np.ndarray:
    """Too few vertices for a quintic: sample the interpolating spline of degree
    ``min(n − 1, 3)`` (a straight line for two vertices) at 3 or more extra points per
    edge (6 edges at least), keeping the vertices."""
    n = pts.shape[0]
    u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    u /= u[-1]
    parts = max(4, -(-(_DEGREE + 1) // (n - 1)))  # at least 4 parts per edge, 6 edges in all
    frac = np.arange(parts) / parts
    uu = np.concatenate([(u[:-1, None] + np.diff(u)[:, None] * frac).ravel(), [1.0]])
    if n == 2:
        return pts[0] + (pts[1] - pts[0]) * uu[:, None]
    tck, _ = splprep([pts[:, 0], pts[:, 1]], u=u, k=min(n - 1, 3), s=0)
    dense = np.column_stack(splev(uu, tck))
    dense[::parts] = pts  # the vertices themselves, exactly
    return dense


# ----------------------------------------------------------------------------- tables


@dataclass(frozen=True, eq=False)
class _Tables:
    """The spline, its derivatives and the arc-length / heading table (internal)."""

    g: BSpline
    d1: BSpline
    d2: BSpline
    d3: BSpline
    u: np.ndarray  # piece ends in u, (m + 1,)
    s: np.ndarray  # arc length at piece ends, (m + 1,)
    theta: np.ndarray  # heading at piece ends, unwrapped, (m + 1,)
    u_of_s: CubicHermiteSpline


def _frame(d1: np.ndarray, d2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|g'| and the cross product g' × g'' for derivative arrays shaped (2, ...)."""
    return np.hypot(d1[0], d1[1]), d1[0] * d2[1] - d1[1] * d2[0]


def _piece_integrals(tab_d1, tab_d2, lo, hi, rule):
    """Length and turning of pieces [lo, hi] in u by a Gauss–Legendre rule."""
    x, w = rule
    half = 0.5 * (hi - lo)
    uu = (0.5 * (hi + lo))[:, None] + half[:, None] * x[None, :]
    speed, cross = _frame(tab_d1(uu), tab_d2(uu))
    length = half * (speed @ w)
    turn = half * ((cross / np.maximum(speed, 1e-300) ** 2) @ w)
    return length, turn


def _build_tables(g: BSpline) -> tuple[_Tables, float]:
    d1, d2, d3 = g.derivative(1), g.derivative(2), g.derivative(3)
    knots = np.unique(g.t[_DEGREE : g.t.size - _DEGREE])
    edges = np.unique(np.concatenate([[0.0], knots, [1.0]]))
    edges = edges[(edges >= 0.0) & (edges <= 1.0)]
    # A first guess of the total length sets the absolute tolerance of every piece.
    rough, _ = _piece_integrals(d1, d2, edges[:-1], edges[1:], _GL_HI)
    tol = ARC_LENGTH_RTOL * max(float(rough.sum()), 1e-9)
    for _ in range(40):
        lo, hi = edges[:-1], edges[1:]
        l_lo, _ = _piece_integrals(d1, d2, lo, hi, _GL_LO)
        l_hi, turn = _piece_integrals(d1, d2, lo, hi, _GL_HI)
        bad = (np.abs(l_hi - l_lo) > tol) | (np.abs(turn) > _MAX_PIECE_TURN)
        if not bad.any():
            break
        edges = np.sort(np.concatenate([edges, 0.5 * (lo[bad] + hi[bad])]))
    else:
        raise PolylineError("arc-length quadrature did not converge (a near-cusp?)")
    err = float(np.abs(l_hi - l_lo).sum())
    s = np.concatenate([[0.0], np.cumsum(l_hi)])
    d1e = d1(edges)
    theta0 = math.atan2(d1e[1, 0], d1e[0, 0])
    theta = theta0 + np.concatenate([[0.0], np.cumsum(turn)])
    speed = np.hypot(d1e[0], d1e[1])
    u_of_s = CubicHermiteSpline(s, edges, 1.0 / speed)
    tables = _Tables(
        g=g,
        d1=d1,
        d2=d2,
        d3=d3,
        u=_readonly(edges),
        s=_readonly(s),
        theta=_readonly(theta),
        u_of_s=u_of_s,
    )
    return tables, err


def _u_at(t: _Tables, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Spline parameter u at arc lengths s (clipped), and the table piece index."""
    j = np.clip(np.searchsorted(t.s, s, side="right") - 1, 0, t.s.size - 2)
    u0, u1, s0 = t.u[j], t.u[j + 1], t.s[j]
    u = np.clip(t.u_of_s(s), u0, u1)
    x, w = _GL_HI
    for _ in range(_NEWTON_MAX):
        half = 0.5 * (u - u0)
        uu = (u0 + half)[:, None] + half[:, None] * x[None, :]
        d1q = t.d1(uu)
        s_u = s0 + half * (np.hypot(d1q[0], d1q[1]) @ w)
        d1u = t.d1(u)
        step = (s - s_u) / np.hypot(d1u[0], d1u[1])
        u = np.clip(u + step, u0, u1)
        if np.all(np.abs(s - s_u) < _NEWTON_TOL_M):
            break
    return u, j


def _geometry_at(t: _Tables, u: np.ndarray, j: np.ndarray) -> np.ndarray:
    """x, y, θ, κ, dκ/ds (stacked) at spline parameters ``u`` of table pieces ``j``."""
    p, d1, d2, d3 = t.g(u), t.d1(u), t.d2(u), t.d3(u)
    speed, cross = _frame(d1, d2)
    kappa = cross / speed**3
    # dκ/du of cross/|g'|³, then dκ/ds = (dκ/du)/|g'|.
    dot12 = d1[0] * d2[0] + d1[1] * d2[1]
    cross13 = d1[0] * d3[1] - d1[1] * d3[0]
    dkappa = (cross13 / speed**3 - 3.0 * cross * dot12 / speed**5) / speed
    th_ref = t.theta[j]
    theta = th_ref + _wrap(np.arctan2(d1[1], d1[0]) - th_ref)
    return np.stack([p[0], p[1], theta, kappa, dkappa])


# ----------------------------------------------------------------------------- path


@dataclass(frozen=True, eq=False)
class PolylinePath:
    """A polyline smoothed into a G3 quintic spline, parameterised by arc length.

    Build it with :func:`path_from_polyline`; it satisfies
    :class:`comfort_planner.paths.geometry.PathLike`. All arrays are read-only.

    Attributes
    ----------
    length : float
        Total arc length, m.
    segment_bounds : numpy.ndarray
        Arc length at the segment ends, m, shape (n_segments + 1,): 0 first,
        ``length`` last.
    segment_names : tuple of str
        One name per segment (``"S1"``, ``"S2"``, … by default).
    vertices : numpy.ndarray
        The points the spline was fitted to, m, shape (n, 2): the input vertices with
        duplicates merged, or the rounded resampled polyline, or a densified short
        polyline (see the module notes).
    vertex_s : numpy.ndarray
        Arc length of the curve point fitted to each of :attr:`vertices`, m, shape (n,).
    smoothing : float
        The r.m.s. tolerance the spline was fitted with, m.
    rounding_m : float
        The σ of the corner-rounding low-pass, m (0: none).
    fit_rms_m, fit_max_m : float
        r.m.s. and largest distance between a vertex and its fitted curve point, m
        (0 up to round-off when ``smoothing = 0``).
    max_abs_kappa, max_abs_dkappa : float
        Largest |κ| (1/m) and |dκ/ds| (1/m²), sampled at 8 points per table piece.
    min_speed_ratio : float
        Smallest ``|dg/du|`` over its mean (the curve is a near-cusp below
        :data:`MIN_SPEED_RATIO`).
    arc_length_error_m : float
        Estimated error of the arc-length table (sum over pieces of the difference of
        the 10- and 20-node quadratures), m.
    deviation_m : float
        Hausdorff distance between the smooth path and the input polyline (both ways,
        dense samples), m.
    polyline_length_m : float
        Length of the input polyline (duplicates merged), m.
    """

    length: float
    segment_bounds: np.ndarray
    segment_names: tuple[str, ...]
    vertices: np.ndarray
    vertex_s: np.ndarray
    smoothing: float
    rounding_m: float
    fit_rms_m: float
    fit_max_m: float
    max_abs_kappa: float
    max_abs_dkappa: float
    min_speed_ratio: float
    arc_length_error_m: float
    deviation_m: float
    polyline_length_m: float
    _tables: _Tables = field(repr=False)

    def segment_of(self, s: Any) -> np.ndarray:
        """Index of the segment containing each arc length ``s`` (m), clipped to the path.

        A segment end belongs to the segment it starts; ``s = length`` to the last one.

        Parameters
        ----------
        s : array_like
            Arc lengths, m, any shape.
        """
        return segment_index(s, self.segment_bounds, self.length)

    def evaluate(self, s: Any) -> PathSample:
        """Geometry at arc lengths ``s`` (m, any shape), clipped to ``[0, length]``.

        Parameters
        ----------
        s : array_like
            Arc lengths, m, any shape.

        Returns
        -------
        PathSample
            Arrays shaped like ``s``: position (m), heading (rad, continuous along the
            path), κ (1/m, positive turning left) and dκ/ds (1/m²).

        Raises
        ------
        ValueError
            If ``s`` contains NaN.
        """
        return evaluate_in_chunks(s, self.length, self._evaluate_flat, _CHUNK)

    def _evaluate_flat(self, s: np.ndarray) -> np.ndarray:
        u, j = _u_at(self._tables, s)
        return _geometry_at(self._tables, u, j)

    def with_segments(
        self, segment_at: Sequence[float] | np.ndarray | None, names: Sequence[str] | None = None
    ) -> PolylinePath:
        """The same curve split into segments at other arc lengths.

        Parameters
        ----------
        segment_at : sequence of float or None
            Interior segment ends, m, strictly increasing inside ``(0, length)``; None
            for a single segment.
        names : sequence of str, optional
            One name per segment; ``"S1"``, ``"S2"``, … by default.

        Raises
        ------
        PolylineError
            If the arc lengths or the names do not fit the path.
        """
        bounds, labels = _segments(self.length, segment_at, names)
        return dataclasses.replace(self, segment_bounds=bounds, segment_names=labels)

    def project(self, points: Any) -> np.ndarray:
        """Arc length (m) of the curve point nearest to each of ``points`` ((n, 2) or (2,), m).

        Found on a 1 cm polyline of the curve (:meth:`shapely.LineString.project`),
        then polished by Newton steps on ``(p(s) − q) · t(s) = 0``; exact to ~1e-10 m
        where the nearest point is unique and not at an end.

        Parameters
        ----------
        points : array_like
            Points, shape ``(n, 2)`` or ``(2,)``, m.
        """
        q = np.asarray(points, dtype=float)
        single = q.ndim == 1
        q = np.atleast_2d(q)
        if q.shape[-1] != 2 or not np.isfinite(q).all():
            raise ValueError("project: points must be finite with shape (n, 2) or (2,)")
        line = self.to_linestring(ds=0.01)
        s = np.asarray(shapely.line_locate_point(line, shapely.points(q)), dtype=float)
        s *= self.length / line.length
        for _ in range(4):
            g = self.evaluate(s)
            dx, dy = g.x - q[:, 0], g.y - q[:, 1]
            c, sn = np.cos(g.theta), np.sin(g.theta)
            f = dx * c + dy * sn  # (p − q) · t
            df = 1.0 + g.kappa * (dy * c - dx * sn)  # d/ds of it: 1 + κ (p − q) · n
            s = np.clip(s - f / np.where(np.abs(df) > 1e-6, df, 1.0), 0.0, self.length)
        return s[0] if single else s

    def to_linestring(self, ds: float = 0.05) -> shapely.LineString:
        """The smooth curve as a shapely LineString with vertices at most ``ds`` (m) apart.

        Parameters
        ----------
        ds : float
            Largest vertex spacing, m.
        """
        return _linestring(self, ds)


def _linestring(path, ds: float) -> shapely.LineString:
    """``path`` (any ``PathLike``) as a shapely LineString, vertices at most ``ds`` m apart."""
    if not (math.isfinite(ds) and ds > 0.0):
        raise ValueError(f"ds must be a positive number of metres, got {ds!r}")
    n = max(int(math.ceil(path.length / ds)), 1)
    g = path.evaluate(np.linspace(0.0, path.length, n + 1))
    return shapely.LineString(np.column_stack([g.x, g.y]))


def _segments(
    length: float, segment_at: Any, names: Sequence[str] | None
) -> tuple[np.ndarray, tuple[str, ...]]:
    if segment_at is None:
        inner = np.empty(0)
    else:
        try:
            inner = np.asarray(segment_at, dtype=float).ravel()
        except (TypeError, ValueError):
            raise PolylineError(f"segment_at must be numbers (m), got {segment_at!r}") from None
    if not np.isfinite(inner).all():
        raise PolylineError("segment_at must be finite arc lengths (m)")
    if inner.size and not (inner[0] > 0.0 and inner[-1] < length):
        raise PolylineError(
            f"segment_at must lie strictly inside (0, {length:.6g}) m, the path's length; "
            f"got {inner.min():.6g} .. {inner.max():.6g}"
        )
    if inner.size > 1 and not np.all(np.diff(inner) > 0.0):
        raise PolylineError("segment_at must be strictly increasing")
    bounds = _readonly(np.concatenate([[0.0], inner, [length]]))
    n_seg = bounds.size - 1
    if names is None:
        labels = tuple(f"S{i + 1}" for i in range(n_seg))
    else:
        labels = tuple(str(v) for v in names)
        if len(labels) != n_seg:
            raise PolylineError(f"{len(labels)} names for {n_seg} segments")
    return bounds, labels


def path_from_polyline(
    xy: Any,
    *,
    smoothing: float = 0.0,
    rounding_m: float | None = None,
    max_deviation_m: float = DEFAULT_MAX_DEVIATION_M,
    segment_at: Sequence[float] | np.ndarray | None = None,
    names: Sequence[str] | None = None,
    allow_reverse: bool = True,
    start_direction: int = 1,
) -> PolylinePath | CuspPolylinePath:
    """A G3 smooth, arc-length parameterised path through (or near) a polyline.

    By default (``rounding_m=None``) a polyline without corners (no vertex turning more
    than :data:`CORNER_ANGLE_RAD`) is interpolated; one with corners, or whose
    interpolation strays, has its corners rounded with the largest σ that keeps the
    path within ``max_deviation_m`` of the polyline (σ starts at
    ``max_deviation_m / 0.56`` and shrinks until the bound holds). Whatever the
    options, the result is never farther than ``max_deviation_m`` from the polyline
    (Hausdorff distance, :attr:`PolylinePath.deviation_m`) nor longer than
    :data:`MAX_LENGTH_RATIO` × its length: otherwise :class:`PolylineError` — so it
    never loops.

    Parameters
    ----------
    xy : array_like of shape (n, 2) or shapely.LineString
        Vertices in travel order, m (a LineString's z, if any, is ignored): real
        numbers (numpy integer or float arrays, lists, tuples), at most
        :data:`MAX_POLYLINE_VERTICES` vertices within ±2²³ m
        (:data:`~comfort_planner.io.sizing.MAX_ABS_COORDINATE_M`).
    smoothing : float
        r.m.s. distance allowed between the (rounded) points and the curve, m (≥ 0). 0
        interpolates them; about the noise level for a noisy polyline.
    rounding_m : float or None
        Standard deviation σ (m, along the polyline, ≥ 0) of the Gaussian low-pass
        that rounds corners before the fit; 0 = none (interpolate); ``None`` (default)
        = chosen automatically as above. See the module notes.
    max_deviation_m : float
        Largest allowed Hausdorff distance between the path and the polyline, m (at
        least :data:`MIN_DEVIATION_M` and ``8 × length / MAX_DEVIATION_POINTS``;
        ``math.inf`` turns the check off). The distance is measured on both lines
        densified every ``max_deviation_m / 8`` and over-estimated by at most half that.
    segment_at : sequence of float, optional
        Arc lengths along the *smooth* path (m), strictly increasing inside
        ``(0, length)``, where segments end; default a single segment. To split at
        given points (e.g. the polyline's corners), build once and use
        :meth:`PolylinePath.with_segments` with :meth:`PolylinePath.project`.
    names : sequence of str, optional
        One name per segment; default ``"S1"``, ``"S2"``, ….
    allow_reverse : bool
        A polyline that doubles back (an interior vertex turning by at least
        π − :data:`CUSP_TOL_RAD`) is a reversing manoeuvre: split at every such cusp into
        legs driven in alternating directions (default True; see the module notes).
        False refuses it, naming the vertex.
    start_direction : int
        Direction of the first leg: +1 forward (default) or -1 reverse.

    Returns
    -------
    PolylinePath or CuspPolylinePath
        A :class:`PolylinePath` when the polyline has no cusp; else a
        :class:`CuspPolylinePath` (legs, ``directions``, a segment bound at every cusp).

    Raises
    ------
    TypeError
        ``xy`` that is not real numbers (a string, complex values, ``None``), or
        ``smoothing``, ``rounding_m``, ``max_deviation_m`` that are not real numbers
        (the message names the parameter and the accepted types).
    comfort_planner.errors.SizeError
        More than :data:`MAX_POLYLINE_VERTICES` vertices, coordinates beyond ±2²³ m, a
        ``rounding_m`` that needs more than :data:`MAX_FIT_POINTS` fit points, or a
        ``max_deviation_m`` too fine for the polyline's length (checked before any
        array of that size is made).
    PolylineError
        Not an (n, 2) array or LineString, non-finite vertices, fewer than 2 distinct
        vertices, a negative or non-finite ``smoothing`` or ``rounding_m``, a
        ``max_deviation_m`` below :data:`MIN_DEVIATION_M`, a fit that
        fails or has a (near-)cusp, ``segment_at`` / ``names`` that do not fit the path,
        or a result farther than ``max_deviation_m`` from the polyline or longer than
        :data:`MAX_LENGTH_RATIO` × it; with ``allow_reverse=False``, a cusp (named by its
        vertex, position and turning angle); legs whose fits do not meet at a cusp.

    Warns
    -----
    RuntimeWarning
        If FITPACK reports that the smoothing condition could not be met exactly.
    """
    import numbers

    from comfort_planner.errors import SizeError

    smoothing = _metres("smoothing", smoothing)
    if isinstance(max_deviation_m, bool) or not isinstance(max_deviation_m, numbers.Real):
        raise TypeError(
            "max_deviation_m must be a real number of metres (or math.inf), got "
            f"{type(max_deviation_m).__name__}"
        )
    max_deviation_m = float(max_deviation_m)
    if not max_deviation_m >= MIN_DEVIATION_M:
        raise PolylineError(
            f"max_deviation_m must be at least {MIN_DEVIATION_M:g} m (or math.inf), got "
            f"{max_deviation_m!r}"
        )
    if rounding_m is not None:
        rounding_m = _metres("rounding_m", rounding_m)
    polyline = _distinct(_vertices(xy))
    if start_direction not in (1, -1) or isinstance(start_direction, bool):
        raise PolylineError(f"start_direction must be +1 or -1, got {start_direction!r}")
    # The deviation is measured on both lines densified every ``spacing`` m: sized first.
    poly_len = float(np.sum(np.hypot(*np.diff(polyline, axis=0).T)))
    if math.isfinite(max_deviation_m):
        spacing = max_deviation_m / 8.0
        if poly_len / spacing > MAX_DEVIATION_POINTS:
            raise SizeError(
                f"max_deviation_m = {max_deviation_m:g} m is too fine for a {poly_len:.6g} m "
                f"polyline: the deviation is measured every {spacing:g} m, more than "
                f"{MAX_DEVIATION_POINTS} points; use max_deviation_m >= "
                f"{8.0 * poly_len / MAX_DEVIATION_POINTS:.3g} m"
            )
    else:
        spacing = max(poly_len / 4000.0, 0.01)
    cusp_at, cusp_turn = find_cusps(polyline)
    if cusp_at.size:
        if not allow_reverse:
            i = int(cusp_at[0])
            raise PolylineError(
                f"the polyline doubles back at vertex {i} ({polyline[i, 0]:.4g}, "
                f"{polyline[i, 1]:.4g}) m, turning {math.degrees(abs(cusp_turn[0])):.1f}° (a "
                f"cusp: within {math.degrees(CUSP_TOL_RAD):g}° of 180°); allow_reverse=True "
                "drives it as a reversal, or remove the spike"
            )
        return _cusp_path(
            polyline,
            cusp_at,
            start_direction,
            dict(smoothing=smoothing, rounding_m=rounding_m, max_deviation_m=max_deviation_m),
            segment_at,
            names,
            spacing,
        )

    def within(path: PolylinePath) -> bool:
        return (
            path.deviation_m <= max_deviation_m
            and path.length <= MAX_LENGTH_RATIO * poly_len * (1 + 1e-12)
        )

    def build(sigma: float) -> PolylinePath:
        return _build(polyline, poly_len, smoothing, sigma, segment_at, names, spacing)

    if rounding_m is not None:
        path = build(rounding_m)
        if not within(path):
            raise PolylineError(_stray(path, poly_len, max_deviation_m))
        return path
    if _max_turn(polyline) <= CORNER_ANGLE_RAD and polyline.shape[0] > _DEGREE:
        path = build(0.0)
        if within(path):
            return path
    sigma = min(max_deviation_m / _CUT_PER_SIGMA, poly_len / 8.0)
    for _ in range(12):
        path = build(sigma)
        if within(path):
            return path
        sigma *= float(np.clip(0.95 * max_deviation_m / max(path.deviation_m, 1e-12), 0.3, 0.9))
    raise PolylineError(_stray(path, poly_len, max_deviation_m))


def _max_turn(pts: np.ndarray) -> float:
    """Largest turning angle at an interior vertex, rad."""
    if pts.shape[0] < 3:
        return 0.0
    d = np.diff(pts, axis=0)
    ang = np.arctan2(d[:, 1], d[:, 0])
    return float(np.max(np.abs(np.angle(np.exp(1j * np.diff(ang))))))


def _stray(path: PolylinePath, poly_len: float, bound: float) -> str:
    return (
        f"the smooth path strays {path.deviation_m:.3g} m from the polyline (bound "
        f"{bound:g} m) and is {path.length:.4g} m long for a {poly_len:.4g} m polyline "
        f"(at most {MAX_LENGTH_RATIO:g}x) with rounding_m = {path.rounding_m:g} m; "
        + (
            "round the corners (rounding_m > 0, or the default None)"
            if path.rounding_m == 0.0
            else "use a smaller rounding_m, or raise max_deviation_m"
        )
    )


def _deviation(curve: np.ndarray, polyline: np.ndarray, spacing: float) -> float:
    """Hausdorff distance (m) between the curve samples and the polyline, both ways,
    over-estimated by at most ``spacing / 2``.

    Both lines are densified to vertices at most ``spacing`` apart; each point's distance
    to the other line is taken to the segments beside its nearest vertex there (a k-d
    tree, :class:`scipy.spatial.cKDTree`): never less than the true distance, and at most
    ``spacing / 2`` more (a vertex of the nearest segment lies within that of the foot of
    the perpendicular). O((m + n) log(m + n)) for m and n points. (``shapely.distance``
    of every point to the whole line is O(m·n): 25 s for 10⁴ vertices.)
    """
    a, b = _densified(curve, spacing), _densified(polyline, spacing)
    return max(_to_line(a, b), _to_line(b, a))


def _densified(line: np.ndarray, spacing: float) -> np.ndarray:
    """``line`` with vertices inserted so that none are more than ``spacing`` apart."""
    seg = np.hypot(*np.diff(line, axis=0).T)
    parts = np.maximum(np.ceil(seg / spacing).astype(np.int64), 1)
    start = np.repeat(line[:-1], parts, axis=0)
    step = np.repeat(np.diff(line, axis=0) / parts[:, None], parts, axis=0)
    k = np.arange(int(parts.sum())) - np.repeat(np.cumsum(parts) - parts, parts)
    return np.vstack([start + step * k[:, None], line[-1:]])


def _to_line(points: np.ndarray, line: np.ndarray) -> float:
    """Largest distance (m) from ``points`` to the polyline ``line`` through the segments
    beside each point's nearest vertex (an upper bound, see :func:`_deviation`)."""
    from scipy.spatial import cKDTree

    _, i = cKDTree(line).query(points)
    best = np.full(points.shape[0], np.inf)
    for j in (i - 1, i):
        j = np.clip(j, 0, line.shape[0] - 2)
        p0, d = line[j], line[j + 1] - line[j]
        length2 = np.einsum("ij,ij->i", d, d)
        w = np.einsum("ij,ij->i", points - p0, d) / np.where(length2 > 0.0, length2, 1.0)
        foot = p0 + d * np.clip(w, 0.0, 1.0)[:, None]
        best = np.minimum(best, np.hypot(*(points - foot).T))
    return float(best.max())


def _build(
    polyline: np.ndarray,
    poly_len: float,
    smoothing: float,
    rounding_m: float,
    segment_at,
    names,
    spacing: float,
) -> PolylinePath:
    """The smooth path for one choice of σ (see :func:`path_from_polyline`); the
    deviation is measured on lines densified every ``spacing`` m."""
    pts = polyline
    if rounding_m > 0.0:
        _check_fit_points(4.0 * poly_len / rounding_m, f"rounding_m = {rounding_m:g} m")
        pts = _round_corners(pts, rounding_m)
    elif pts.shape[0] <= _DEGREE:
        pts = _densify(pts)
    n = pts.shape[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # FITPACK warnings are turned into ours below
        ((knots, coef, k), u_fit), _, ier, msg = splprep(
            [pts[:, 0], pts[:, 1]], k=_DEGREE, s=n * smoothing**2, full_output=True
        )
    if ier > 3:
        raise PolylineError(f"spline fit failed: {' '.join(str(msg).split())}")
    if ier > 0:
        warnings.warn(
            f"path_from_polyline: {' '.join(str(msg).split())}", RuntimeWarning, stacklevel=2
        )
    # axis=1: evaluating gives (2, ...) arrays, x first, y second.
    g = BSpline(np.asarray(knots, dtype=float), np.vstack(coef), k, axis=1)
    _check_cusp(g)
    tables, err = _build_tables(g)
    length = float(tables.s[-1])
    # Dense samples (8 per table piece, ends included) for the speed and κ figures.
    frac = np.linspace(0.0, 1.0, 9)[:-1]
    u_dense = np.concatenate(
        [(tables.u[:-1, None] + np.diff(tables.u)[:, None] * frac[None, :]).ravel(), [1.0]]
    )
    speed = np.hypot(*tables.d1(u_dense))
    u_fit = np.asarray(u_fit, dtype=float)
    fitted = g(u_fit)
    dev = np.hypot(fitted[0] - pts[:, 0], fitted[1] - pts[:, 1])
    bounds, labels = _segments(length, segment_at, names)
    path = PolylinePath(
        length=length,
        segment_bounds=bounds,
        segment_names=labels,
        vertices=_readonly(pts),
        vertex_s=_readonly(_exact_s(tables, u_fit)),
        smoothing=smoothing,
        rounding_m=rounding_m,
        fit_rms_m=float(np.sqrt(np.mean(dev**2))),
        fit_max_m=float(dev.max()),
        max_abs_kappa=0.0,
        max_abs_dkappa=0.0,
        min_speed_ratio=float(speed.min() / length),
        arc_length_error_m=err,
        deviation_m=0.0,
        polyline_length_m=poly_len,
        _tables=tables,
    )
    # The dense samples' geometry straight from their spline parameters (no s → u
    # inversion: u is known).
    piece = np.clip(np.searchsorted(tables.u, u_dense, side="right") - 1, 0, tables.u.size - 2)
    x, y, _, kappa, dkappa = _geometry_at(tables, u_dense, piece)
    return dataclasses.replace(
        path,
        max_abs_kappa=float(np.abs(kappa).max()),
        max_abs_dkappa=float(np.abs(dkappa).max()),
        deviation_m=_deviation(np.column_stack([x, y]), polyline, spacing),
    )


def _metres(name: str, value: Any, positive: bool = False) -> float:
    """A real number of metres (Python or numpy; TypeError otherwise), finite and ≥ 0
    (> 0 if ``positive``; PolylineError otherwise)."""
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(
            f"{name} must be a real number of metres (int, float or numpy scalar), got "
            f"{type(value).__name__}"
        )
    value = float(value)
    ok = value > 0.0 if positive else value >= 0.0
    if not (math.isfinite(value) and ok):
        raise PolylineError(
            f"{name} must be a finite number of metres {'> 0' if positive else '>= 0'}, "
            f"got {value!r}"
        )
    return value


def _check_cusp(g: BSpline) -> None:
    """Raise if the curve has a (near-)cusp, before the tables are built.

    Sampled 32 times per knot span: a cusp is where ``|g'|`` nearly vanishes or where the
    tangent turns by more than 90° between two neighbouring samples (a radius of
    curvature far below the vertex spacing; a sampled ``|g'|`` can miss the exact zero).
    """
    spans = np.unique(np.concatenate([[0.0], g.t[_DEGREE : g.t.size - _DEGREE], [1.0]]))
    frac = np.linspace(0.0, 1.0, 33)[:-1]
    u = np.concatenate([(spans[:-1, None] + np.diff(spans)[:, None] * frac).ravel(), [1.0]])
    d1 = g.derivative(1)(u)
    speed = np.hypot(d1[0], d1[1])
    # A rough arc length (trapezoid rule) is enough to compare with and to say where.
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))])
    reverse = np.einsum("ij,ij->j", d1[:, 1:], d1[:, :-1]) <= 0.0
    slow = speed < MIN_SPEED_RATIO * cum[-1]
    if slow.any() or reverse.any():
        i = int(np.argmin(speed)) if slow.any() else int(np.flatnonzero(reverse)[0])
        raise PolylineError(
            f"the fitted curve has a near-cusp at s = {cum[i]:.3f} m (the polyline doubles "
            "back on itself there); increase smoothing or fix the polyline"
        )


def _exact_s(t: _Tables, u: np.ndarray) -> np.ndarray:
    """Arc length at spline parameters ``u`` (20-node Gauss–Legendre from the piece start)."""
    j = np.clip(np.searchsorted(t.u, u, side="right") - 1, 0, t.u.size - 2)
    x, w = _GL_HI
    half = 0.5 * (u - t.u[j])
    uu = (t.u[j] + half)[:, None] + half[:, None] * x[None, :]
    d1 = t.d1(uu)
    return t.s[j] + half * (np.hypot(d1[0], d1[1]) @ w)


# ----------------------------------------------------------------------------- cusps


def find_cusps(pts: np.ndarray, tol: float = CUSP_TOL_RAD) -> tuple[np.ndarray, np.ndarray]:
    """Interior vertices of ``pts`` ((n, 2), m) turning by at least π − ``tol`` (rad), and
    their turning angles (rad)."""
    if pts.shape[0] < 3:
        return np.empty(0, dtype=int), np.empty(0)
    d = np.diff(pts, axis=0)
    turn = np.angle(np.exp(1j * np.diff(np.arctan2(d[:, 1], d[:, 0]))))
    idx = np.flatnonzero(np.abs(turn) >= math.pi - tol) + 1
    return idx, turn[idx - 1]


def _direction_over(pts: np.ndarray, length: float) -> np.ndarray:
    """Unit direction from ``pts[0]`` to the point ``length`` m along the polyline."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    reach = min(length, float(cum[-1]))
    q = np.array([np.interp(reach, cum, pts[:, 0]), np.interp(reach, cum, pts[:, 1])])
    v = q - pts[0]
    return v / np.linalg.norm(v)


def _mirror(points: np.ndarray, c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``points`` reflected across the line through ``c`` normal to the unit vector ``t``."""
    return points - 2.0 * ((points - c) @ t)[:, None] * t[None, :]


@dataclass(frozen=True, eq=False)
class _ReverseLeg:
    """A leg fitted in travel order and driven in reverse: θ = travel direction + π (κ,
    κ' unchanged: dθ/ds is the travel direction's)."""

    inner: Any
    length: float = field(init=False)
    segment_bounds: np.ndarray = field(init=False)
    segment_names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", float(self.inner.length))
        object.__setattr__(self, "segment_bounds", self.inner.segment_bounds)
        object.__setattr__(self, "segment_names", tuple(self.inner.segment_names))

    def evaluate(self, s: Any) -> PathSample:
        g = self.inner.evaluate(s)
        return PathSample(
            s=g.s, x=g.x, y=g.y, theta=_readonly(g.theta + math.pi), kappa=g.kappa,
            dkappa=g.dkappa,
        )  # fmt: skip


@dataclass(frozen=True, eq=False)
class CuspPolylinePath:
    """A polyline with cusps as a chain of smooth legs driven in alternating directions.

    Built by :func:`path_from_polyline` when the polyline doubles back; a ``PathLike``
    with ``directions``. All arrays are read-only.

    Attributes
    ----------
    length : float
        Total arc length, m.
    segment_bounds : numpy.ndarray
        Arc lengths of the segment ends, m: a bound at every cusp (and at ``segment_at``).
    segment_names : tuple of str
        One name per segment (``"S1"``, ``"S2"``, … by default).
    directions : tuple of int
        +1/-1 per segment.
    legs : tuple of PolylinePath
        The fit of every leg (with its mirrored extensions), in travel order.
    cusps : tuple of float
        Arc lengths of the cusps, m.
    cusp_vertices : tuple of int
        Indices of the cusp vertices in the polyline (duplicates merged).
    heading_mismatch_rad : tuple of float
        At every cusp, the difference of the two legs' chair headings, rad.
    deviation_m : float
        Hausdorff distance between the path and the polyline, m.
    polyline_length_m : float
        Length of the polyline, m.
    """

    length: float
    segment_bounds: np.ndarray
    segment_names: tuple[str, ...]
    directions: tuple[int, ...]
    legs: tuple
    cusps: tuple[float, ...]
    cusp_vertices: tuple[int, ...]
    heading_mismatch_rad: tuple[float, ...]
    deviation_m: float
    polyline_length_m: float
    _chain: ChainedPath = field(repr=False)

    def evaluate(self, s: Any) -> PathSample:
        """Geometry at arc lengths ``s`` (m, any shape), clipped to ``[0, length]``.

        Parameters
        ----------
        s : array_like
            Arc lengths, m.

        Returns
        -------
        PathSample
            Position (m), the chair's heading (rad, continuous through the cusps), κ
            (1/m) and κ' (1/m²), shaped like ``s``.
        """
        return self._chain.evaluate(s)

    def to_linestring(self, ds: float = 0.05) -> shapely.LineString:
        """The path as a shapely LineString with vertices at most ``ds`` (m) apart.

        Parameters
        ----------
        ds : float
            Largest vertex spacing, m.
        """
        return _linestring(self, ds)

    def with_segments(
        self, segment_at: Sequence[float] | np.ndarray | None, names: Sequence[str] | None = None
    ) -> CuspPolylinePath:
        """The same path with segment ends at the cusps and at ``segment_at``.

        Parameters
        ----------
        segment_at : sequence of float or None
            Further interior segment ends, m, inside ``(0, length)``.
        names : sequence of str, optional
            One name per segment; ``"S1"``, ``"S2"``, … by default.

        Raises
        ------
        PolylineError
            If the arc lengths or the names do not fit the path.
        """
        bounds, labels, dirs = _cusp_segments(
            self.length, self.cusps, self._chain.directions[0], segment_at, names
        )
        return dataclasses.replace(
            self, segment_bounds=bounds, segment_names=labels, directions=dirs
        )


def _cusp_segments(length, cusps, first_direction, segment_at, names):
    """Bounds, names and directions of a path with ``cusps`` (m) and extra ``segment_at``."""
    extra, _ = _segments(length, segment_at, None)
    inner = np.unique(np.concatenate([np.asarray(cusps, dtype=float), extra[1:-1]]))
    bounds = _readonly(np.concatenate([[0.0], inner, [length]]))
    n_seg = bounds.size - 1
    if names is None:
        labels = tuple(f"S{i + 1}" for i in range(n_seg))
    else:
        labels = tuple(str(v) for v in names)
        if len(labels) != n_seg:
            raise PolylineError(
                f"{len(labels)} names for {n_seg} segments (a segment ends at every cusp)"
            )
    mids = 0.5 * (bounds[:-1] + bounds[1:])
    legs_before = np.searchsorted(np.asarray(cusps, dtype=float), mids)
    dirs = tuple(int(first_direction * (-1) ** k) for k in legs_before)
    return bounds, labels, dirs


def _cusp_path(polyline, cusp_at, start_direction, options, segment_at, names, spacing):
    """The :class:`CuspPolylinePath` of a polyline with cusps at vertices ``cusp_at``
    (its deviation measured on lines densified every ``spacing`` m, :func:`_deviation`)."""
    cuts = [0, *cusp_at.tolist(), polyline.shape[0] - 1]
    legs = [polyline[a : b + 1] for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    tangents = []
    for j in range(len(cusp_at)):
        u_in = -_direction_over(legs[j][::-1], CUSP_TANGENT_M)
        u_out = _direction_over(legs[j + 1], CUSP_TANGENT_M)
        t = u_in - u_out
        tangents.append(t / np.linalg.norm(t))
    parts, fits = [], []
    d = int(start_direction)
    for k, leg in enumerate(legs):
        ext, lo, hi = leg, None, None
        if k > 0:  # starts at cusp k - 1: extended backwards by its mirror image
            ext = np.vstack([_mirror(leg[1:], leg[0], tangents[k - 1])[::-1], ext])
            lo = leg[0]
        if k < len(legs) - 1:  # ends at cusp k: extended forwards by its mirror image
            ext = np.vstack([ext, _mirror(leg[:-1], leg[-1], tangents[k])[::-1]])
            hi = leg[-1]
        opts = dict(options)
        opts["max_deviation_m"] = math.inf  # judged on the whole path below
        if opts["rounding_m"] is None and _max_turn(leg) <= CORNER_ANGLE_RAD:
            opts["rounding_m"] = 0.0  # the reflection's corner is not the polyline's
        try:
            fit = path_from_polyline(ext, allow_reverse=False, **opts)
        except PolylineError as exc:
            raise PolylineError(f"leg {k + 1} (between cusps): {exc}") from None
        s_lo = 0.0 if lo is None else float(fit.project(lo))
        s_hi = fit.length if hi is None else float(fit.project(hi))
        if not s_hi > s_lo:
            raise PolylineError(f"leg {k + 1} (between cusps) has no length left after the fit")
        part = SubPath(fit, s_lo, s_hi)
        parts.append(part if d == 1 else _ReverseLeg(part))
        fits.append(fit)
        d = -d
    # the legs must meet at every cusp (a rounded leg may miss it)
    for k in range(1, len(parts)):
        a = parts[k - 1].evaluate(np.array([parts[k - 1].length]))
        b = parts[k].evaluate(np.array([0.0]))
        gap = math.hypot(float(a.x[0] - b.x[0]), float(a.y[0] - b.y[0]))
        if gap > 1e-6:
            i = int(cusp_at[k - 1])
            raise PolylineError(
                f"the legs' fits meet {gap:.3g} m apart at the cusp at vertex {i} "
                f"({polyline[i, 0]:.4g}, {polyline[i, 1]:.4g}) m; use rounding_m=0 near cusps "
                "(interpolate) or a finer polyline"
            )
    chain = ChainedPath(
        tuple(parts), tuple(int(start_direction) * (-1) ** k for k in range(len(parts)))
    )
    cusp_s = tuple(float(v) for v in np.cumsum([part.length for part in parts])[:-1])
    bounds, labels, dirs = _cusp_segments(chain.length, cusp_s, start_direction, segment_at, names)
    poly_len = float(np.sum(np.hypot(*np.diff(polyline, axis=0).T)))
    n = max(int(math.ceil(chain.length / 0.005)), 8)
    g = chain.evaluate(np.linspace(0.0, chain.length, n + 1))
    deviation = _deviation(np.column_stack([g.x, g.y]), polyline, spacing)
    bound = options["max_deviation_m"]
    if not deviation <= bound or chain.length > MAX_LENGTH_RATIO * poly_len * (1 + 1e-12):
        raise PolylineError(
            f"the smooth legs stray {deviation:.3g} m from the polyline (bound {bound:g} m) "
            f"and are {chain.length:.4g} m long for a {poly_len:.4g} m polyline; use a "
            "finer polyline, rounding_m=0, or raise max_deviation_m"
        )
    return CuspPolylinePath(
        length=float(chain.length),
        segment_bounds=bounds,
        segment_names=labels,
        directions=dirs,
        legs=tuple(fits),
        cusps=cusp_s,
        cusp_vertices=tuple(int(i) for i in cusp_at),
        heading_mismatch_rad=chain.heading_mismatch_rad,
        deviation_m=deviation,
        polyline_length_m=poly_len,
        _chain=chain,
    )
