"""The SM-TT and Kanayama control laws, checked against their defining equations."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smc.controller import (
    KanayamaController,
    KanayamaGains,
    ReachingLaw,
    SMTTController,
    SMTTGains,
    SurfaceKind,
    sat,
    tracking_error,
    wrap_angle,
)
from smc.reference import ReferencePoint

TS = 0.05
# limits out of the way so the law itself is checked
FREE = SMTTGains(accel_limit=1e9, speed_limit=1e9, yaw_rate_limit=1e9)


def _ref(x=0.0, y=0.0, th=0.0, v=1.0, w=0.0, vdot=0.0, wdot=0.0) -> ReferencePoint:
    return ReferencePoint(t=0.0, x=x, y=y, theta=th, v=v, omega=w, v_dot=vdot, omega_dot=wdot)


def _pose(ref: ReferencePoint, xe, ye, the) -> np.ndarray:
    c, s = np.cos(ref.theta), np.sin(ref.theta)
    return np.array([[ref.x + c * xe - s * ye, ref.y + s * xe + c * ye, ref.theta + the]])


def test_tracking_error_matches_eq3_by_hand():
    # desired at (1, 2) heading 90°: the desired x axis is world +y, y axis is world −x
    pose = np.array([[0.0, 3.0, np.pi / 2 + 0.3]])
    xe, ye, the = tracking_error(pose, 1.0, 2.0, np.pi / 2)
    assert xe[0] == pytest.approx(1.0)  # 1 m ahead (world +y)
    assert ye[0] == pytest.approx(1.0)  # 1 m to the left (world −x)
    assert the[0] == pytest.approx(0.3)


def test_wrap_angle_range():
    a = np.array([-3 * np.pi, -np.pi, 0.0, np.pi, 2 * np.pi + 0.1, 7.0])
    w = wrap_angle(a)
    assert np.all(w > -np.pi - 1e-12) and np.all(w <= np.pi + 1e-12)
    assert np.allclose(np.cos(w), np.cos(a)) and np.allclose(np.sin(w), np.sin(a))
    assert w[1] == pytest.approx(np.pi)


def test_sat_is_boundary_layer_sign():
    s = np.array([-1.0, -0.15, -0.075, 0.0, 0.03, 0.15, 2.0])
    assert np.allclose(sat(s, 0.15), [-1, -1, -0.5, 0, 0.2, 1, 1])


def _closed_loop_sdot(ctrl: SMTTController, ref, xe, ye, the, v_r):
    """Commands at a state with ω_r = ω_c and v̇_r = v̇_c (fixed point), and the time
    derivative of (s1, s2) along the exact error dynamics (eq. 4) under them."""
    g = ctrl.gains
    pose = _pose(ref, xe, ye, the)
    w_r = ref.omega
    for _ in range(300):
        ctrl.reset(1, v0=v_r)
        v_c, w_c = ctrl.step(ref, pose, np.array([v_r]), np.array([w_r]))
        if abs(w_c[0] - w_r) < 1e-13:
            break
        w_r = float(w_c[0])
    v_dot = (float(v_c[0]) - v_r) / ctrl.period
    w_c = float(w_c[0])
    s1_0, s2_0 = (float(a[0]) for a in ctrl.last_surfaces)

    def surfaces(state):
        xe_, ye_, th_, vr_, vd_, wd_ = state
        xe_dot = -vd_ + vr_ * np.cos(th_) + wd_ * ye_
        ye_dot = vr_ * np.sin(th_) - wd_ * xe_
        if ctrl.surface is SurfaceKind.PAPER:
            sigma = np.sign(ye)
        elif ctrl.surface is SurfaceKind.CORRECTED_REVERSIBLE:
            sigma = -1.0 if v_r < 0 else 1.0
        else:
            sigma = 1.0
        if ctrl.surface is SurfaceKind.PAPER:
            lat = ye_
        else:  # the bounded lateral term of the corrected surfaces
            lat = g.lateral_scale * np.tanh(ye_ / g.lateral_scale)
        return np.array([xe_dot + g.k1 * xe_, ye_dot + g.k2 * lat + g.k0 * sigma * th_])

    state = np.array([xe, ye, the, v_r, ref.v, ref.omega])
    f = np.array(
        [
            -ref.v + v_r * np.cos(the) + ref.omega * ye,
            v_r * np.sin(the) - ref.omega * xe,
            w_c - ref.omega,
            v_dot,
            ref.v_dot,
            ref.omega_dot,
        ]
    )
    h = 1e-6
    sdot = (surfaces(state + h * f) - surfaces(state - h * f)) / (2 * h)
    s = surfaces(state)
    assert s == pytest.approx([s1_0, s2_0], abs=1e-12)
    return s, sdot


def _law(reaching: ReachingLaw, s, q, p, g: SMTTGains):
    if reaching is ReachingLaw.CONSTANT:
        return -p * sat(s, g.boundary)
    if reaching is ReachingLaw.PROPORTIONAL:
        return -q * s - p * sat(s, g.boundary)
    return -q * np.abs(s) ** g.alpha * sat(s, g.boundary)


states = st.tuples(
    st.floats(-1.0, 1.0),  # xe
    st.floats(-1.0, 1.0).filter(lambda v: abs(v) > 1e-3),  # ye (sgn defined)
    st.floats(-1.0, 1.0),  # θe
    st.floats(0.2, 1.5),  # v_r
    st.floats(0.0, 1.5),  # v_d
    st.floats(-1.0, 1.0),  # ω_d
    st.floats(-1.0, 1.0),  # v̇_d
    st.floats(-1.0, 1.0),  # ω̇_d
    st.floats(-np.pi, np.pi),  # θ_d
)


@settings(max_examples=60, deadline=None)
@given(
    state=states,
    surface=st.sampled_from(list(SurfaceKind)),
    reaching=st.sampled_from(list(ReachingLaw)),
)
def test_eq13_realises_the_reaching_law(state, surface, reaching):
    """ṡ along the error dynamics equals the chosen reaching law (eq. 8/9/10 → eq. 13)."""
    xe, ye, the, v_r, vd, wd, vdd, wdd, thd = state
    ctrl = SMTTController(FREE, surface, reaching, period=TS)
    ref = _ref(x=0.3, y=-0.7, th=thd, v=vd, w=wd, vdot=vdd, wdot=wdd)
    s, sdot = _closed_loop_sdot(ctrl, ref, xe, ye, the, v_r)
    want = np.array(
        [_law(reaching, s[0], FREE.q1, FREE.p1, FREE), _law(reaching, s[1], FREE.q2, FREE.p2, FREE)]
    )
    assert sdot == pytest.approx(want, abs=1e-5, rel=1e-5)


@settings(max_examples=60, deadline=None)
@given(state=states, reaching=st.sampled_from(list(ReachingLaw)))
def test_corrected_law_is_mirror_symmetric(state, reaching):
    """Mirroring the problem about the desired path mirrors the commands."""
    xe, ye, the, v_r, vd, wd, vdd, wdd, _ = state
    w_r = 0.3 * wd - 0.1
    out = []
    for sgn in (1.0, -1.0):
        ctrl = SMTTController(SMTTGains(), SurfaceKind.CORRECTED, reaching, period=TS)
        ctrl.reset(1, v0=v_r)
        ref = _ref(v=vd, w=sgn * wd, vdot=vdd, wdot=sgn * wdd)
        pose = np.array([[xe, sgn * ye, sgn * the]])
        out.append(ctrl.step(ref, pose, np.array([v_r]), np.array([sgn * w_r])))
    (v1, w1), (v2, w2) = out
    assert v2[0] == pytest.approx(v1[0], abs=1e-12)
    assert w2[0] == pytest.approx(-w1[0], abs=1e-12)


def test_printed_law_is_not_mirror_symmetric():
    out = []
    for sgn in (1.0, -1.0):
        ctrl = SMTTController(surface=SurfaceKind.PAPER, period=TS)
        ctrl.reset(1, v0=1.0)
        pose = np.array([[0.0, sgn * 0.3, sgn * 0.1]])
        out.append(ctrl.step(_ref(), pose, np.array([1.0]), np.array([0.0])))
    (v1, w1), (v2, w2) = out
    assert abs(w2[0] + w1[0]) > 0.1  # not mirrored


def test_corrected_sliding_manifold_steers_towards_the_path():
    """On s2 = 0 (xe = 0), θe has the sign opposite to ye for both signs (v_r > 0), the
    printed surface gives the same sign for ye < 0 (steering away)."""
    g = SMTTGains()
    v = 1.0
    for ye in (-0.5, 0.5):
        for sigma, expect_towards in ((1.0, True), (np.sign(ye), ye > 0)):
            # solve v sin θ + k0 σ θ = −k2 ye for θ by bisection-free dense search
            th = np.linspace(-np.pi + 1e-6, np.pi - 1e-6, 200001)
            res = v * np.sin(th) + g.k0 * sigma * th + g.k2 * ye
            the = th[np.argmin(np.abs(res))]
            ye_dot = v * np.sin(the)
            assert (ye * ye_dot < 0) == expect_towards


@settings(max_examples=80, deadline=None)
@given(
    xe=st.floats(-3, 3),
    ye=st.floats(-3, 3),
    the=st.floats(-np.pi, np.pi),
    v_r=st.floats(-2, 2),
    w_r=st.floats(-3, 3),
    v0=st.floats(-2, 2),
    vd=st.floats(0, 1.5),
    surface=st.sampled_from(list(SurfaceKind)),
    reaching=st.sampled_from(list(ReachingLaw)),
)
def test_commands_finite_and_bounded_everywhere(xe, ye, the, v_r, w_r, v0, vd, surface, reaching):
    """Including cos θe = 0, ye = 0 at rest and any sign of v: finite, within limits."""
    g = SMTTGains()
    ctrl = SMTTController(g, surface, reaching, period=TS)
    ctrl.reset(1, v0=float(np.clip(v0, -g.speed_limit, g.speed_limit)))
    v, w = ctrl.step(_ref(v=vd), np.array([[xe, ye, the]]), np.array([v_r]), np.array([w_r]))
    assert np.isfinite(v[0]) and np.isfinite(w[0])
    assert abs(v[0]) <= g.speed_limit + 1e-12
    assert abs(w[0]) <= 2 * g.speed_limit / g.track_m + 1e-12
    if surface is SurfaceKind.CORRECTED:
        assert v[0] >= 0.0


def test_singular_points_are_guarded():
    g = SMTTGains()
    # θe = π/2: cos θe = 0 in the v̇_c denominator
    ctrl = SMTTController(g, SurfaceKind.CORRECTED, period=TS)
    ctrl.reset(1, v0=0.5)
    v, w = ctrl.step(_ref(), np.array([[0.0, 0.2, np.pi / 2]]), np.array([0.5]), np.array([0.0]))
    assert np.isfinite(v[0]) and abs(v[0] - 0.5) <= g.accel_limit * TS + 1e-12
    # printed law at ye = 0 and rest: denominator v cos θe + k0·sgn(0) = 0
    ctrl = SMTTController(g, SurfaceKind.PAPER, period=TS)
    ctrl.reset(1)
    v, w = ctrl.step(_ref(v=0.0), np.array([[-0.5, 0.0, 0.0]]), np.zeros(1), np.zeros(1))
    assert np.isfinite(w[0])


def test_batch_axis_matches_single_runs():
    rng = np.random.default_rng(3)
    poses = rng.uniform(-1, 1, (7, 3))
    v_r, w_r = rng.uniform(0, 1, 7), rng.uniform(-0.5, 0.5, 7)
    ref = _ref(v=0.8, w=0.2, vdot=0.1, wdot=-0.05)
    ctrl = SMTTController(period=TS)
    ctrl.reset(7, v0=v_r)
    vb, wb = ctrl.step(ref, poses, v_r, w_r)
    for i in range(7):
        ctrl.reset(1, v0=v_r[i])
        v1, w1 = ctrl.step(ref, poses[i : i + 1], v_r[i : i + 1], w_r[i : i + 1])
        assert v1[0] == pytest.approx(vb[i], abs=1e-14) and w1[0] == pytest.approx(wb[i], abs=1e-14)


def test_kanayama_formula():
    g = KanayamaGains(kx=0.5, ky=2.0, ktheta=3.0)
    ctrl = KanayamaController(g, period=TS)
    ctrl.reset(1)
    # robot at origin heading 0; reference at (1, 0.5) heading 0.2
    ref = _ref(x=1.0, y=0.5, th=0.2, v=1.0, w=0.1)
    v, w = ctrl.step(ref, np.zeros((1, 3)), np.zeros(1), np.zeros(1))
    assert v[0] == pytest.approx(np.cos(0.2) + 0.5 * 1.0)
    assert w[0] == pytest.approx(0.1 + 1.0 * (2.0 * 0.5 + 3.0 * np.sin(0.2)))


def test_controller_rejects_bad_gains():
    with pytest.raises(ValueError):
        SMTTGains(k0=0.0)
    with pytest.raises(ValueError):
        SMTTGains(alpha=1.5)
    with pytest.raises(ValueError):
        SMTTController(period=0.0)


@settings(max_examples=60, deadline=None)
@given(ye=st.floats(-20.0, 20.0), v=st.floats(0.0, 1.94))
def test_bounded_lateral_term_keeps_the_approach_heading_below_90_degrees(ye, v):
    """On s2 = 0 (xe = 0) of the default surface, v sin θ + k0 θ = −k2 Y tanh(ye/Y):
    |θe| ≤ k2 Y / k0 < π/2 however large ye (the linear term exceeds π/2 beyond 1.26 m),
    and θe opposes ye (the chair steers towards the path)."""
    from scipy.optimize import brentq

    g = SMTTGains()
    rhs = -g.k2 * g.lateral_scale * np.tanh(ye / g.lateral_scale)
    the = brentq(lambda th: v * np.sin(th) + g.k0 * th - rhs, -np.pi, np.pi, xtol=1e-14)
    assert abs(the) <= g.k2 * g.lateral_scale / g.k0 + 1e-12 < np.pi / 2
    assert the * ye <= 0.0


def test_recovery_commands_respect_the_comfort_limits():
    """Far off the path the commands are clipped: |ω_c| ≤ yaw_rate_limit (or |ω_d|),
    |v_c ω_c| ≤ a_max, |v̇_c| ≤ a_max."""
    g = SMTTGains()
    ctrl = SMTTController(g, period=TS)
    for wd in (0.0, 0.3, 1.4):
        ctrl.reset(1, v0=1.2)
        v, w = ctrl.step(
            _ref(v=1.0, w=wd), np.array([[-1.0, 2.0, -1.5]]), np.array([1.2]), np.array([0.0])
        )
        assert abs(w[0]) <= max(min(g.yaw_rate_limit, g.accel_limit / v[0]), wd) + 1e-12
        assert abs(v[0] - 1.2) <= g.accel_limit * TS + 1e-12
