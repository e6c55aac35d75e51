"""The marker EKF (issue 5, item 3): Jacobians, prediction, update, gating, association."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import chi2

from smc.controller import SMTTController
from smc.ekf import MarkerEKF, arc_step_input_jacobian, marker_measurement
from smc.ekf_parameters import EKFParameters
from smc.msr import FALSE_MARKER, MagneticRuler, RulerReading, ruler_coordinates
from smc.odometry import Estimator, Odometry, arc_step
from smc.plant import OdometryErrors, PlantParameters
from smc.simulation import simulate
from smc.synthetic import route_reference
from waypoints import Marker

finite = st.floats(-3.0, 3.0, allow_nan=False)
angle = st.floats(-np.pi, np.pi, allow_nan=False)
QUIET = MagneticRuler(miss_rate=0.0, false_rate=0.0)


def _reading(t, lateral, age=0.0, res=0.005, truth=0):
    lat = np.atleast_2d(np.asarray(lateral, dtype=float))
    return RulerReading(
        t=t,
        lateral=lat,
        age=np.full(lat.shape, age),
        age_resolution=res,
        valid=np.isfinite(lat),
        truth=np.full(lat.shape, truth, dtype=int),
    )


@settings(max_examples=60, deadline=None)
@given(x=finite, y=finite, th=angle, mx=finite, my=finite, bds=st.floats(-0.1, 0.0),
       bth=st.floats(-0.1, 0.1), d=st.floats(0.0, 1.0))  # fmt: skip
def test_measurement_jacobian_matches_finite_differences(x, y, th, mx, my, bds, bth, d):
    pose = np.array([[x, y, th]])
    xy = np.array([[mx, my]])
    _, H = marker_measurement(pose, xy, d, bds, bth)
    eps = 1e-6
    for i in range(3):
        dp = np.zeros((1, 3))
        dp[0, i] = eps
        hp, _ = marker_measurement(pose + dp, xy, d, bds, bth)
        hm, _ = marker_measurement(pose - dp, xy, d, bds, bth)
        fd = (hp - hm)[0, 0] / (2 * eps)
        assert H[0, 0, :, i] == pytest.approx(fd, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(th=angle, ds=st.floats(-0.2, 0.2), dth=st.one_of(st.just(0.0), st.floats(-0.5, 0.5)))
def test_input_jacobian_matches_finite_differences(th, ds, dth):
    jac = arc_step_input_jacobian(np.array([th]), np.array([ds]), np.array([dth]))[0]
    eps = 1e-6

    def f(a, b):
        return np.array(arc_step(0.3, -0.2, th, a, b))

    assert jac[:, 0] == pytest.approx((f(ds + eps, dth) - f(ds - eps, dth)) / (2 * eps), abs=1e-6)
    assert jac[:, 1] == pytest.approx((f(ds, dth + eps) - f(ds, dth - eps)) / (2 * eps), abs=1e-6)


def test_measurement_is_the_ruler_frame_and_lateral_ignores_the_offset():
    rng = np.random.default_rng(1)
    pose, xy = rng.normal(size=(5, 3)), rng.normal(size=(4, 2))
    h, _ = marker_measurement(pose, xy, 0.55)
    ell, lam = ruler_coordinates(pose, xy, 0.55)
    assert np.allclose(h[..., 0], ell) and np.allclose(h[..., 1], lam)
    h0, _ = marker_measurement(pose, xy, 0.0)
    assert np.allclose(h0[..., 1], lam) and np.allclose(h0[..., 0] - 0.55, ell)
    # the back step lands on the pose the forward arc started from
    start = np.array([[1.0, 2.0, 0.3]])
    x1, y1, t1 = arc_step(1.0, 2.0, 0.3, 0.04, 0.02)
    hb, _ = marker_measurement(np.array([[x1, y1, t1]]), xy, 0.55, -0.04, -0.02)
    assert np.allclose(hb, marker_measurement(start, xy, 0.55)[0])


def test_gate_is_the_chi_square_quantile():
    assert EKFParameters().gate == pytest.approx(chi2.ppf(0.999, 2)) and 13.8 < EKFParameters().gate
    assert EKFParameters(gate_probability=0.99).gate == pytest.approx(9.2103, abs=1e-3)
    with pytest.raises(ValueError):
        EKFParameters(gate_probability=1.0)
    with pytest.raises(ValueError):
        EKFParameters(initial_std=(0.0, 0.1, 0.1))


def test_prediction_is_odometry_and_covariance_grows():
    plain = EKFParameters(calibrate=False)  # the 3-state filter: prediction = odometry
    ekf, odo = MarkerEKF([Marker("M", 100.0, 100.0)], QUIET, plain), Odometry()
    assert isinstance(ekf, Estimator)
    pose0 = np.array([[0.0, 0.0, 0.2], [1.0, -1.0, -2.0]])
    ekf.reset(pose0)
    odo.reset(pose0)
    traces = [np.trace(ekf.covariance, axis1=1, axis2=2)]
    for k in range(200):
        d_r = np.array([0.05, 0.04]) + 0.01 * np.sin(k / 10.0)
        d_l = np.array([0.045, 0.05])
        ekf.predict(d_r, d_l)
        odo.predict(d_r, d_l)
        traces.append(np.trace(ekf.covariance, axis1=1, axis2=2))
    assert np.allclose(ekf.pose, odo.pose, atol=1e-12)
    assert np.all(np.diff(np.array(traces), axis=0) > 0)
    cov = ekf.covariance
    assert np.allclose(cov, np.swapaxes(cov, 1, 2))
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    # ~10 m driven: position std of centimetres to decimetres, heading std of degrees
    assert 0.01 < np.sqrt(cov[0, 0, 0] + cov[0, 1, 1]) < 0.5
    assert 0.005 < np.sqrt(cov[0, 2, 2]) < 0.1


def _chair_before_marker(err_long=0.06, err_lat=0.04, lateral=0.1):
    """A chair driving +x whose ruler crossed the marker in the last 5 cm step; the
    estimate is off by (err_long, err_lat)."""
    ruler = QUIET
    d = ruler.offset
    marker = Marker("M1", 5.0, lateral)
    uncertain = EKFParameters(initial_std=(0.05, 0.05, 0.01))  # a drifted estimate
    ekf = MarkerEKF([marker, Marker("M2", 12.0, 0.0)], ruler, uncertain)
    true_x = marker.x - d + 0.025  # the ruler is 2.5 cm past the marker now
    ekf.reset(np.array([[true_x - 0.05 + err_long, err_lat, 0.0]]))
    ekf.update(_reading(0.0, [[np.nan]]))  # nothing detected; sets the time base
    ekf.predict(np.array([0.05]), np.array([0.05]))
    return ekf, np.array([true_x, 0.0, 0.0]), marker, ruler


def test_update_with_a_true_detection_corrects_both_axes():
    ekf, truth, marker, ruler = _chair_before_marker()
    p_before = ekf.covariance[0]
    err_before = ekf.pose[0] - truth
    # crossing happened 25 mm = half a step ago: age 0.02 s (+ half the 5 ms resolution)
    ekf.update(_reading(0.05, [[marker.y]], age=0.02))
    log = ekf.log
    err_after = log.pose_after[0] - truth  # the filter's state (pose reports it after fix_hold)
    assert len(log) == 1 and log.accepted[0] and log.marker[0] == 0
    assert abs(err_after[0]) < 0.25 * abs(err_before[0])  # along track (x_e jump)
    assert abs(err_after[1]) < 0.25 * abs(err_before[1])  # lateral
    assert np.trace(ekf.covariance[0][:2, :2]) < 0.2 * np.trace(p_before[:2, :2])
    assert np.allclose(log.pose_before[0], truth + err_before)


def test_false_marker_is_gated_out_and_the_state_does_not_move():
    ekf, _, _, _ = _chair_before_marker()
    # a detection 1.5 m before the next map marker: its ℓ-innovation is ~30 σ
    ekf.predict(np.array([1.5]), np.array([1.5]))
    pose, cov = ekf.pose, ekf.covariance
    ekf.update(_reading(0.10, [[0.05]], truth=FALSE_MARKER))
    log = ekf.log
    assert len(log) == 1 and not log.accepted[0] and log.d2[0] > ekf.params.gate
    assert np.array_equal(ekf.pose, pose) and np.array_equal(ekf.covariance, cov)
    assert log.counts() == {"true_accepted": 0, "true_rejected": 0, "false_accepted": 0,
                            "false_rejected": 1, "wrong_marker": 0, "false_retracted": 0,
                            "true_retracted": 0}  # fmt: skip


def test_one_marker_explains_at_most_one_detection_per_period():
    ekf, _, marker, _ = _chair_before_marker(err_long=0.0, err_lat=0.0)
    ekf.update(_reading(0.05, [[marker.y + 0.12, marker.y]], age=0.02))
    log = ekf.log
    assert len(log) == 2
    # the consistent one (lateral = marker's) first and accepted; the other rejected
    assert log.accepted.tolist() == [True, False]
    assert log.lateral[0] == pytest.approx(marker.y)


def test_no_crossing_no_change_and_simulation_stream_untouched():
    """With no marker near the route and no false markers, the EKF is odometry and the
    ruler's spawned generator leaves the plant's slip draws alone: identical runs."""
    ref = route_reference(((6.0, 0.0), (4.0, np.pi / 2), (4.0, 0.0)))
    plant = PlantParameters(errors=OdometryErrors.typical())
    far = [Marker("far", 500.0, 500.0)]
    a = simulate(ref, SMTTController(), plant=plant, estimator=Odometry(), seed=4)
    ekf = MarkerEKF(far, QUIET)
    b = simulate(ref, SMTTController(), plant=plant, estimator=ekf, seed=4)
    assert np.array_equal(a.x_true, b.x_true) and np.array_equal(a.x_est, b.x_est)
    assert len(ekf.log) == 0 and b.covariance is not None
    assert np.all(np.diff(np.trace(b.covariance[0], axis1=1, axis2=2)) >= 0)


def test_batched_filter_is_consistent_and_deterministic():
    """B = 6 chairs on a 30 m route with markers every 3 m: every true marker is
    accepted, the covariance covers the true error (mean NEES of the order of 3, the
    state dimension, not ≫) and a rerun with the seed is identical."""
    legs = ((8.0, 0.0), (5.0, np.pi / 2), (6.0, 0.0), (5.0, -np.pi / 2), (6.0, 0.0))
    ref = route_reference(legs)
    dist = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(ref.x), np.diff(ref.y)))])
    idx = np.searchsorted(dist, np.arange(1.5, dist[-1], 3.0))
    markers = [Marker(f"M{i}", ref.x[j], ref.y[j]) for i, j in enumerate(idx)]
    plant = PlantParameters(errors=OdometryErrors.typical())

    def run():
        ekf = MarkerEKF(markers, MagneticRuler(miss_rate=0.0))
        r = simulate(ref, SMTTController(), plant=plant, estimator=ekf,
                     init_error=np.zeros((6, 3)), seed=11)  # fmt: skip
        return ekf, r

    ekf, r = run()
    counts = ekf.log.counts()
    assert counts["true_accepted"] == 6 * len(markers) and counts["true_rejected"] == 0
    assert counts["wrong_marker"] == 0
    d = np.stack([r.x_true - r.x_est, r.y_true - r.y_est, r.theta_true - r.theta_est], -1)
    nees = np.einsum("bni,bnij,bnj->bn", d[:, 1:], np.linalg.inv(r.covariance[:, 1:]), d[:, 1:])
    assert 0.3 < nees.mean() < 6.0
    assert np.hypot(d[..., 0], d[..., 1]).max() < 0.2
    ekf2, r2 = run()
    assert np.array_equal(r.x_est, r2.x_est) and len(ekf2.log) == len(ekf.log)


@settings(max_examples=40, deadline=None)
@given(
    th=angle, d_r=st.floats(-0.08, 0.08), d_l=st.floats(-0.08, 0.08),
    g=st.floats(-0.3, 0.3), bias=st.floats(-0.01, 0.01), scale=st.floats(-0.05, 0.05),
)  # fmt: skip
def test_gyro_propagation_jacobian_matches_finite_differences(th, d_r, d_l, g, bias, scale):
    """With a gyro, P⁺ = F P Fᵀ when every noise is off: F against central differences of
    the state map (pose, calibration and the gyro's bias and scale)."""
    from smc.gyro import YawGyro

    silent = YawGyro(noise_density=0.0, bias_walk=0.0)
    params = EKFParameters(wheel_noise=0.0, calibration_walk=0.0)
    ekf = MarkerEKF([Marker("M", 100.0, 100.0)], QUIET, params, gyro=silent)
    ekf.reset(np.zeros((1, 3)))
    n, dt = ekf._n, 0.05
    x0 = np.zeros(n)
    x0[:3] = (0.3, -0.2, th)
    x0[3:6] = (0.01, -0.02, 0.015)
    x0[-2:] = (bias, scale)
    d_r, d_l, g = np.array([d_r]), np.array([d_l]), np.array([g])

    def step(x):
        ekf._x, ekf._P, ekf._Q = x[None].copy(), np.zeros((1, n, n)), np.zeros((1, n, n))
        ekf._propagate(d_r, d_l, g, dt)
        return ekf._x[0].copy()

    h = 1e-6
    f_num = np.stack([(step(x0 + h * e) - step(x0 - h * e)) / (2 * h) for e in np.eye(n)], 1)
    ekf._x, ekf._P, ekf._Q = x0[None].copy(), np.eye(n)[None].copy(), np.zeros((1, n, n))
    ekf._propagate(d_r, d_l, g, dt)
    assert np.allclose(ekf._P[0], f_num @ f_num.T, atol=1e-7)
    # the heading change is the gyro's, corrected: (g − b dt) / (1 + s)
    assert step(x0)[2] == pytest.approx(th + (g[0] - bias * dt) / (1 + scale), abs=1e-12)


class _Scripted:
    """A ruler that reports given readings (step → (lateral, age)) and nothing else."""

    def __init__(self, script):
        self.script, self.k = script, -1
        self.missed = self.out_of_range = np.zeros(1, dtype=int)

    def reset(self, pose0):
        self.k = -1

    def sense(self, t, true_pose, rng):
        self.k += 1
        lateral, age = self.script.get(self.k, (np.nan, 0.0))
        return _reading(t, [[lateral]], age=age, truth=0 if np.isfinite(lateral) else -1)


def _gyro_twin(script, dt=0.05, ds=0.05, steps=60):
    """A gyro-aided filter driven along a gentle S with a marker crossed at the last step
    (the bar 2.5 cm past it); ``script`` gives the ruler's readings per step."""
    from smc.gyro import YawGyro

    L = 0.614
    dth = np.where(np.arange(steps) < 40, 0.006 * np.cos(np.arange(steps) / 4.0), 0.0)
    poses = [np.zeros(3)]
    for d in dth:
        poses.append(np.array(arc_step(*poses[-1], ds, d)))
    x, y, th = poses[-1]
    u, n = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
    lam = 0.1
    mxy = np.array([x, y]) + (QUIET.offset - 0.025) * u + lam * n
    params = EKFParameters(initial_std=(0.1, 0.1, 0.01))
    ekf = MarkerEKF([Marker("M", *mxy)], QUIET, params, gyro=YawGyro(),
                    rng=np.random.default_rng(3))  # fmt: skip
    ekf.sensor = _Scripted(script)
    ekf.reset(poses[0][None])
    held = []
    for k, pose in enumerate(poses):
        if k:
            d = dth[k - 1]
            ekf.predict(np.array([ds + 0.5 * L * d]), np.array([ds - 0.5 * L * d]))
        ekf.observe(k * dt, pose[None], np.random.default_rng(0))
        held.append(ekf.pose[0])
    return ekf, np.array(held), lam


def test_gyro_retraction_and_hold_replay_match_a_filter_without_the_false_fix():
    """A false detection four steps (0.2 m) before the true one is accepted, held (never reported)
    and retracted when the true one comes: the reported poses and the final state equal
    those of a filter that never saw it — the replay re-uses each period's gyro output."""
    last = 60
    clean, held_clean, lam = _gyro_twin({last: (0.1, 0.025 - 0.0025)})
    script = {last - 4: (lam + 0.06, 0.0), last: (lam, 0.025 - 0.0025)}
    fooled, held_fooled, _ = _gyro_twin(script)
    log = fooled.log
    # the true one is applied to the replayed prior; the false one is marked retracted
    assert log.accepted.tolist() == [True, True] and log.retracted.tolist() == [True, False]
    assert np.allclose(held_fooled, held_clean, atol=1e-12)
    assert np.allclose(fooled._x, clean._x, atol=1e-12)
    assert np.allclose(fooled._P, clean._P, atol=1e-15)
    assert clean.log.accepted.tolist() == [True]


def test_gyro_draws_leave_the_ruler_and_the_simulation_streams_alone():
    """Driving the same true poses over markers with false detections, the ruler's
    readings are the same with and without a gyro, and the simulation's generator is not
    advanced by either."""
    from smc.gyro import YawGyro

    ruler = MagneticRuler(false_rate=2.0)
    markers = [Marker(f"M{i}", 1.0 + 1.5 * i, 0.05) for i in range(4)]
    logs = []
    for gyro in (None, YawGyro()):
        ekf = MarkerEKF(markers, ruler, gyro=gyro)
        poses = np.array([[0.05 * k, 0.0, 0.0] for k in range(140)])
        ekf.reset(poses[:1])
        sim = np.random.default_rng(5)
        for k, p in enumerate(poses):
            if k:
                ekf.predict(np.array([0.05]), np.array([0.05]))
            ekf.observe(0.05 * k, p[None], sim)
        assert sim.random() == np.random.default_rng(5).random()
        logs.append(ekf.log)
    plain, aided = logs
    assert len(plain) > 5 and plain.is_false.any()
    for name in ("t", "lateral", "truth"):
        assert np.array_equal(getattr(plain, name), getattr(aided, name))


def test_gyro_noise_and_priors_enter_the_covariance():
    """From P = 0, one period adds N² Δt/(1 + s)² to the heading and σ_w² Δt to the bias
    (wheel noise off); the bias prior is twice the gyro's σ_b unless given."""
    from smc.gyro import YawGyro

    gyro = YawGyro()
    ekf = MarkerEKF([Marker("M", 100.0, 100.0)], QUIET, EKFParameters(wheel_noise=0.0,
                    calibration_walk=0.0), gyro=gyro)  # fmt: skip
    ekf.reset(np.zeros((1, 3)))
    assert ekf._P[0, -2, -2] == pytest.approx((2 * gyro.bias_std) ** 2)
    assert ekf._P[0, -1, -1] == pytest.approx(gyro.scale_std**2)
    given = MarkerEKF([Marker("M", 100.0, 100.0)], QUIET, EKFParameters(gyro_bias_std=1e-3),
                      gyro=gyro)  # fmt: skip
    given.reset(np.zeros((1, 3)))
    assert given._P[0, -2, -2] == pytest.approx(1e-6)
    assert given.summary()["gyro"]["filter_bias_prior_std_rad_s"] == 1e-3
    s, dt = 0.02, 0.05
    ekf._x[0, -1] = s
    ekf._P[:] = 0.0
    ekf._propagate(np.array([0.05]), np.array([0.04]), np.array([0.01]), dt)
    assert ekf._P[0, 2, 2] == pytest.approx(gyro.noise_density**2 * dt / (1 + s) ** 2)
    assert ekf._P[0, -2, -2] == pytest.approx(gyro.bias_walk**2 * dt)


def test_gyro_call_order_and_combinations_are_checked():
    from smc.gyro import YawGyro

    m = [Marker("M", 100.0, 100.0)]
    with pytest.raises(ValueError, match="calibrating"):
        MarkerEKF(m, QUIET, EKFParameters(calibrate=False), gyro=YawGyro())
    ekf = MarkerEKF(m, QUIET, gyro=YawGyro())
    ekf.reset(np.zeros((1, 3)))
    rng = np.random.default_rng(0)
    ekf.observe(0.0, np.zeros((1, 3)), rng)
    ekf.predict(np.array([0.05]), np.array([0.05]))
    with pytest.raises(RuntimeError, match="observe"):
        _ = ekf.pose
    with pytest.raises(RuntimeError, match="observe"):
        ekf.update(_reading(0.05, [[np.nan]]))
    ekf.observe(0.05, np.array([[0.05, 0.0, 0.0]]), rng)
    assert ekf.pose[0, 0] == pytest.approx(0.05)
    with pytest.raises(RuntimeError, match="predict"):
        ekf.observe(0.1, np.array([[0.1, 0.0, 0.0]]), rng)
    late = MarkerEKF(m, QUIET, gyro=YawGyro())
    late.reset(np.zeros((1, 3)))
    late.predict(np.array([0.05]), np.array([0.05]))
    with pytest.raises(RuntimeError, match="before the first predict"):
        late.observe(0.05, np.array([[0.05, 0.0, 0.0]]), rng)


def test_the_gate_accepts_exactly_the_detections_within_the_chi_square_quantile():
    """Detections ever further from the marker, one filter each: accepted exactly while
    d² ≤ χ²₂(0.999) = 13.8, and several lie between the gate and ten times it (a gate
    ×10 would accept them; issue 23 item 4)."""
    gate = EKFParameters().gate
    d2s, accepted = [], []
    for lateral in np.linspace(0.0, 0.5, 26):
        ekf, _, marker, _ = _chair_before_marker(err_long=0.0, err_lat=0.0)
        assert ekf.params.gate == gate
        ekf.update(_reading(0.05, [[marker.y + lateral]], age=0.02))
        d2s.append(float(ekf.log.d2[0]))
        accepted.append(bool(ekf.log.accepted[0]))
    d2s, accepted = np.array(d2s), np.array(accepted)
    assert np.array_equal(accepted, d2s <= gate)
    assert accepted.sum() >= 5 and ((d2s > gate) & (d2s < 10 * gate)).sum() >= 5
    assert np.all(np.diff(d2s) > 0)  # the further, the less likely


def test_the_gate_is_inclusive():
    """Applied only if d² ≤ χ²₂(p): a detection exactly on the gate passes."""
    ekf, _, _, _ = _chair_before_marker()
    gate = ekf.params.gate
    inside = ekf._within_gate(np.array([0.0, gate, np.nextafter(gate, np.inf), np.inf]))
    assert inside.tolist() == [True, True, False, False]
