"""Trials that vary like real ones (issue 24 item 3): what :class:`smc.variation.TrialVariation`
draws per trial, that a run without it keeps its random streams, and that three trials
with the plausible variation differ by the documented spread (docs/sphinx/paper.md)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import comfort_planner
from smc.navigation import NavigationMode, run_trials, with_navigation
from smc.plant import PlantParameters, WheelchairPlant
from smc.reference import Reference
from smc.track import TrackOptions, track_batch
from smc.variation import CastorModel, TrialVariation, castor_forces
from waypoints import bundled, load_markers


@pytest.fixture(scope="module")
def path1():
    traj = comfort_planner.plan(bundled("path1.csv"))
    return Reference.from_trajectory(traj, dt=0.01), load_markers(bundled("path1_markers.csv"))


def test_validation_and_activity():
    with pytest.raises(ValueError, match="radius_std must be >= 0"):
        TrialVariation(radius_std=-0.1)
    with pytest.raises(ValueError, match="beyond plausible bounds"):
        TrialVariation(radius_std=0.2)
    with pytest.raises(ValueError, match="trail must be a positive number"):
        CastorModel(trail=0.0)
    assert not TrialVariation().active and TrialVariation.plausible().active
    assert dataclasses.replace(TrialVariation(), command_jitter=0.005).active


def test_the_start_placement_moves_the_true_pose_only():
    var = TrialVariation(start_position_std=0.02, start_heading_std=math.radians(1.0))
    plant = dataclasses.replace(PlantParameters(), variation=var)
    b = 4000
    dev = WheelchairPlant(plant, b, np.random.default_rng(5))
    pose0 = np.tile([1.0, 2.0, 0.5], (b, 1))
    dev.reset(pose0)
    d = dev.pose - pose0
    # placement in the chair's frame, per axis σ = 2 cm; heading 1° (±5 % for 4000 draws)
    c, s = math.cos(0.5), math.sin(0.5)
    along, across = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    assert np.std(along) == pytest.approx(0.02, rel=0.05)
    assert np.std(across) == pytest.approx(0.02, rel=0.05)
    assert np.std(d[:, 2]) == pytest.approx(math.radians(1.0), rel=0.05)
    assert abs(np.mean(along)) < 4 * 0.02 / math.sqrt(b)


def test_no_variation_keeps_the_random_streams(path1):
    ref, markers = path1
    base = with_navigation(TrackOptions(plant=PlantParameters.realistic()),
                           NavigationMode.MARKERS, markers)  # fmt: skip
    inactive = dataclasses.replace(
        base, plant=dataclasses.replace(base.plant, variation=TrialVariation())
    )
    a, b = track_batch(ref, base, 2), track_batch(ref, inactive, 2)
    for ra, rb in zip(a, b, strict=True):
        np.testing.assert_array_equal(ra.simulation.x_true, rb.simulation.x_true)
        np.testing.assert_array_equal(ra.simulation.xe, rb.simulation.xe)


def test_a_trailing_castor_aligns_with_its_motion():
    c = CastorModel()
    psi = np.array([[2.5, -2.0]])  # left pointing backwards, the chair drives forward
    v, w = np.array([1.0]), np.array([0.0])
    for _ in range(40):  # 2 s at 1 m/s: 40 trails of travel
        psi, q = castor_forces(c, psi, v, w, 0.05, 100.0, 0.17, 0.6)
    assert np.allclose(np.remainder(psi + math.pi, 2 * math.pi) - math.pi, 0.0, atol=1e-6)
    # aligned and rolling forward: its rolling resistance brakes both wheels equally
    n = c.load * 100.0 * 9.81
    assert q[0, 0] == pytest.approx(-c.rolling * n * 0.17, rel=1e-6)
    assert q[0, 0] == pytest.approx(q[0, 1])


#: Documented spread (docs/sphinx/paper.md, Table 3): with the plausible variation three
#: trials of path1 with markers differ in Max ye by at least this, m (measured 0.05–0.12).
MARKERS_MAX_YE_SPREAD_M = 0.04


def test_three_trials_differ_by_the_documented_spread(path1):
    ref, markers = path1

    def spread(variation):
        plant = dataclasses.replace(PlantParameters.realistic(), variation=variation)
        opts = with_navigation(TrackOptions(plant=plant), NavigationMode.MARKERS, markers)
        rows = run_trials(ref, opts, trials=3, seed=0).rows()
        return {c: max(r[c] for r in rows) - min(r[c] for r in rows)
                for c in ("max_ye", "rms_ye", "max_xe")}  # fmt: skip

    varied, today = spread(TrialVariation.plausible()), spread(None)
    assert varied["max_ye"] >= MARKERS_MAX_YE_SPREAD_M
    assert today["max_ye"] < MARKERS_MAX_YE_SPREAD_M  # the variation makes the difference
