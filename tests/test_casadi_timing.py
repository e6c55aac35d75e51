"""The CasADi planner on the bundled A–L route, checked independently from sampled x, y, t."""

import numpy as np
import pytest

from comfort_planner import Limits, PlanningError, plan, segment_comfort, verify
from comfort_planner.casadi_timing import CasadiTiming, Grid
from comfort_planner.path import smooth_path
from waypoints import bundled, load_route


@pytest.fixture(scope="module")
def al_path():
    return smooth_path(load_route(bundled("AL.csv")))


@pytest.fixture(scope="module")
def al_traj(al_path):
    return CasadiTiming().parameterize(al_path, Limits())


def test_every_limit_holds_from_samples(al_traj):
    result = verify(al_traj, dt=0.01)
    assert result.ok, result.failures()
    # The comfort bound is active: at least one segment is at the bound (minimum time).
    worst = max(c.value for c in result.checks if c.name.startswith("a_w "))
    assert 0.29 < worst <= 0.31 * 1.02


def test_exact_segment_aw_within_bound(al_traj):
    segs = segment_comfort(al_traj)
    assert len(segs) == 11
    assert max(s.a_w for s in segs) <= 0.31
    assert [s.name for s in segs][:2] == ["AB", "BC"]
    assert sum(s.duration_s for s in segs) == pytest.approx(al_traj.duration, rel=1e-9)


def test_grid_convergence(al_path):
    """Trip time at the default grid and at 4x the grid differ by < 0.5 %."""
    t1 = CasadiTiming(ds=0.25).parameterize(al_path, Limits()).duration
    t4 = CasadiTiming(ds=0.0625).parameterize(al_path, Limits()).duration
    assert abs(t1 - t4) / t4 < 0.005


def test_tighter_comfort_bound_is_slower(al_path):
    fast = CasadiTiming().parameterize(al_path, Limits(aw_max=0.4)).duration
    slow = CasadiTiming().parameterize(al_path, Limits(aw_max=0.2)).duration
    assert slow > fast * 1.1


def test_starts_and_stops_at_rest(al_traj):
    e = al_traj.at(np.array([0.0, al_traj.duration]))
    assert np.allclose(e.v, 0.0, atol=1e-6)
    assert np.allclose(e.a_t, 0.0, atol=1e-6)
    assert np.allclose(e.s, [0.0, al_traj.length], atol=1e-6)


def test_grid_has_every_waypoint_as_node(al_path):
    g = Grid.for_path(al_path, 0.25)
    assert np.isin(np.round(al_path.segment_bounds, 12), np.round(g.s, 12)).all()
    assert sum(g.counts) == g.s.size - 1


def test_solver_failure_raises_planning_error(al_path):
    # Five IPOPT iterations cannot converge from the heuristic start: status is reported.
    with pytest.raises(PlanningError) as err:
        CasadiTiming(max_iter=5).parameterize(al_path, Limits())
    assert err.value.status != "Solve_Succeeded"


def test_plan_accepts_a_csv_path():
    traj = plan(bundled("AL.csv"))
    assert traj.method == "casadi" and traj.duration > 0
