"""Reach of the default SM-TT law (issue 11, item 1).

From every start of the grid xe, ye ∈ {−2, −1, 0, 1, 2} m × θe ∈ {±1.5, ±0.75, 0} rad
the chair settles (‖(xe, ye)‖ < 5 cm from then on) within 15 s, on the A–L plan and on a
trajectory timed by another planner (ruckig on a ``path_from_polyline`` path); the
recovery keeps the wheel limits, the comfort yaw-rate limit and |v̇_c|, |v_c ω_c| ≤ a_max;
mirrored starts on a mirrored reference give mirrored runs. Each case is one vectorised
batch of 125 runs.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from smc.controller import SMTTController, SMTTGains, SurfaceKind
from smc.metrics import settle_times
from smc.plant import OdometryErrors, PlantParameters
from smc.reference import Reference
from smc.simulation import simulate

REACH_GRID = np.array(
    list(itertools.product([-2.0, -1.0, 0.0, 1.0, 2.0], [-2.0, -1.0, 0.0, 1.0, 2.0],
                           [-1.5, -0.75, 0.0, 0.75, 1.5]))
)  # fmt: skip
REACH_TIME_S = 15.0


@pytest.fixture(scope="module")
def al_reference():
    import comfort_planner
    import waypoints

    traj = comfort_planner.plan(waypoints.bundled("AL.csv"), comfort_planner.Limits())
    return Reference.from_trajectory(traj, dt=0.01)


@pytest.fixture(scope="module")
def ruckig_reference():
    """A right-left zig-zag from another path builder, timed by the ruckig baseline."""
    import comfort_planner as cp

    path = cp.path_from_polyline([(0, 0), (5, 0), (5, -4), (10, -4)], rounding_m=0.5)
    traj = cp.time_parameterize(path, cp.Limits(), cp.get_method("ruckig"))
    return Reference.from_trajectory(traj, dt=0.01)


def _reach(reference: Reference):
    plant = PlantParameters(errors=OdometryErrors.typical())
    ctrl = SMTTController()
    sim = simulate(reference, ctrl, plant=plant, init_error=REACH_GRID, seed=1)
    return sim, settle_times(sim)


def _check_reach(sim, st, gains: SMTTGains) -> None:
    failed = REACH_GRID[~(st <= REACH_TIME_S)]
    assert failed.size == 0, f"{len(failed)} starts do not settle within 15 s: {failed[:5]}"
    # once settled the error stays small (by definition of settle_times) and ends small
    assert np.max(np.hypot(sim.xe[:, -1], sim.ye[:, -1])) < 0.05
    # the commands during recovery respect the comfort and wheel limits
    recovering = (sim.t - sim.t[0])[None, :] < st[:, None]
    w_max = np.maximum(gains.yaw_rate_limit, np.abs(sim.omega_d))
    assert np.all(np.abs(sim.omega_c) <= w_max + 1e-9)
    v_dot = np.diff(sim.v_c, axis=1) / sim.period
    assert np.max(np.abs(v_dot)) <= gains.accel_limit + 1e-9
    assert np.max(np.abs(sim.v_c * sim.omega_c)[recovering]) <= gains.accel_limit + 1e-9
    wheel = max(np.max(np.abs(sim.wheel_ref_right)), np.max(np.abs(sim.wheel_ref_left)))
    assert wheel <= gains.speed_limit / 0.175 + 1e-9
    # and the chair itself (PI loops, 50 ms steps of v_c) stays close to them
    assert np.max(np.abs(sim.omega_fast)) <= 1.1 * gains.yaw_rate_limit


def test_whole_grid_settles_on_AL(al_reference):
    sim, st = _reach(al_reference)
    _check_reach(sim, st, SMTTGains())


def test_whole_grid_settles_on_a_ruckig_timing(ruckig_reference):
    sim, st = _reach(ruckig_reference)
    _check_reach(sim, st, SMTTGains())


def test_unbounded_lateral_term_has_the_false_rest_point(al_reference):
    """The linear k2·ye (lateral_scale = ∞) fails from |ye| = 2 m heading away (14 of the
    125 starts with the comfort limits, 26 without): the grid test can fail."""
    gains = SMTTGains(lateral_scale=np.inf)
    init = np.array([[-2.0, 2.0, -1.5], [0.0, -2.0, 1.5], [0.0, 2.0, -1.5]])
    sim = simulate(al_reference, SMTTController(gains), init_error=init, seed=1)
    assert np.all(np.isnan(settle_times(sim)))


def test_comfort_yaw_rate_limit_is_configurable(al_reference):
    gains = SMTTGains(yaw_rate_limit=0.5)
    sim = simulate(al_reference, SMTTController(gains), init_error=[[-1.0, -1.0, 0.0]], seed=1)
    assert np.all(np.abs(sim.omega_c) <= np.maximum(0.5, np.abs(sim.omega_d)) + 1e-9)
    assert np.max(np.abs(sim.omega_c[0, :40])) == pytest.approx(0.5)  # it binds


def _mirrored(ref: Reference) -> Reference:
    return Reference(
        t=ref.t, x=ref.x, y=-ref.y, theta=-ref.theta, v=ref.v, omega=-ref.omega,
        v_dot=ref.v_dot, omega_dot=-ref.omega_dot,
    )  # fmt: skip


def test_mirror_symmetry_over_the_grid(ruckig_reference):
    """Start (xe, ye, θe) on a reference and (xe, −ye, −θe) on its mirror image: the
    chairs' paths are mirror images (ideal chair; only the encoder phases differ)."""
    init = REACH_GRID[REACH_GRID[:, 1] != 0.0]
    mirror = init * np.array([1.0, -1.0, -1.0])
    a = simulate(ruckig_reference, SMTTController(), init_error=init, seed=2)
    b = simulate(_mirrored(ruckig_reference), SMTTController(), init_error=mirror, seed=2)
    assert np.max(np.abs(a.x_true - b.x_true)) < 5e-3
    assert np.max(np.abs(a.y_true + b.y_true)) < 5e-3
    assert np.max(np.abs(a.theta_true + b.theta_true)) < 5e-3
    sa, sb = settle_times(a), settle_times(b)
    assert np.all(np.abs(sa - sb) <= 0.1)


def test_printed_law_is_still_available():
    assert SMTTController(surface=SurfaceKind.PAPER).name == "smtt-paper"
    assert SMTTController().name == "smtt"
