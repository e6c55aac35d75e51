"""Every library entry point is sized before it allocates and checks its argument types
(issue 23 item 2): documented bounds accepted exactly, numpy scalars accepted, a wrong
type a ``TypeError`` naming the parameter and what is accepted."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import shapely
from _planned import poses_plan

import comfort_planner as cp
from comfort_planner.errors import PolylineError, SampleError, SizeError
from comfort_planner.limits import LIMIT_RANGES, Limits, Wheelchair
from comfort_planner.paths import polyline as pl
from comfort_planner.paths.polyline import path_from_polyline
from comfort_planner.paths.smooth import smooth_path_from_poses
from comfort_planner.trajectory.states import PathState, Stop


@pytest.fixture(scope="module")
def path():
    return smooth_path_from_poses([[0.0, 0.0], [3.0, 0.0], [5.0, 1.0]], [0.0, 0.0, 0.5])


@pytest.fixture(scope="module")
def traj():
    return poses_plan(((0.0, 0.0), (3.0, 0.0), (5.0, 1.0)), (0.0, 0.0, 0.5))


# --------------------------------------------------------------------------- Limits


@pytest.mark.parametrize("name", sorted(LIMIT_RANGES))
def test_documented_bounds_are_inclusive_and_accepted_exactly(name):
    lo, hi, _ = LIMIT_RANGES[name]
    assert getattr(Limits(**{name: lo}), name) == lo
    assert getattr(Limits(**{name: hi}), name) == hi
    for beyond in (np.nextafter(lo, -math.inf), np.nextafter(hi, math.inf), math.nan):
        with pytest.raises(ValueError, match=name):
            Limits(**{name: float(beyond)})


@pytest.mark.parametrize("value", [np.float32(1.0), np.float64(1.0), np.int64(1), 1, 1.0])
def test_limits_accept_numpy_scalars(value):
    lim = Limits(v_max=value, a_max=value, jerk_max=value)
    assert lim.v_max == 1.0 and type(lim.v_max) is float and type(lim.jerk_max) is float
    assert Wheelchair(track_m=np.float32(0.5)).track_m == 0.5


@pytest.mark.parametrize("value", ["1", None, True, np.bool_(True), 1 + 0j, [1.0]])
def test_limits_of_the_wrong_type_are_type_errors(value):
    with pytest.raises(TypeError, match=r"Limits\.v_max must be a real number \(int, float"):
        Limits(v_max=value)
    with pytest.raises(TypeError, match="vehicle must be a Wheelchair"):
        Limits(vehicle="robchair")


def test_the_planners_inner_bounds_may_go_below_the_documented_minima():
    """``--v-max 0.001`` was refused as "got 0.000996": the CasADi margin built a new
    ``Limits`` from the tightened bounds. They are the planner's own now."""
    low = Limits(aw_max=1e-5, v_max=1e-3, a_max=1e-3, jerk_max=1e-3)
    tight = low.tightened(0.004)
    assert tight.v_max == pytest.approx(0.000996) and tight.aw_max == pytest.approx(9.96e-6)
    assert tight.k_factor == low.k_factor and tight.vehicle is low.vehicle
    with pytest.raises(ValueError, match="margin"):
        low.tightened(1.0)


@pytest.mark.parametrize(
    "option", [["--v-max", "0.001"], ["--aw-max", "1e-5"], ["--a-max", "0.001"],
               ["--jerk-max", "0.001"]]
)  # fmt: skip
def test_plan_accepts_the_documented_minima(option, tmp_path, capsys):
    from comfort_planner.cli.plan import main

    f = tmp_path / "r.csv"
    f.write_text("name,x,y,theta\nA,0,0,0\nB,0.5,0,0\n")
    assert main([str(f), *option]) == 0
    assert capsys.readouterr().err == ""


# --------------------------------------------------------------------------- time_parameterize


def test_time_parameterize_type_errors_name_the_parameter(path):
    tp = cp.time_parameterize
    cases = [
        (lambda: tp(path, {"aw_max": 0.31}), r"limits must be a comfort_planner\.Limits.*\*\*d"),
        (lambda: tp(path, method=3), "method must be a TimeParameterizer.*casadi, ruckig, toppra"),
        (lambda: tp(path, method=cp.CasadiTiming), r"pass an instance, e\.g\. CasadiTiming\(\)"),
        (lambda: tp(path, start=(0.0, 0.0)), "start must be a PathState"),
        (lambda: tp(path, end=0.0), "end must be a PathState"),
        (lambda: tp(path, stops=[1]), r"stops must be Stop\(waypoint, dwell_s\)"),
        (lambda: tp(path, stops=3), "stops must be a sequence of Stop"),
        (lambda: tp(path, certify="no"), "certify must be True or False"),
        (lambda: tp(np.zeros((4, 2))), r"path must be a PathLike.*path_from_polyline"),
        (lambda: tp(shapely.LineString([(0, 0), (1, 0)])), "path_from_polyline"),
        (lambda: tp("waypoints/AL.csv"), "load_route"),
    ]  # fmt: skip
    for call, match in cases:
        with pytest.raises(TypeError, match=match):
            call()
    with pytest.raises(ValueError, match="unknown method 'fast'; known: casadi, ruckig, toppra"):
        tp(path, method="fast")


@pytest.mark.parametrize("name", ["casadi", "toppra", "ruckig"])
def test_a_method_may_be_given_by_its_registered_name(name, path):
    traj = cp.time_parameterize(path, Limits(), method=name, certify=False)
    assert traj.method == name and "certified" in traj.info


def test_time_parameterize_with_stops_and_states(path):
    traj = cp.time_parameterize(path, Limits(), start=PathState(0.0, 0.0), stops=[Stop(1, 0.5)])
    assert traj.info["certified"] is True and traj.stops


# --------------------------------------------------------------------------- verify


def test_verify_accepts_a_trajectory_samples_or_arrays(traj):
    smp = traj.sample(0.01)
    assert cp.verify(traj).ok
    by_samples = cp.verify(smp, limits=traj.limits)
    assert by_samples.ok
    arr = np.column_stack([smp.t, smp.x, smp.y])
    assert cp.verify(arr).ok
    assert cp.verify(np.column_stack([arr, smp.theta])).ok
    bad = cp.verify(np.column_stack([arr, smp.theta + 1.0]))
    assert not bad.get("heading vs travel direction").ok
    assert not cp.verify(traj, limits=Limits(v_max=0.1)).ok  # other limits: another verdict
    assert cp.verify_samples is cp.verification.checks.verify_samples
    assert cp.SampleError is SampleError


@pytest.mark.parametrize(
    ("arg", "match"),
    [
        ("al.csv", "a file name"),
        (b"al.csv", "a file name"),
        ([[0.0, 0.0, 0.0]] * 5, "got list"),
        (np.zeros((5, 2)), r"shape \(n, 3\) or \(n, 4\)"),
        (None, "got NoneType"),
    ],
)
def test_verify_of_anything_else_is_a_type_error(arg, match):
    with pytest.raises(TypeError, match=match):
        cp.verify(arg)


def test_verify_path_object_is_a_type_error(tmp_path):
    with pytest.raises(TypeError, match="a file name"):
        cp.verify(tmp_path / "al.csv")


def test_verify_dt_is_checked(traj):
    with pytest.raises(ValueError, match="longer than the"):
        cp.verify(traj, dt=1e6)  # was "array of sample points is empty"
    for dt in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="dt must be a positive"):
            cp.verify(traj, dt=dt)
    with pytest.raises(TypeError, match="dt must be a real number"):
        cp.verify(traj, dt="0.01")
    with pytest.raises(TypeError, match="limits must be a comfort_planner.Limits"):
        cp.verify(traj, limits={"v_max": 1})
    coarse = cp.verify(traj, dt=traj.duration / 2)  # four samples at least
    assert isinstance(coarse.ok, bool)


def test_verify_samples_type_and_size_errors():
    t = np.linspace(0.0, 3.0, 31)
    x, y = 0.1 * t**3, np.zeros_like(t)
    vs = cp.verify_samples
    with pytest.raises(TypeError, match="limits must be a comfort_planner.Limits"):
        vs(t, x, y, None, {"aw_max": 0.31})
    with pytest.raises(TypeError, match="x must be real numbers, got complex"):
        vs(t, x + 0j, y, None, Limits())
    with pytest.raises(TypeError, match="t must be a 1-D array of real numbers"):
        vs("0,1,2", x, y, None, Limits())
    with pytest.raises(TypeError, match="y must be a 1-D array"):
        vs(t, x, ["a"] * t.size, None, Limits())
    with pytest.raises(SampleError, match="at least 4 samples"):
        vs(t[:3], x[:3], y[:3], None, Limits())
    with pytest.raises(SampleError, match="y has 30 samples, t has 31"):
        vs(t, x, y[:-1], None, Limits())
    with pytest.raises(SampleError, match=r"x\[3\] is not finite"):
        vs(t, np.where(np.arange(t.size) == 3, np.nan, x), y, None, Limits())
    with pytest.raises(SampleError, match=r"t must increase strictly: t\[5\]"):
        vs(np.where(np.arange(t.size) == 5, 0.0, t), x, y, None, Limits())
    with pytest.raises(SampleError, match="one-dimensional"):
        vs(t[None, :], x, y, None, Limits())
    with pytest.raises(ValueError, match="rtol"):
        vs(t, x, y, None, Limits(), rtol=1.5)
    with pytest.raises(TypeError, match="start must be a"):
        vs(t, x, y, None, Limits(), start="rest")
    with pytest.raises(ValueError, match="end speed must be >= 0"):
        vs(t, x, y, None, Limits(), end=(-1.0, 0.0))


def test_verify_samples_is_sized_before_it_allocates(monkeypatch):
    from comfort_planner.io import sizing

    monkeypatch.setattr(sizing, "MAX_SAMPLES", 100)
    t = np.arange(101.0)
    with pytest.raises(SampleError, match="101 samples, more than the maximum 100"):
        cp.verify_samples(t, t, t, None, Limits())


# --------------------------------------------------------------------------- polylines


def _arc(n):
    th = np.linspace(0.0, 1.5 * np.pi, n)
    return np.column_stack([5.0 * np.cos(th), 5.0 * np.sin(th)])


def test_polyline_type_errors_name_the_parameter():
    xy = _arc(50)
    with pytest.raises(TypeError, match="xy must be real numbers, got complex"):
        path_from_polyline(xy + 0j)  # was accepted with a ComplexWarning
    with pytest.raises(TypeError, match=r"xy must be an \(n, 2\) array_like"):
        path_from_polyline("0,0;1,1")
    with pytest.raises(TypeError, match="dtype"):
        path_from_polyline([["a", "b"], ["c", "d"]])
    with pytest.raises(TypeError, match="xy must be"):
        path_from_polyline(None)
    for name in ("smoothing", "rounding_m", "max_deviation_m"):
        with pytest.raises(TypeError, match=f"{name} must be a real number"):
            path_from_polyline(xy, **{name: "0.1"})
        with pytest.raises(TypeError, match=f"{name} must be a real number"):
            path_from_polyline(xy, **{name: True})
    p = path_from_polyline(xy, smoothing=np.float32(0.0), max_deviation_m=np.float64(0.5))
    assert p.length > 0


def test_polyline_maxima_are_checked_before_any_work():
    """1e6 vertices went to a MemoryError at 3.2 GB, max_deviation_m = 1e-12 tried to
    allocate 147 TiB, coordinates of 1e300 ended in "Maximum allowed size exceeded"."""
    big = np.zeros((pl.MAX_POLYLINE_VERTICES + 1, 2))
    t0 = time.process_time()
    with pytest.raises(SizeError, match="more than the maximum 100000"):
        path_from_polyline(big)
    with pytest.raises(SizeError, match="more than the maximum 100000"):
        path_from_polyline(
            shapely.LineString(np.column_stack([np.arange(big.shape[0]), big[:, 1]]))
        )
    assert time.process_time() - t0 < 5.0
    with pytest.raises(PolylineError, match="max_deviation_m must be at least 1e-06 m"):
        path_from_polyline(_arc(50), max_deviation_m=1e-12)
    long = np.array([[0.0, 0.0], [5000.0, 0.0], [5000.0, 5000.0]])
    with pytest.raises(SizeError, match="too fine for a 10000 m polyline"):
        path_from_polyline(long, max_deviation_m=1e-3)
    with pytest.raises(SizeError, match="fit points"):
        path_from_polyline(long, rounding_m=1e-3)
    with pytest.raises(SizeError, match="too large"):
        path_from_polyline(np.array([[0.0, 0.0], [1e300, 1.0], [2e300, 0.0]]))
    with pytest.raises(SizeError, match="too large"):
        path_from_polyline(_arc(20) + 9e6)


def test_polyline_deviation_is_exact_to_half_its_sampling():
    """The n log n deviation (k-d tree on densified lines) against a brute-force
    shapely distance on the same curve: never less, at most max_deviation_m / 16 more."""
    xy = np.array([[0, 0], [4, 0], [4, 3], [8, 3], [8, 0]], dtype=float)
    p = path_from_polyline(xy, max_deviation_m=0.4)
    line = p.to_linestring(ds=0.005)
    poly = shapely.LineString(xy)
    curve = shapely.get_coordinates(line)
    dense = shapely.get_coordinates(shapely.segmentize(poly, 0.005))
    exact = max(
        float(np.max(shapely.distance(shapely.points(curve), poly))),
        float(np.max(shapely.distance(shapely.points(dense), line))),
    )
    assert exact - 2e-3 <= p.deviation_m <= exact + 0.4 / 16 + 2e-3
    assert p.deviation_m <= 0.4


def test_polyline_cost_grows_like_n_log_n():
    """10× the vertices costs about 10× (was 30×: 0.86 → 25.6 s CPU for 1e3 → 1e4)."""

    def cpu(n):
        xy = _arc(n)
        t0 = time.process_time()
        path_from_polyline(xy)
        return time.process_time() - t0

    cpu(200)  # warm up
    small, large = min(cpu(1000) for _ in range(2)), min(cpu(10000) for _ in range(2))
    assert large < 20.0 * max(small, 0.01), (small, large)


def test_verify_of_samples_uses_their_segments_heading_and_rtol(traj):
    smp = traj.sample(0.01)
    res = cp.verify(smp, limits=traj.limits)
    assert {c.name for c in res.checks} >= {"a_w segment 0", "a_w segment 1"}
    import dataclasses

    turned = dataclasses.replace(smp, theta=smp.theta + 0.5)
    assert not cp.verify(turned, limits=traj.limits).get("heading vs travel direction").ok
    peak = res.get("peak speed").value
    slow = Limits(v_max=peak / 1.1)
    assert not cp.verify(smp, limits=slow).get("peak speed").ok
    assert cp.verify(smp, limits=slow, rtol=0.2).get("peak speed").ok
    assert cp.verify(smp).get("peak speed").limit == Limits().v_max  # default limits
    arr = np.column_stack([smp.t, smp.x, smp.y])
    assert not cp.verify(arr, limits=slow).get("peak speed").ok
    assert cp.verify(arr, limits=slow, rtol=0.2).get("peak speed").ok


def test_verify_and_certify_forward_rtol(traj):
    import dataclasses

    from comfort_planner.errors import PlanningError
    from comfort_planner.verification.checks import certify

    peak = cp.verify(traj).get("peak speed").value
    slow = dataclasses.replace(traj, limits=Limits(v_max=peak / 1.1))
    with pytest.raises(PlanningError, match="peak speed"):
        certify(slow)
    assert certify(slow, rtol=0.2).ok
    with pytest.raises(TypeError, match="rtol must be a real number, got str"):
        cp.verify(traj, rtol="0.1")
    with pytest.raises(
        TypeError, match="limits must be a comfort_planner.Limits or None, got dict"
    ):
        cp.verify(traj, limits={})
