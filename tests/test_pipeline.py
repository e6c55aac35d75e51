"""The library pipeline: one case in, a typed verdict out (what plan and campaign run)."""

import json

import numpy as np
import pytest
from shapely.geometry import box

from comfort_planner import Case, Limits, RouteText, Status, TimingOptions, run_case
from comfort_planner.app.certification import ClosedLoopCertification
from comfort_planner.app.pipeline import worst_status
from comfort_planner.cli.plan import main
from comfort_planner.errors import EXIT_COLLISION, EXIT_INPUT, EXIT_LIMITS, EXIT_OK, EXIT_PLANNER
from comfort_planner.timing.toppra import ToppraTiming
from comfort_planner.timing.tuning import RatioSearch, TuningStrategy
from comfort_planner.verification.checks import recompute, verify_samples
from comfort_planner.verification.obstacles import Obstacles

ROUTE = "name,x,y,theta\nA,0,0,0\nB,4,0,0\nC,6,2,1.5707963267948966\n"
#: Closed-loop certification (issue 21): an open-loop plan rides the a_w bound, and the
#: chair's closed loop adds 0.3–2 % on some segment, which the per-segment verdict fails;
#: the cases below that must pass are certified first (two validation runs: ≈ 0.9 s).
CERTIFY = ClosedLoopCertification(validation_runs=2)
FAST = {"strategy": TuningStrategy.PER_SEGMENT, "lateral_ratio": RatioSearch(fixed=2.5)}


@pytest.fixture(scope="module")
def route_file(tmp_path_factory):
    f = tmp_path_factory.mktemp("routes") / "r3.csv"
    f.write_text(ROUTE)
    return f


def test_status_exit_codes_follow_the_contract():
    codes = {s: s.exit_code for s in Status}
    assert codes == {
        Status.OK: EXIT_OK,
        Status.BAD_INPUT: EXIT_INPUT,
        Status.PLANNER_FAILED: EXIT_PLANNER,
        Status.COLLISION: EXIT_COLLISION,
        Status.LIMITS_VIOLATED: EXIT_LIMITS,
        Status.TRACKING_FAILED: EXIT_LIMITS,
        Status.WORKER_LOST: EXIT_PLANNER,
    }
    assert (EXIT_OK, EXIT_INPUT, EXIT_PLANNER, EXIT_COLLISION, EXIT_LIMITS) == (0, 2, 3, 4, 5)
    assert worst_status([]) is Status.OK
    assert worst_status([Status.OK, Status.TRACKING_FAILED]) is Status.TRACKING_FAILED
    assert worst_status([Status.LIMITS_VIOLATED, Status.BAD_INPUT]) is Status.BAD_INPUT


def test_ok_case_holds_its_limits_from_the_samples(route_file):
    limits = Limits(aw_max=0.25)
    result = run_case(Case(route_file, "casadi", limits))
    assert result.status is Status.OK and result.ok and result.error == ""
    traj = result.trajectory
    smp = traj.sample(0.01)
    # Independent: recomputed from t, x, y only.
    assert verify_samples(smp.t, smp.x, smp.y, smp.segment, limits, theta=smp.theta).ok
    kin = recompute(smp.t, smp.x, smp.y)
    assert np.max(kin.v) <= limits.v_max * 1.001
    assert result.report["status"] == "ok"
    assert result.report["duration_s"] == pytest.approx(float(smp.t[-1]), abs=1e-9)
    assert result.report["limits"]["aw_max"] == 0.25
    assert result.route.names == ("A", "B", "C")


def test_same_route_content_reuses_the_path(route_file):
    a = run_case(Case(route_file, "casadi", Limits(aw_max=0.3)))
    b = run_case(Case(RouteText(ROUTE, str(route_file)), "casadi", Limits(aw_max=0.2)))
    assert a.ok and b.ok
    assert a.trajectory.path is b.trajectory.path
    # A tighter comfort bound gives a slower trip.
    assert b.trajectory.duration > a.trajectory.duration


def test_violating_baseline_is_limits_violated_with_reason(route_file):
    result = run_case(Case(route_file, ToppraTiming(max_grid_step=0.2, **FAST), Limits()))
    assert result.status is Status.LIMITS_VIOLATED and result.status.exit_code == 5
    assert "limits violated" in result.error and "peak tangential jerk" in result.error
    assert "\n" not in result.error and str(route_file) in result.error
    # The verdict is real: the jerk recomputed from the samples exceeds the bound.
    smp = result.trajectory.sample(0.01)
    kin = recompute(smp.t, smp.x, smp.y)
    assert np.nanmax(np.abs(kin.jerk_t)) > 2 * Limits().jerk_max
    assert result.report["status"] == "limits_violated"
    assert not result.report["verification"]["ok"]


@pytest.mark.parametrize(
    "route, needle",
    [
        (RouteText("name,x,y\nA,0,0\nB,1,0\n", "bad.csv"), "theta"),
        ("/nonexistent/route.csv", "route.csv"),
        (RouteText("name,x,y,theta\nA,0,0,0\nB,5,0,3.141592653589793\n", "cusp.csv"), "AB"),
    ],
)
def test_bad_route_is_bad_input_one_line(route, needle):
    result = run_case(Case(route))
    assert result.status is Status.BAD_INPUT and result.trajectory is None
    assert needle in result.error and "\n" not in result.error


def test_unknown_method_is_bad_input(route_file):
    result = run_case(Case(route_file, "nope"))
    assert result.status is Status.BAD_INPUT and "nope" in result.error


def test_planner_failure(route_file):
    result = run_case(Case(route_file, timing=TimingOptions(max_iter=2)))
    assert result.status is Status.PLANNER_FAILED and result.status.exit_code == 3
    assert "IPOPT" in result.error and result.trajectory is None


def test_collision_stops_before_tracking(route_file):
    from smc.track import TrackOptions

    pillar = Obstacles((box(1.8, -0.3, 2.2, 0.3),), ("pillar",))
    result = run_case(Case(route_file, obstacles=pillar, track=TrackOptions()))
    assert result.status is Status.COLLISION and result.status.exit_code == 4
    assert "pillar" in result.error and "segment AB" in result.error
    assert result.tracking is None and result.clearance.first_collision is not None
    clear = Obstacles((box(1.0, 1.0, 2.0, 1.5),), ("far",))
    ok = run_case(Case(route_file, obstacles=clear))
    assert ok.ok and ok.report["obstacles"]["collides"] is False
    assert ok.clearance.segments[0].min_clearance_m > 0.3


def test_tracking_settles_or_fails(route_file):
    from smc.track import TrackOptions

    start = TrackOptions(init_error=(-0.5, -0.5, 0.0))
    open_loop = run_case(Case(route_file, track=start))
    assert open_loop.status is Status.TRACKING_FAILED
    assert "tracked a_w of segment" in open_loop.error
    ok = run_case(Case(route_file, track=start, certify=CERTIFY))
    assert ok.ok and 0.0 < ok.settle_time_s < ok.trajectory.duration + 1e-9
    assert ok.trajectory.duration > open_loop.trajectory.duration  # the price of it
    assert ok.report["track"]["settle_time_s"] == ok.settle_time_s
    strict = TrackOptions(init_error=(-0.5, -0.5, 0.0), settle_threshold=1e-6)
    bad = run_case(Case(route_file, track=strict, trials=2))
    assert bad.status is Status.TRACKING_FAILED and bad.status.exit_code == 5
    assert "never settle" in bad.error and "trial 1" in bad.error and "trial 2" in bad.error
    assert len(bad.tracking.results) == 2 and bad.settle_time_s is None


def test_case_validates_its_options():
    with pytest.raises(ValueError, match="ds"):
        TimingOptions(ds=0.0)
    with pytest.raises(ValueError, match="trials"):
        Case("r.csv", trials=0)
    with pytest.raises(ValueError, match="dt"):
        Case("r.csv", dt=2.0)


def test_plan_exits_5_on_a_violating_baseline_and_writes_the_verdict(route_file, tmp_path, capsys):
    rep = tmp_path / "r.json"
    code = main([str(route_file), "--method", "toppra", "--report", str(rep)])
    out, err = capsys.readouterr()
    assert code == 5
    assert "limits VIOLATED" in out
    assert len(err.strip().splitlines()) == 1 and "peak tangential jerk" in err
    report = json.loads(rep.read_text())
    assert report["status"] == "limits_violated" and not report["verification"]["ok"]


def test_driven_footprint_is_judged_not_only_the_plan(route_file):
    """Boxes on both sides of the start clear the planned footprint (half-width 0.34 m)
    but not a chair that starts 0.8 m off the path: the true pose it drove is swept."""
    from smc.track import TrackOptions

    walls = Obstacles((box(-0.6, 0.55, 0.6, 1.2), box(-0.6, -1.2, 0.6, -0.55)), ("left", "right"))
    planned = run_case(Case(route_file, obstacles=walls))
    assert planned.ok and planned.clearance.first_collision is None
    assert planned.clearance.min_clearance_m > 0.1
    on_path = run_case(Case(route_file, obstacles=walls, track=TrackOptions(), certify=CERTIFY))
    assert on_path.ok, on_path.error
    assert on_path.driven_clearance and on_path.driven_clearance[0].first_collision is None
    assert on_path.report["obstacles"]["driven"][0]["collides"] is False
    off = run_case(Case(route_file, obstacles=walls, track=TrackOptions(init_error=(0, 0.8, 0))))
    assert off.status is Status.COLLISION and off.status.exit_code == EXIT_COLLISION
    assert "driven (true pose" in off.error
    assert off.clearance.first_collision is None  # the plan itself was clear
    assert off.driven_clearance[0].first_collision is not None


def test_driven_footprint_with_trials_and_the_plan_limits_judge_tracking(route_file):
    """Every trial's driven pose is swept; the tracked a_w is judged by the case's limits."""
    from smc.track import TrackOptions
    from smc.verdict import TrackThresholds

    walls = Obstacles((box(-0.6, 0.55, 0.6, 1.2), box(-0.6, -1.2, 0.6, -0.55)), ("l", "r"))
    # The driven footprints are judged against the walls here, not against a doorway
    # (one trial drifts 0.08 m sideways over these 7 m, beyond the default 0.0675 m).
    chair = TrackOptions(thresholds=TrackThresholds(true_clearance_m=None))
    three = run_case(Case(route_file, obstacles=walls, track=chair, trials=3, certify=CERTIFY))
    assert three.ok, three.error
    assert len(three.driven_clearance) == 3
    assert all(d.first_collision is None for d in three.driven_clearance)
    # A plan under a_w 0.2 with k = 1: the tracker is judged against 0.2 with k = 1, not
    # the TrackOptions defaults (0.31, 1.4).
    lim = Limits(aw_max=0.2, k_factor=1.0)
    res = run_case(Case(route_file, limits=lim, track=TrackOptions()))
    verdict = res.report["track"]["verdict"]
    assert verdict["thresholds"]["aw_max"] == 0.2
    assert res.tracking.options.k_factor == 1.0
