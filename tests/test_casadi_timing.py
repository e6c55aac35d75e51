"""The CasADi planner on the bundled A–L route, checked independently from sampled x, y, t."""

import numpy as np
import pytest

from comfort_planner import Limits, plan, segment_comfort, verify
from comfort_planner.errors import PlanningError
from comfort_planner.paths.smooth import smooth_path
from comfort_planner.timing.casadi import CasadiTiming
from comfort_planner.timing.casadi_nlp import Grid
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


# ----------------------------------------------------------------- structured NLP


def _nlp_functions(path, ds):
    """The legacy and structured solvers of one layout, and a random (x, p, λ) point."""
    from comfort_planner.timing.casadi_grid import _CurvatureSamples, _Envelope
    from comfort_planner.timing.casadi_nlp import _build_solver

    grid = Grid.for_path(path, ds)
    env = _Envelope.from_samples(_CurvatureSamples.build(path, grid.s), grid.s)
    new, layout = _build_solver(grid.counts, env.curved, 3000, 1e-8, "mumps", False)
    old, _ = _build_solver(grid.counts, env.curved, 3000, 1e-8, "mumps", True)
    rng = np.random.default_rng(3)
    x = rng.uniform(0.1, 1.5, layout.nx)
    p = rng.uniform(-1.0, 1.0, layout.np)
    lam = rng.normal(size=layout.ng)
    return old, new, x, p, lam


def test_structured_derivatives_equal_casadi_ad(al_path):
    """The assembled Jacobian and Hessian equal CasADi's AD of the whole expanded NLP."""
    old, new, x, p, lam = _nlp_functions(al_path, 0.5)
    g_old, j_old = old.get_function("nlp_jac_g")(x, p)
    g_new, j_new = new.get_function("nlp_jac_g")(x, p)
    np.testing.assert_allclose(np.asarray(g_new), np.asarray(g_old), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(j_new.full(), j_old.full(), rtol=1e-12, atol=1e-12)
    assert j_new.sparsity() == j_old.sparsity()  # same structural pattern for IPOPT
    h_old = old.get_function("nlp_hess_l")(x, p, 1.0, lam).full()
    h_new = new.get_function("nlp_hess_l")(x, p, 1.0, lam).full()
    np.testing.assert_allclose(np.triu(h_new), np.triu(h_old), rtol=1e-12, atol=1e-12)
    assert np.any(h_new != 0.0)


@pytest.mark.parametrize("seed", [None, 5, 11])
def test_structured_nlp_same_optimum_and_iterations(seed, al_path):
    """Same trip time (1e-6 relative) and IPOPT iterations as the legacy construction."""
    from waypoints.generate import random_route

    path = al_path if seed is None else smooth_path(random_route(6, seed=seed))
    ds = 0.25 if seed is None else 0.5
    new = CasadiTiming(ds=ds).parameterize(path, Limits())
    old = CasadiTiming(ds=ds, _legacy_nlp=True).parameterize(path, Limits())
    assert new.info["nlp"] == "structured" and old.info["nlp"] == "legacy"
    assert new.duration == pytest.approx(old.duration, rel=1e-6)
    assert new.info["iterations"] == old.info["iterations"]
    assert new.info["rounds"] == old.info["rounds"]


# ----------------------------------------------------------------- failures


def test_solver_failure_reports_this_attempts_iterations(al_path):
    # A previous successful solve must not leak its figures into the failure message.
    CasadiTiming().parameterize(al_path, Limits())
    with pytest.raises(PlanningError) as err:
        CasadiTiming(max_iter=7).parameterize(al_path, Limits())
    assert "after 7 iterations" in str(err.value)
    assert "attempt 1" in str(err.value)
    assert err.value.status == "Maximum_Iterations_Exceeded"


def test_unavailable_linear_solver_is_a_clear_error(al_path):
    with pytest.raises(PlanningError) as err:
        CasadiTiming(linear_solver="ma27").parameterize(al_path, Limits())
    assert err.value.status == "linear_solver_unavailable"
    assert "'ma27'" in str(err.value) and "mumps" in str(err.value)
    with pytest.raises(ValueError, match="unknown linear solver"):
        CasadiTiming(linear_solver="nonsense")


def test_a_linear_solver_that_crashes_its_probe_reads_as_unavailable(monkeypatch, al_path):
    """Loading ma97 in CasADi 3.8.2's IPOPT is a segmentation fault: probed in this
    process it took the caller down (exit 139). The probe runs in a child process; a
    crash there is "not available", with the signal in the message."""
    from comfort_planner.timing import casadi as ct

    assert ct._probe_linear_solver("mumps") == (True, "")
    # reaching the next line at all is the point: the in-process probe segfaulted here
    assert ct._linear_solver_available("ma97") in (True, False)
    monkeypatch.setattr(ct, "_PROBED", {})
    monkeypatch.setattr(ct, "_PROBE", "import os; os.abort()")  # a crash, whatever solver
    assert ct._probe_linear_solver("spral") == (False, "loading it crashed IPOPT (signal 6)")
    with pytest.raises(PlanningError, match=r"'spral' is not available .*crashed IPOPT"):
        CasadiTiming(linear_solver="spral").parameterize(al_path, Limits())


def test_a_probe_that_does_not_finish_is_reported_and_asked_again(monkeypatch):
    from comfort_planner.timing import casadi as ct

    monkeypatch.setattr(ct, "_PROBED", {})
    monkeypatch.setattr(ct, "_PROBE", "import time; time.sleep(30)")
    monkeypatch.setattr(ct, "PROBE_TIMEOUT_S", 0.5)
    assert ct._probe_linear_solver("spral") == (False, "its probe did not finish in 0.5 s")
    assert "spral" not in ct._PROBED  # a transient failure is not remembered


def test_the_probe_sees_this_interpreters_packages(monkeypatch, tmp_path):
    """The child gets this sys.path, and not the working directory first (-P): a
    casadi.py in the working directory does not shadow the real one."""
    from comfort_planner.timing import casadi as ct

    (tmp_path / "casadi.py").write_text("raise SystemExit(7)\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(ct, "_PROBED", {})
    assert ct._probe_linear_solver("mumps") == (True, "")


# ----------------------------------------------------------------- κ' spike near a waypoint


class _SpikePath:
    """Two 5 m segments; κ steps from 0 to 0.5 1/m over ~2 mm, 2 mm after the waypoint.

    κ(s) = κ1 (1 + tanh((s − s0)/w)) / 2, so κ' peaks at κ1/(2w) = 125 1/m² — far
    narrower than a grid interval's eight uniform samples (3 cm apart).
    """

    k1, s0, w = 0.5, 5.0023, 0.002
    length = 10.0
    segment_bounds = np.array([0.0, 5.0, 10.0])
    segment_names = ("AB", "BC")

    def __init__(self):
        from scipy.integrate import cumulative_trapezoid

        self._s = np.linspace(0.0, self.length, 200001)
        th = self._theta(self._s)
        self._x = cumulative_trapezoid(np.cos(th), self._s, initial=0.0)
        self._y = cumulative_trapezoid(np.sin(th), self._s, initial=0.0)

    def _theta(self, s):
        u = (s - self.s0) / self.w
        logcosh = np.logaddexp(u, -u) - np.log(2.0)
        u0 = -self.s0 / self.w
        logcosh0 = np.logaddexp(u0, -u0) - np.log(2.0)
        return 0.5 * self.k1 * ((s + self.w * logcosh) - self.w * logcosh0)

    def evaluate(self, s):
        from comfort_planner import PathSample

        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        u = (s - self.s0) / self.w
        kappa = 0.5 * self.k1 * (1.0 + np.tanh(u))
        dkappa = 0.5 * self.k1 / self.w / np.cosh(np.clip(u, -300, 300)) ** 2
        return PathSample(
            s=s,
            x=np.interp(s, self._s, self._x),
            y=np.interp(s, self._s, self._y),
            theta=self._theta(s),
            kappa=kappa,
            dkappa=dkappa,
        )


def test_kappa_spike_between_samples_is_bounded_or_refused():
    """The planner's own check sees a κ' spike narrower than its uniform samples.

    The adaptive samples find the spike, the NLP bounds it: the result keeps the lateral
    jerk everywhere (dense exact samples of the output, every 0.1 mm of arc length near
    the spike) and passes the independent verification (the uniform samples alone
    returned a lateral jerk of 3.0 against 1.0 here).
    """
    path = _SpikePath()
    limits = Limits()
    traj = CasadiTiming().parameterize(path, limits)
    assert verify(traj).ok
    near = np.linspace(path.s0 - 0.02, path.s0 + 0.02, 401)
    smp = traj.at(traj.profile.time_at(near))
    assert np.max(np.abs(smp.jerk_n)) <= limits.jerk_max * 1.01
    # The spike is where the speed is limited: slower there than on the plain arc.
    assert smp.v.min() < (limits.jerk_max / (path.k1 / (2 * path.w))) ** (1 / 3) * 1.05


def test_curvature_samples_refine_only_where_needed(al_path):
    from comfort_planner.timing.casadi_grid import _CurvatureSamples

    grid = Grid.for_path(al_path, 0.25)
    curv = _CurvatureSamples.build(al_path, grid.s)
    n = grid.s.size - 1
    assert curv.s.size < 4 * 9 * n  # adaptive, not uniformly dense
    spike = _SpikePath()
    g2 = Grid.for_path(spike, 0.25)
    c2 = _CurvatureSamples.build(spike, g2.s)
    # The spike's peak κ' is found to within 2 %.
    assert c2.dkappa.max() == pytest.approx(spike.k1 / (2 * spike.w), rel=0.02)


def test_straight_route_has_no_curved_node_rows():
    """All straight: no lateral-jerk kernel at all; old and new NLP still agree."""
    from comfort_planner.paths.smooth import smooth_path_from_poses

    path = smooth_path_from_poses([[0.0, 0.0], [5.0, 0.0], [9.0, 0.0]], [0.0, 0.0, 0.0])
    new = CasadiTiming().parameterize(path, Limits())
    old = CasadiTiming(_legacy_nlp=True).parameterize(path, Limits())
    assert new.duration == pytest.approx(old.duration, rel=1e-9)
    assert new.info["iterations"] == old.info["iterations"]
    assert verify(new).ok


def test_unresolvable_curvature_is_refused_not_sampled_without_end():
    """A κ that oscillates faster than any grid: the adaptive samples are sized first."""
    from comfort_planner.paths.geometry import PathSample

    class Oscillating:
        length, segment_bounds, segment_names = 2.0, np.array([0.0, 2.0]), ("AB",)

        def evaluate(self, q):
            q, w = np.clip(np.asarray(q, dtype=float), 0.0, 2.0), 2e4
            return PathSample(
                s=q,
                x=q,
                y=np.zeros_like(q),
                theta=-0.005 * np.cos(w * q) / w,
                kappa=0.005 * np.sin(w * q),
                dkappa=0.005 * w * np.cos(w * q),
            )

    with pytest.raises(PlanningError) as err:
        CasadiTiming().parameterize(Oscillating(), Limits())
    assert err.value.status == "curvature_unresolved" and "κ'" in str(err.value)


def test_a_plan_does_not_depend_on_what_was_planned_before():
    """Same route, fresh process or after other routes: the same path bits, the same
    grid and the same trip time (the shape memo once shared single segments between
    routes, and a 12 m straight gained a 49th interval from a rounding bit)."""
    import json
    import subprocess
    import sys

    code = (
        "import sys, json, comfort_planner as cp\n"
        "from waypoints import bundled\nfrom waypoints.generate import random_route\n"
        "for s in range(int(sys.argv[1])):\n"
        "    cp.smooth_path(random_route(12, seed=s))\n"
        "t = cp.plan(bundled('AL.csv'))\n"
        "print(json.dumps([t.path.length, t.info['intervals'], t.duration]))"
    )
    runs = [
        json.loads(
            subprocess.run(
                [sys.executable, "-c", code, str(n)], capture_output=True, text=True, check=True
            ).stdout
        )
        for n in (0, 3)
    ]
    assert runs[0] == runs[1]
    assert runs[0][1] == 229  # 48 intervals on the 12 m straight AB, not 49
