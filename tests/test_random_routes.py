"""Hypothesis: random routes and limits; every plan passes the independent verification."""

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from comfort_planner import Limits, plan, segment_comfort, verify
from waypoints.generate import random_route


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(2, 9),
    seed=st.integers(0, 10_000),
    aw_max=st.floats(0.15, 0.6),
    v_max=st.floats(0.6, 1.9),
    jerk_max=st.floats(0.4, 2.0),
)
def test_random_route_meets_every_limit(n, seed, aw_max, v_max, jerk_max):
    limits = Limits(aw_max=aw_max, v_max=v_max, jerk_max=jerk_max)
    traj = plan(random_route(n, seed), limits)
    result = verify(traj, dt=0.01)
    assert result.ok, result.failures()
    assert max(s.a_w for s in segment_comfort(traj)) <= aw_max
    # Minimum time: some limit is active somewhere (else the chair could go faster):
    # a segment at the comfort bound, or a jerk or speed bound reached.
    aw_use = max(s.a_w for s in segment_comfort(traj)) / aw_max
    jerk_use = max(abs(c.value) for c in result.checks if "jerk" in c.name) / jerk_max
    speed_use = result.get("peak speed").value / v_max
    assert max(aw_use, jerk_use, speed_use) > 0.97
