"""The verifier is itself verified: analytic trajectories just over and just under each limit.

Every trajectory here is written down in closed form (no planner involved) and sampled
at 10 ms, as :func:`comfort_planner.verify` samples a plan. The motion along the path is

    s(t) = A (t/T − sin(2πt/T) / 2π),   0 ≤ t ≤ T,

which starts and ends at rest with zero acceleration; its peaks are v = 2A/T (t = T/2),
|a_t| = 2πA/T² and |da_t/dt| = 4π²A/T³ (t = 0, T/2, T). On a circle of radius R the
lateral acceleration is v²/R, the yaw rate v/R, and the r.m.s. figures are exact
integrals over one period (⟨(1 − cos)^4⟩ = 35/8). Each test scales one figure to 5 %
over or under its bound (the verifier's tolerance is 2 %), so it would fail if a check
were disabled, its tolerance multiplied by 10, or its limit read wrong.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from comfort_planner import Limits, time_parameterize, verify
from comfort_planner.errors import PlanningError
from comfort_planner.paths.smooth import smooth_path_from_poses
from comfort_planner.verification.checks import verify_samples

DT = 0.01
OVER, UNDER = 1.05, 0.95


def _motion(length: float, duration: float, radius: float | None = None, n_seg: int = 2):
    """Samples t, x, y, theta, segment of the closed-form motion (straight or circle)."""
    t = np.arange(0.0, duration + 0.5 * DT, DT)
    t[-1] = duration
    w = 2.0 * math.pi / duration
    s = length * (t / duration - np.sin(w * t) / (2.0 * math.pi))
    if radius is None:
        x, y, theta = s, np.zeros_like(s), np.zeros_like(s)
    else:
        x, y, theta = radius * np.sin(s / radius), radius * (1 - np.cos(s / radius)), s / radius
    segment = np.minimum((s / length * n_seg).astype(int), n_seg - 1)
    return t, x, y, theta, segment


def _peaks(length, duration, radius=None):
    w = 2.0 * math.pi / duration
    tt = np.linspace(0.0, duration, 200001)
    v = length / duration * (1 - np.cos(w * tt))
    a = length / duration * w * np.sin(w * tt)
    out = {
        "v": 2.0 * length / duration,
        "a_t": length * w / duration,
        "jerk_t": length * w * w / duration,
    }
    if radius is not None:
        out["a_n"] = out["v"] ** 2 / radius
        out["jerk_n"] = float(np.max(np.abs(2.0 * v * a / radius)))
    return out


def _limits(**over) -> Limits:
    base = dict(aw_max=100.0, v_max=100.0, a_max=100.0, jerk_max=100.0, k_factor=1.0)
    base.update(over)
    return Limits(**base)


def _check(limits, *args, theta=True):
    t, x, y, th, seg = args
    return verify_samples(
        t, x, y, seg, limits, theta=th if theta else None, segment_names=("AB", "BC")
    )


# A 6 m straight in 10 s: v 1.2 m/s, |a_t| 0.754 m/s², jerk 0.474 m/s³.
STRAIGHT = (6.0, 10.0)


@pytest.mark.parametrize(
    ("check", "limit_name", "key"),
    [
        ("peak speed", "v_max", "v"),
        ("peak |a_t|", "a_max", "a_t"),
        ("peak tangential jerk", "jerk_max", "jerk_t"),
    ],
)
def test_tangential_limits_just_over_fail_and_just_under_pass(check, limit_name, key):
    samples = _motion(*STRAIGHT)
    peak = _peaks(*STRAIGHT)[key]
    over = _check(_limits(**{limit_name: peak / OVER}), *samples)
    under = _check(_limits(**{limit_name: peak / UNDER}), *samples)
    c = over.get(check)
    assert not c.ok and not over.ok
    assert c.value == pytest.approx(peak, rel=5e-3)  # the verifier measures the true peak
    assert check in over.describe()
    assert under.ok, under.describe()
    assert under.get(check).value == pytest.approx(peak, rel=5e-3)


def test_the_failure_names_the_segment_and_time_of_the_peak():
    samples = _motion(*STRAIGHT)
    res = _check(_limits(v_max=_peaks(*STRAIGHT)["v"] / OVER), *samples)
    c = res.get("peak speed")
    # Peak speed at t = T/2, where segment AB ends and BC starts (the sample at T/2 is BC's).
    assert c.time == pytest.approx(5.0, abs=0.02)
    assert c.segment in ("AB", "BC")
    assert "t = 5.00 s" in c.describe() or "t = 4.99 s" in c.describe()
    jerk = _check(_limits(jerk_max=_peaks(*STRAIGHT)["jerk_t"] / OVER), *samples)
    assert jerk.get("peak tangential jerk").segment in ("AB", "BC")


# Three quarters of a circle of radius 3 m (14.1 m) in 20 s: v 1.41 m/s, a_n 0.667 m/s²
# (a_t 0.222), lateral jerk 0.136 m/s³ (tangential 0.070): the lateral figures dominate.
CIRCLE = (4.5 * math.pi, 20.0, 3.0)


@pytest.mark.parametrize(
    ("check", "limit_name", "key"),
    [("peak |a_n|", "a_max", "a_n"), ("peak lateral jerk", "jerk_max", "jerk_n")],
)
def test_lateral_limits_just_over_fail_and_just_under_pass(check, limit_name, key):
    samples = _motion(*CIRCLE)
    pk = _peaks(*CIRCLE)
    peak = pk[key]
    other = {"a_max": 100.0, "jerk_max": 100.0}
    # a_t and jerk_t share a_max/jerk_max: the motion keeps them well below.
    assert pk["a_t" if limit_name == "a_max" else "jerk_t"] < 0.6 * peak
    other[limit_name] = peak / OVER
    over = _check(_limits(**other), *samples)
    assert not over.get(check).ok
    assert over.get(check).value == pytest.approx(peak, rel=1e-2)
    assert over.get(check).segment in ("AB", "BC")
    assert [c.name for c in over.failures()] == [check]  # only the lateral check fails
    other[limit_name] = peak / UNDER
    under = _check(_limits(**other), *samples)
    assert under.ok, under.describe()


def test_wheel_speed_limit_just_over_and_under():
    length, duration, radius = CIRCLE
    samples = _motion(*CIRCLE)
    v = _peaks(*CIRCLE)["v"]
    from comfort_planner.limits import Wheelchair

    base = Wheelchair()
    wheel = v * (1.0 + 0.5 * base.track_m / radius) / base.wheel_radius_m  # outer wheel, rad/s
    for factor, ok in ((OVER, False), (UNDER, True)):
        # Top speed (m/s) so that the wheel limit top/R is wheel/factor.
        chair = Wheelchair(top_speed_mps=wheel / factor * base.wheel_radius_m)
        lim = Limits(aw_max=100, v_max=100, a_max=100, jerk_max=100, vehicle=chair)
        res = _check(lim, *samples)
        c = res.get("peak wheel speed")
        assert c.value == pytest.approx(wheel, rel=5e-3)
        assert c.ok is ok
        assert res.get("peak speed").ok  # only the wheel limit is at stake


def test_a_w_analytic_on_a_circle():
    length, duration, radius = CIRCLE
    w = 2.0 * math.pi / duration
    a_t_ms = (length * w / duration) ** 2 / 2.0
    a_n_ms = 35.0 / 8.0 * (length / duration) ** 4 / radius**2
    for k in (1.0, 1.4):
        exact = k * math.sqrt(a_t_ms + a_n_ms)
        samples = _motion(*CIRCLE, n_seg=1)
        t, x, y, th, seg = samples
        over = verify_samples(t, x, y, seg, _limits(aw_max=exact / OVER, k_factor=k), theta=th)
        under = verify_samples(t, x, y, seg, _limits(aw_max=exact / UNDER, k_factor=k), theta=th)
        c = over.get("a_w segment 0")
        assert c.value == pytest.approx(exact, rel=2e-3)
        assert not c.ok and c.segment == "segment 0"
        assert under.get("a_w segment 0").ok
        assert under.ok, under.describe()


def test_a_w_is_judged_per_segment():
    # Two uneven segments: the first quarter of the length carries most of the
    # acceleration, the rest cruises and brakes. A bound between the two segments' a_w
    # fails exactly that one, and names it (a single whole-trip a_w reported under every
    # name would fail both or neither).
    t, x, y, th, _ = _motion(*STRAIGHT)
    seg = (x > 0.25 * x[-1]).astype(int)
    res = _check(_limits(aw_max=100.0), t, x, y, th, seg)
    a, b = res.get("a_w AB").value, res.get("a_w BC").value
    assert a > 1.1 * b  # the segments really differ
    res = _check(_limits(aw_max=0.5 * (a + b)), t, x, y, th, seg)
    assert not res.get("a_w AB").ok and res.get("a_w BC").ok
    assert "a_w AB" in res.describe() and "a_w BC" not in res.describe()
    assert _check(_limits(aw_max=max(a, b) / UNDER), t, x, y, th, seg).ok


def test_heading_check_catches_a_heading_off_the_direction_of_travel():
    t, x, y, th, seg = _motion(*CIRCLE)
    lim = _limits()
    assert _check(lim, t, x, y, th, seg).get("heading vs travel direction").ok
    assert _check(lim, t, x, y, th + 0.005, seg).get("heading vs travel direction").ok
    bad = _check(lim, t, x, y, th + 0.05, seg)
    assert not bad.get("heading vs travel direction").ok
    # Degrees instead of radians, or driving backwards, are caught too.
    assert not _check(lim, t, x, y, np.degrees(th), seg).ok
    assert not _check(lim, t, x, y, th + math.pi, seg).ok


def test_rest_at_both_ends_is_checked():
    t, x, y, th, seg = _motion(*STRAIGHT)
    # Cut the record in the middle of the motion: the end is not at rest.
    half = t.size // 2
    assert seg[half - 1] == 0  # the half record lies in segment AB only
    res = verify_samples(
        t[:half], x[:half], y[:half], seg[:half], _limits(), theta=th[:half], segment_names=["AB"]
    )
    assert not res.get("speed at end").ok and res.get("speed at start").ok


# --------------------------------------------------------------------------- Trajectory.at


@pytest.fixture(scope="module")
def curved_traj():
    path = smooth_path_from_poses(
        [[0.0, 0.0], [4.0, 0.0], [6.0, 2.0], [6.0, 6.0]], [0, 0, 1.5708, 1.5708]
    )
    return time_parameterize(path, Limits())


def test_trajectory_at_derivatives_match_central_differences(curved_traj):
    """ω̇ = aκ + v²κ' and da_n/dt = 2vaκ + v³κ' against differences of ω = vκ, a_n = v²κ."""
    traj = curved_traj
    rng = np.random.default_rng(3)
    t = rng.uniform(0.5, traj.duration - 0.5, 400)
    h = 1e-5
    mid, lo, hi = traj.at(t), traj.at(t - h), traj.at(t + h)
    omega_dot = (hi.omega - lo.omega) / (2 * h)
    jerk_n = (hi.a_n - lo.a_n) / (2 * h)
    a_t = (hi.v - lo.v) / (2 * h)
    scale_w = np.abs(mid.omega_dot).max()
    scale_j = np.abs(mid.jerk_n).max()
    assert scale_w > 0.05 and scale_j > 0.05  # the test path turns
    np.testing.assert_allclose(mid.omega_dot, omega_dot, atol=1e-4 * scale_w)
    np.testing.assert_allclose(mid.jerk_n, jerk_n, atol=1e-4 * scale_j)
    np.testing.assert_allclose(mid.a_t, a_t, atol=1e-6)
    np.testing.assert_allclose(mid.omega, mid.v * mid.kappa)


def test_certified_plan_agrees_with_samples(curved_traj):
    traj = curved_traj
    assert traj.info["certified"] is True
    assert traj.info["verification"]["ok"] is True
    res = verify(traj)
    assert res.ok
    # a_w from the verifier (sampled x, y, t), not from the planner's own figures.
    worst = max(c.value for c in res.checks if c.name.startswith("a_w "))
    assert 0.9 * traj.limits.aw_max < worst <= traj.limits.aw_max * 1.02


def test_time_parameterize_refuses_what_fails_verification():
    class Reckless:
        """A method that ignores the limits: constant-jerk rush along the path."""

        def parameterize(self, path, limits):
            from comfort_planner.timing.casadi import CasadiTiming

            fast = Limits(aw_max=3.0, v_max=1.9, a_max=3.0, jerk_max=5.0, k_factor=limits.k_factor)
            traj = CasadiTiming().parameterize(path, fast)
            import dataclasses

            return dataclasses.replace(traj, limits=limits, method="reckless")

    path = smooth_path_from_poses([[0.0, 0.0], [8.0, 0.0]], [0.0, 0.0])
    with pytest.raises(PlanningError) as err:
        time_parameterize(path, Limits(), Reckless())
    assert err.value.status == "limits"
    msg = str(err.value)
    assert "reckless" in msg and "peak speed" in msg and "segment AB" in msg
    assert "\n" not in msg
    flagged = time_parameterize(path, Limits(), Reckless(), certify=False)
    assert flagged.info["certified"] is False
    assert not flagged.info["verification"]["ok"]


def test_a_bad_sample_spoils_only_its_own_segment_a_w():
    """Per-segment a_w sums each segment on its own: a NaN or a huge value in one
    segment leaves the others' figures as they were."""
    t = np.linspace(0.0, 9.0, 901)
    x, y = math.pi / 6.0 * t, np.zeros_like(t)  # not on a decimal grid: full resolution
    seg = np.repeat([0, 1, 2], 300)[: t.size].copy()
    seg = np.concatenate([seg, np.full(t.size - seg.size, 2)])
    clean = verify_samples(t, x, y, seg, Limits())
    spiked = x.copy()
    spiked[100] = 1e6  # a finite, absurd position in segment 0
    bad = verify_samples(t, spiked, y, seg, Limits())
    aw = {c.name: c.value for c in clean.checks if c.name.startswith("a_w ")}
    aw_bad = {c.name: c.value for c in bad.checks if c.name.startswith("a_w ")}
    assert not math.isfinite(aw_bad["a_w segment 0"]) or aw_bad["a_w segment 0"] > 1.0
    for name in ("a_w segment 1", "a_w segment 2"):
        assert aw_bad[name] == pytest.approx(aw[name], abs=1e-12)


def test_a_verdict_is_reached_once_per_trajectory(curved_traj, monkeypatch):
    """The planner's certification, time_parameterize and the pipeline share one verdict
    per (immutable) trajectory; other dt/rtol, or another trajectory, are new verdicts."""
    import dataclasses

    import comfort_planner.verification.checks as ver

    calls = []
    real = ver._verify
    monkeypatch.setattr(ver, "_verify", lambda *a: calls.append(a[1:]) or real(*a))
    curved_traj = time_parameterize(curved_traj.path, Limits())  # its own verdict, here
    assert calls  # the certification's
    calls.clear()
    first = verify(curved_traj)
    assert verify(curved_traj) is first and calls == []  # time_parameterize's, adopted
    assert verify(curved_traj, dt=0.02) is not first and calls == [(0.02, 0.02)]
    other = dataclasses.replace(curved_traj, limits=Limits(v_max=0.2))
    assert not verify(other).ok and len(calls) == 2  # a new trajectory, a new verdict
    with pytest.raises(PlanningError) as err:
        ver.certify(other)
    assert err.value.status == "limits" and "peak speed" in str(err.value)
    assert len(calls) == 2


# --------------------------------------------------------------------------- CasADi closed form


def test_casadi_matches_the_closed_form_minimum_time_on_a_straight():
    """Rest-to-rest over D with v, a, j limits (a_w not binding): T = D/v + v/a + a/j.

    Valid when the cruise speed and the peak acceleration are both reached:
    v ≥ a²/j and D ≥ v (v/a + a/j).
    """
    d, v, a, j = 10.0, 1.0, 0.5, 0.5
    assert v >= a * a / j and d >= v * (v / a + a / j)
    exact = d / v + v / a + a / j
    path = smooth_path_from_poses([[0.0, 0.0], [d, 0.0]], [0.0, 0.0])
    traj = time_parameterize(path, Limits(aw_max=50.0, v_max=v, a_max=a, jerk_max=j))
    # Never faster than physics allows (within the 2 % verification tolerance on each
    # bound, the time can be at most ~2 % shorter), and close to optimal.
    assert traj.duration >= exact * 0.98
    assert traj.duration <= exact * 1.01, (traj.duration, exact)
    res = verify(traj)
    assert res.get("peak speed").value == pytest.approx(v, rel=0.02)
    assert res.get("peak |a_t|").value == pytest.approx(a, rel=0.03)
