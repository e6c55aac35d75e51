"""The marker EKF with online calibration (issue 11, item 5) — the cases that hold.

With +2 % on the right wheel radius (and with +2 % on both) on path1 with its markers,
the filter estimates the radius errors as augmented states, the estimate converges to
the true difference, and the true-vs-estimate position error stays within 0.15 m. (path2
and slip bursts do not always hold; see the README.)
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smc.controller import SMTTController
from smc.ekf import EKFParameters
from smc.navigation import NavigationMode, with_navigation
from smc.plant import OdometryErrors, PlantParameters
from smc.reference import Reference
from smc.simulation import simulate
from smc.track import TrackOptions, track_batch
from waypoints import bundled, load_markers


@pytest.fixture(scope="module")
def path1():
    import comfort_planner

    traj = comfort_planner.plan(bundled("path1.csv"), comfort_planner.Limits())
    return Reference.from_trajectory(traj, dt=0.01)


def _run(ref, errors, params=None, trials=3):
    opts = with_navigation(
        TrackOptions(plant=PlantParameters.realistic(errors)), NavigationMode.MARKERS,
        load_markers(bundled("path1_markers.csv")), params=params,
    )  # fmt: skip
    return track_batch(ref, opts, trials)


@pytest.mark.parametrize("right, left", [(0.02, 0.0), (0.02, 0.02)])
def test_radius_errors_are_calibrated_online(path1, right, left):
    errors = dataclasses.replace(
        OdometryErrors.typical(), wheel_radius_right=right, wheel_radius_left=left
    )
    runs = _run(path1, errors, EKFParameters(calibrate=True))
    for r in runs:
        assert r.estimation.max_position <= 0.15
    ekf = runs[0].estimator
    cal = ekf.calibration
    # the heading-relevant difference converges to the true one (±0.3 %)
    assert np.all(np.abs((cal[:, 0] - cal[:, 1]) - (right - left)) < 0.003)
    t, hist = ekf.calibration_history
    if right != left:  # the difference starts at 0 and converges
        diff = hist[:, 0, 0] - hist[:, 0, 1]
        assert abs(diff[0] - (right - left)) > 5 * abs(diff[-1] - (right - left))
    else:  # the common scale: +2 % on both wheels is found (±0.3 %)
        assert abs(0.5 * (hist[-1, 0, 0] + hist[-1, 0, 1]) - right) < 0.003
        assert abs(0.5 * (hist[0, 0, 0] + hist[0, 0, 1]) - right) > 0.005


def test_without_calibration_the_filter_is_lost(path1):
    """The 3-state filter (the default) on the same +2 % right radius: metres off."""
    errors = dataclasses.replace(OdometryErrors.typical(), wheel_radius_right=0.02)
    runs = _run(path1, errors, EKFParameters(calibrate=False), trials=1)
    assert runs[0].estimation.max_position > 1.0


def test_slip_bursts_shorten_the_true_travel(path1):
    """A wheel in a burst turns (the encoders count) but travels 5 % less on the ground."""
    base = PlantParameters()
    burst = dataclasses.replace(
        base, errors=OdometryErrors(slip_burst_rate=1e6, slip_burst=0.05)
    )  # always in a burst
    a = simulate(path1, SMTTController(), plant=base, seed=0)
    b = simulate(path1, SMTTController(), plant=burst, seed=0)
    travel = lambda s: np.sum(np.hypot(np.diff(s.x_true[0]), np.diff(s.y_true[0])))  # noqa: E731
    assert travel(b) == pytest.approx(0.95 * travel(a), rel=0.01)
    # the estimate (encoders) does not see it
    est = lambda s: np.sum(np.hypot(np.diff(s.x_est[0]), np.diff(s.y_est[0])))  # noqa: E731
    assert est(b) == pytest.approx(est(a), rel=0.01)
    with pytest.raises(ValueError):
        OdometryErrors(slip_burst=1.0)
