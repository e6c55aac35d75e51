"""Tests of comfort_planner.paths.polyline: a polyline from elsewhere as a G3 arc-length path."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import comfort_planner as cp
from comfort_planner.errors import PolylineError
from comfort_planner.paths.geometry import PathLike
from comfort_planner.paths.polyline import PolylinePath, path_from_polyline


def _arc(radius: float, angle: float, spacing: float) -> np.ndarray:
    phi = np.linspace(0.0, angle, max(int(math.ceil(radius * angle / spacing)), 2) + 1)
    return np.column_stack([radius * np.cos(phi), radius * np.sin(phi)])


def _central(path: PolylinePath, s: np.ndarray, h: float = 1e-4):
    """Central differences of position, heading and curvature at arc lengths s."""
    a, b = path.evaluate(s + h), path.evaluate(s - h)
    return (
        np.hypot(a.x - b.x, a.y - b.y) / (2 * h),
        (a.theta - b.theta) / (2 * h),
        (a.kappa - b.kappa) / (2 * h),
    )


# ----------------------------------------------------------------------------- geometry


@pytest.mark.parametrize(("radius", "spacing"), [(1.0, 0.05), (2.5, 0.2), (6.0, 0.5)])
def test_circle_recovers_curvature_and_length(radius, spacing):
    xy = _arc(radius, 1.5 * math.pi, spacing)
    path = path_from_polyline(xy)
    assert isinstance(path, PathLike)
    assert path.length == pytest.approx(1.5 * math.pi * radius, rel=1e-6)
    s = np.linspace(0.0, path.length, 3001)
    g = path.evaluate(s)
    assert np.max(np.abs(g.kappa * radius - 1.0)) < 1e-2
    assert np.max(np.abs(g.dkappa)) * radius**2 < 0.05
    # The point at arc length s is at angle s / R on the circle (arc length is exact).
    err = np.hypot(g.x - radius * np.cos(s / radius), g.y - radius * np.sin(s / radius))
    assert err.max() < 1e-3 * spacing
    assert np.max(np.abs(g.theta - (math.pi / 2 + s / radius))) < 1e-3


def test_dense_circle_is_accurate_to_far_below_one_percent():
    path = path_from_polyline(_arc(2.0, 1.5 * math.pi, 0.05))
    g = path.evaluate(np.linspace(0.0, path.length, 5001))
    assert np.max(np.abs(g.kappa * 2.0 - 1.0)) < 1e-5
    assert path.length == pytest.approx(3.0 * math.pi, abs=1e-9)
    assert path.arc_length_error_m < 1e-11


def test_straight_polyline_has_zero_curvature_and_constant_heading():
    xy = np.column_stack([np.linspace(1.0, 11.0, 40), np.linspace(-2.0, 3.0, 40)])
    path = path_from_polyline(xy)
    g = path.evaluate(np.linspace(0.0, path.length, 501))
    assert path.length == pytest.approx(math.hypot(10.0, 5.0), rel=1e-12)
    assert np.max(np.abs(g.kappa)) < 1e-9
    assert np.max(np.abs(g.dkappa)) < 1e-7
    assert np.allclose(g.theta, math.atan2(5.0, 10.0), atol=1e-12)


def test_ellipse_curvature_matches_the_closed_form():
    a, b = 4.0, 2.0
    t = np.linspace(0.0, 1.8 * math.pi, 400)
    path = path_from_polyline(np.column_stack([a * np.cos(t), b * np.sin(t)]))
    g = path.evaluate(np.linspace(0.0, path.length, 2001))
    tt = np.unwrap(np.arctan2(g.y / b, g.x / a))
    exact = a * b / (a**2 * np.sin(tt) ** 2 + b**2 * np.cos(tt) ** 2) ** 1.5
    assert np.max(np.abs(g.kappa / exact - 1.0)) < 1e-4


@st.composite
def _smooth_curves(draw):
    """Dense samples of a random smooth wavy line, m, with |κ| up to about 2 1/m.

    (The checks below compare with central differences, whose own error grows like
    (κ h)²; beyond wheelchair-like curvatures they would test the differences.)
    """
    n = draw(st.integers(30, 300))
    wave = draw(st.floats(2.0, 8.0))
    # κ_max ≈ amp (2π/wave)² + 0.3 amp (4.1/wave)² ≈ 44.5 amp / wave².
    amp = draw(st.floats(0.0, 1.0)) * min(1.5, 2.0 * wave**2 / 44.5)
    rot = draw(st.floats(-math.pi, math.pi))
    length = draw(st.floats(3.0, 30.0))
    u = np.linspace(0.0, length, n)
    x, y = u, amp * np.sin(2 * math.pi * u / wave) + 0.3 * amp * np.cos(4.1 * u / wave)
    c, s = math.cos(rot), math.sin(rot)
    return np.column_stack([c * x - s * y, s * x + c * y])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_smooth_curves())
def test_unit_speed_and_consistent_derivatives(xy):
    path = path_from_polyline(xy)
    h = 1e-4
    s = np.linspace(h, path.length - h, 401)
    speed, dtheta, dkappa = _central(path, s, h)
    g = path.evaluate(s)
    assert np.max(np.abs(speed - 1.0)) < 1e-6
    # θ' = κ and (κ)' = κ' by central differences (error O(h²)·κ''').
    scale = 1.0 + np.max(np.abs(g.kappa))
    assert np.max(np.abs(dtheta - g.kappa)) < 1e-5 * scale
    assert np.max(np.abs(dkappa - g.dkappa)) < 1e-3 * (1.0 + np.max(np.abs(g.dkappa)))
    # The heading is the direction of motion.
    a, b = path.evaluate(s + h), path.evaluate(s - h)
    direction = np.arctan2(a.y - b.y, a.x - b.x)
    assert np.max(np.abs(np.angle(np.exp(1j * (direction - g.theta))))) < 1e-6
    # Interpolation: every vertex is on the curve, at its reported arc length.
    at = path.evaluate(path.vertex_s)
    assert np.max(np.hypot(at.x - path.vertices[:, 0], at.y - path.vertices[:, 1])) < 1e-9
    assert np.all(np.diff(path.vertex_s) > 0.0)
    assert path.vertex_s[0] == pytest.approx(0.0, abs=1e-12)
    assert path.vertex_s[-1] == pytest.approx(path.length, abs=1e-9)


def test_heading_is_unwrapped_over_several_turns():
    t = np.linspace(0.0, 6 * math.pi, 900)  # three turns of a spiral
    r = 1.0 + 0.2 * t
    path = path_from_polyline(np.column_stack([r * np.cos(t), r * np.sin(t)]))
    g = path.evaluate(np.linspace(0.0, path.length, 4001))
    assert np.all(np.diff(g.theta) > 0.0)  # turns left all the way
    # Tangent of r = 1 + 0.2 t: polar angle t plus atan(r / (dr/dt)).
    turn = 6 * math.pi + math.atan(r[-1] / 0.2) - math.atan(r[0] / 0.2)
    assert g.theta[-1] - g.theta[0] == pytest.approx(turn, abs=1e-3)
    # Queried out of order and one by one, the heading is the same (no per-call unwrap).
    s = np.array([path.length, 0.0, 0.5 * path.length])
    one = [float(path.evaluate(v).theta) for v in s]
    assert np.allclose(path.evaluate(s).theta, one, atol=1e-12)


# ----------------------------------------------------------------------------- planning


def test_casadi_plan_on_a_polyline_passes_verification():
    # 4 m straight, a quarter circle of radius 2 m to the left, 3 m straight; 10 cm vertices.
    phi = np.linspace(0.0, math.pi / 2, 32)
    xy = np.vstack(
        [
            np.column_stack([np.arange(-4.0, 0.0, 0.1), np.full(40, -2.0)]),
            np.column_stack([2.0 * np.sin(phi), -2.0 * np.cos(phi)]),
            np.column_stack([np.full(30, 2.0), np.arange(0.1, 3.01, 0.1)]),
        ]
    )
    path = path_from_polyline(xy, segment_at=[3.0, 6.0], names=("in", "turn", "out"))
    assert path.length == pytest.approx(7.0 + math.pi, rel=2e-3)
    traj = cp.time_parameterize(path, cp.Limits())
    check = cp.verify(traj)
    assert check.ok, check.failures()
    segs = cp.segment_comfort(traj)
    assert [s.name for s in segs] == ["in", "turn", "out"]
    assert max(s.a_w for s in segs) <= 0.31 * 1.02
    assert traj.length == pytest.approx(path.length)


def test_shapely_linestring_input_matches_numpy():
    xy = _arc(3.0, math.pi, 0.1)
    from_array = path_from_polyline(xy)
    line = shapely.LineString(np.column_stack([xy, np.zeros(len(xy))]))  # with z, ignored
    from_line = path_from_polyline(line)
    s = np.linspace(0.0, from_array.length, 101)
    assert from_line.length == pytest.approx(from_array.length, rel=1e-14)
    assert np.allclose(from_line.evaluate(s).kappa, from_array.evaluate(s).kappa, atol=1e-12)
    traj = cp.time_parameterize(path_from_polyline(shapely.LineString(xy)), cp.Limits())
    assert cp.verify(traj).ok


def test_duplicates_are_merged():
    xy = _arc(2.0, math.pi / 2, 0.1)
    doubled = np.repeat(xy, 2, axis=0)
    path = path_from_polyline(doubled)
    assert path.vertices.shape == xy.shape
    assert path.length == pytest.approx(path_from_polyline(xy).length, rel=1e-14)


def test_short_polylines():
    two = path_from_polyline([[0.0, 0.0], [3.0, 4.0]])
    g = two.evaluate(np.linspace(0.0, two.length, 11))
    assert two.length == pytest.approx(5.0, rel=1e-12)
    assert np.max(np.abs(g.kappa)) < 1e-9
    assert np.allclose(g.x, 0.6 * g.s) and np.allclose(g.y, 0.8 * g.s)
    corner = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]]
    three = path_from_polyline(corner, rounding_m=0.0, max_deviation_m=math.inf)
    hit = three.evaluate(three.vertex_s)
    for p in corner:  # the original vertices are on the curve
        assert np.min(np.hypot(hit.x - p[0], hit.y - p[1])) < 1e-9
    assert cp.verify(cp.time_parameterize(three)).ok


def test_smoothing_bounds_the_fit_and_rounds_a_noisy_corner():
    rng = np.random.default_rng(3)
    legs = [np.column_stack([np.arange(0.0, 5.0, 0.05), np.zeros(100)]),
            np.column_stack([np.full(101, 5.0), np.arange(0.0, 5.01, 0.05)])]  # fmt: skip
    xy = np.vstack(legs) + 0.01 * rng.standard_normal((201, 2))
    sharp = path_from_polyline(xy, rounding_m=0.0)
    smooth = path_from_polyline(xy, smoothing=0.05, rounding_m=0.0)
    assert smooth.fit_rms_m <= 0.05 * 1.001
    assert sharp.fit_rms_m < 1e-9
    assert smooth.max_abs_kappa < 0.1 * sharp.max_abs_kappa
    assert cp.verify(cp.time_parameterize(smooth)).ok


@pytest.mark.parametrize("sigma", [0.25, 0.5, 1.0])
def test_rounding_rounds_corners_and_keeps_legs_straight(sigma):
    corners = [(6.0, 0.0), (6.0, 5.0)]
    line = shapely.LineString([(0.0, 0.0), *corners, (12.0, 5.0)])
    # A 90° corner is cut by ~0.56σ: σ = 1 m needs a looser deviation bound.
    path = path_from_polyline(line, rounding_m=sigma, max_deviation_m=max(0.5, sigma))
    assert path.rounding_m == sigma
    s = np.linspace(0.0, path.length, 4001)
    g = path.evaluate(s)
    # End points and (straight) end headings are kept.
    assert (g.x[0], g.y[0]) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert (g.x[-1], g.y[-1]) == pytest.approx((12.0, 5.0), abs=1e-9)
    assert g.theta[0] == pytest.approx(0.0, abs=1e-6)
    assert g.theta[-1] == pytest.approx(0.0, abs=1e-6)
    # Straight beyond the kernel's reach (4σ) from a corner, up to the ringing of the
    # interpolating quintic, 1e-5 of the peak curvature there.
    s_corner = path.project(corners)
    far = (s < s_corner[0] - 4.5 * sigma) | (s > s_corner[1] + 4.5 * sigma)
    assert far.any()
    assert np.max(np.abs(g.kappa[far])) < 1e-4 * path.max_abs_kappa
    # The documented size of the rounding of a 90° corner.
    at = path.evaluate(s_corner)
    cut = np.hypot(np.array(corners)[:, 0] - at.x, np.array(corners)[:, 1] - at.y)
    assert np.all((cut > 0.5 * sigma) & (cut < 0.62 * sigma))
    assert 1.0 / sigma < path.max_abs_kappa < 1.25 / sigma
    if 5.0 > 9.0 * sigma:  # the 5 m middle leg is out of both corners' reach in its middle
        mid = np.argmin(np.abs(s - 0.5 * (s_corner[0] + s_corner[1])))
        assert g.theta[mid] == pytest.approx(math.pi / 2, abs=1e-4)
    assert cp.verify(cp.time_parameterize(path)).ok


def test_project_finds_the_arc_length_of_the_nearest_point():
    path = path_from_polyline(_arc(2.0, 3.0, 0.02))
    angles = np.array([0.3, 1.0, 2.5])
    radii = np.array([3.0, 1.5, 2.0])
    q = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    assert np.allclose(path.project(q), 2.0 * angles, atol=1e-9)
    one = path.project(q[1])
    assert np.ndim(one) == 0 and one == pytest.approx(2.0, abs=1e-9)
    assert path.project([10.0, -5.0]) == 0.0  # nearest to the start: clipped to the end
    with pytest.raises(ValueError, match="project"):
        path.project([[0.0, math.nan]])


# ----------------------------------------------------------------------------- segments


def test_segments_default_and_custom():
    xy = _arc(2.0, math.pi, 0.1)
    one = path_from_polyline(xy)
    assert one.segment_names == ("S1",)
    assert one.segment_bounds.tolist() == [0.0, one.length]
    three = path_from_polyline(xy, segment_at=[1.0, 4.0])
    assert three.segment_names == ("S1", "S2", "S3")
    assert three.segment_bounds.tolist() == [0.0, 1.0, 4.0, three.length]
    assert three.segment_of([0.0, 1.0, 3.9, three.length, 99.0]).tolist() == [0, 1, 1, 2, 2]
    at_vertices = one.with_segments(one.vertex_s[[10, 30]], names=["a", "b", "c"])
    assert at_vertices.segment_names == ("a", "b", "c")
    assert at_vertices.segment_bounds[1] == one.vertex_s[10]
    assert at_vertices.length == one.length


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"segment_at": [0.0]}, "strictly inside"),
        ({"segment_at": [100.0]}, "strictly inside"),
        ({"segment_at": [2.0, 1.0]}, "strictly increasing"),
        ({"segment_at": [1.0, np.nan]}, "finite"),
        ({"segment_at": [1.0], "names": ["x"]}, "1 names for 2 segments"),
        ({"smoothing": -0.1}, "smoothing"),
        ({"smoothing": math.inf}, "smoothing"),
        ({"rounding_m": -1.0}, "rounding_m"),
        ({"rounding_m": math.nan}, "rounding_m"),
        ({"max_deviation_m": 1e-12}, "at least 1e-06 m"),
        ({"max_deviation_m": -1.0}, "max_deviation_m"),
    ],
)
def test_bad_options(kwargs, match):
    with pytest.raises(PolylineError, match=match):
        path_from_polyline(_arc(2.0, math.pi, 0.1), **kwargs)


@pytest.mark.parametrize(
    ("xy", "match"),
    [
        ([[0.0, 0.0], [math.nan, 1.0], [2.0, 2.0]], "vertex 1 is not finite"),
        ([[0.0, 0.0], [1.0, math.inf]], "vertex 1 is not finite"),
        (np.zeros((5, 3)), r"shape \(n, 2\)"),
        (np.zeros(4), r"shape \(n, 2\)"),
        ([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]], "at least 2 distinct"),
        (np.empty((0, 2)), "no vertices"),
        (shapely.Point(0.0, 0.0), "expected a LineString"),
        (shapely.MultiLineString([[(0, 0), (1, 0)], [(2, 0), (3, 0)]]), "expected a LineString"),
        (shapely.LineString(), "empty"),
    ],
)
def test_bad_polylines(xy, match):
    with pytest.raises(PolylineError, match=match) as info:
        path_from_polyline(xy)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, ValueError)


def test_a_polyline_that_doubles_back_is_a_reversal_or_refused_with_the_vertex():
    back = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.0], [0.0, 0.0], [-1.0, 0.0]]
    with pytest.raises(PolylineError, match=r"doubles back at vertex 2 \(2, 0\) m, turning 180"):
        path_from_polyline(back, allow_reverse=False)
    path = path_from_polyline(back)  # forward 2 m, then 3 m in reverse
    assert path.directions == (1, -1) and path.cusps == pytest.approx((2.0,), abs=1e-9)
    assert path.length == pytest.approx(5.0, abs=1e-9)
    g = path.evaluate(np.array([1.0, 3.0]))
    assert g.x.tolist() == pytest.approx([1.0, 1.0]) and np.allclose(g.theta, 0.0)


def test_evaluate_shape_clipping_and_readonly():
    path = path_from_polyline(_arc(2.0, math.pi, 0.1))
    g = path.evaluate(np.array([[-1.0, 0.5], [2.0, 1e3]]))
    assert g.x.shape == (2, 2)
    assert g.s[0, 0] == 0.0 and g.s[1, 1] == path.length
    assert not g.kappa.flags.writeable and not path.segment_bounds.flags.writeable
    with pytest.raises(ValueError, match="NaN"):
        path.evaluate([0.0, math.nan])
    line = path.to_linestring(ds=0.02)
    assert line.length == pytest.approx(path.length, rel=1e-4)


# --------------------------------------------------------------------- default deviation
SPARSE = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 4.0], [9.0, 4.0], [9.0, 8.0]])


def _dense(points: np.ndarray, step: float = 0.1) -> np.ndarray:
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = int(np.ceil(np.linalg.norm(b - a) / step))
        out += [a + (b - a) * k / n for k in range(1, n + 1)]
    return np.array(out)


def _hausdorff(path, polyline) -> float:
    """Independent of the module: shapely's Hausdorff distance on dense samples."""
    g = path.evaluate(np.linspace(0.0, path.length, 4001))
    curve = shapely.LineString(np.column_stack([g.x, g.y]))
    return float(shapely.hausdorff_distance(curve, shapely.LineString(polyline), densify=0.01))


@pytest.mark.parametrize("dense", [False, True], ids=["sparse", "dense 0.1 m"])
def test_default_stays_near_a_cornered_polyline_and_within_limits(dense):
    xy = _dense(SPARSE) if dense else SPARSE
    path = path_from_polyline(xy)
    poly_len = 17.0
    assert path.length <= 1.1 * poly_len
    assert path.polyline_length_m == pytest.approx(poly_len)
    dev = _hausdorff(path, SPARSE)
    assert dev <= 0.5 + 1e-3
    assert path.deviation_m == pytest.approx(dev, abs=5e-3)
    # The heading never turns back on itself (no loop): it changes by the corners' sum.
    g = path.evaluate(np.linspace(0.0, path.length, 2001))
    assert np.ptp(g.theta) < math.pi / 2 + 1e-3  # a loop would add 2π
    result = cp.verify(cp.time_parameterize(path))
    assert result.ok, result.failures()


def test_deviation_bound_is_configurable_and_enforced():
    tight = path_from_polyline(SPARSE, max_deviation_m=0.2)
    assert _hausdorff(tight, SPARSE) <= 0.2 + 1e-3
    assert tight.rounding_m < path_from_polyline(SPARSE).rounding_m
    with pytest.raises(PolylineError, match="strays"):
        path_from_polyline(SPARSE, rounding_m=2.0)  # cuts the corners by about 1.1 m
    with pytest.raises(PolylineError, match="strays"):
        path_from_polyline(SPARSE, rounding_m=0.0)  # interpolating overshoots
    # Even without a deviation bound the length bound holds: the old default (interpolate)
    # was 22.85 m long for this 17 m polyline.
    with pytest.raises(PolylineError, match=r"22\.8\d m long for a 17 m polyline"):
        path_from_polyline(SPARSE, rounding_m=0.0, max_deviation_m=math.inf)
