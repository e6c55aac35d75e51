"""Latency between sensing and actuation (issue 11, item 2)."""

from __future__ import annotations

import numpy as np
import pytest

from comfort_planner.limits import ROBCHAIR
from smc.controller import SMTTController
from smc.reference import Reference
from smc.simulation import simulate
from smc.track import ControllerKind, TrackOptions, track_trajectory


@pytest.fixture(scope="module")
def path1():
    import comfort_planner
    import waypoints

    traj = comfort_planner.plan(waypoints.bundled("path1.csv"), comfort_planner.Limits())
    return Reference.from_trajectory(traj, dt=0.01)


def test_commands_reach_the_drives_latency_periods_later(path1):
    n_lat = 3
    sim = simulate(path1, SMTTController(), init_error=(-0.5, 0.3, 0.1), latency=n_lat)
    assert sim.latency == n_lat
    assert np.all(sim.wheel_ref_right[:, :n_lat] == 0.0)
    half = 0.5 * ROBCHAIR.track_m
    w_r = (sim.v_c + half * sim.omega_c) / ROBCHAIR.wheel_radius_m
    peak = np.maximum(np.abs(w_r), np.abs((sim.v_c - half * sim.omega_c) / 0.175))
    unscaled = peak[0, :-n_lat] <= ROBCHAIR.wheel_speed_max
    assert unscaled.mean() > 0.9  # the comparison below is not over an empty set
    assert np.allclose(sim.wheel_ref_right[0, n_lat:][unscaled], w_r[0, :-n_lat][unscaled])


@pytest.mark.parametrize("controller", [ControllerKind.SMTT, ControllerKind.KANAYAMA])
def test_both_controllers_hold_a_margin_over_the_default_latency(path1, controller):
    """The default is 1 period; both laws still hold their thresholds with 2."""
    assert TrackOptions().latency == 1
    for init in ((0.0, 0.0, 0.0), (-1.0, -1.0, 0.0)):
        for latency in (1, 2):
            r = track_trajectory(path1, TrackOptions(controller=controller, init_error=init,
                                                     latency=latency))  # fmt: skip
            assert r.verdict().ok, (controller, init, latency, r.verdict().reasons)


def test_too_much_latency_is_caught(path1):
    """Kanayama at 4 periods (200 ms) oscillates: the verdict fails (the test can fail)."""
    r = track_trajectory(path1, TrackOptions(controller=ControllerKind.KANAYAMA, latency=4))
    v = r.verdict()
    assert not v.ok and any("a_w" in why for why in v.reasons)


def test_latency_validation():
    with pytest.raises(ValueError):
        TrackOptions(latency=-1)
    with pytest.raises(ValueError):
        TrackOptions(latency=1.5)
