"""Random routes and limits: every plan that is returned (or exits 0) holds every limit.

The planner is judged only from its sampled output (t, x, y, theta) through the
independent verifier, never from its own figures (``segment_comfort`` is what the
planner's acceptance loop uses). Each test also requires a minimum success rate, so a
planner that refused everything would fail. The ≥ 400-route version is
``benchmarks/bench_random_routes.py``.
"""

from __future__ import annotations

import collections
import contextlib
import io

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from comfort_planner import Limits, plan, verify
from comfort_planner.cli.plan import main as plan_main
from comfort_planner.errors import PlanningError
from comfort_planner.trajectory.csv_io import read_trajectory_csv
from comfort_planner.verification.checks import verify_samples
from waypoints import format_route
from waypoints.generate import hostile_route, random_limits, random_route

_RESULTS: list[bool] = []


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
    try:
        traj = plan(random_route(n, seed), limits)
    except PlanningError as exc:  # certified or refused; refusals are counted below
        assert str(exc) and "\n" not in str(exc)
        _RESULTS.append(False)
        return
    _RESULTS.append(True)
    result = verify(traj, dt=0.01)
    assert result.ok, result.describe()
    # Minimum time: some limit is active somewhere (else the chair could go faster):
    # a segment at the comfort bound, or a jerk or speed bound reached — all read from
    # the verifier's recomputation from sampled x, y, t.
    aw_use = max(c.value for c in result.checks if c.name.startswith("a_w ")) / aw_max
    jerk_use = max(abs(c.value) for c in result.checks if "jerk" in c.name) / jerk_max
    speed_use = result.get("peak speed").value / v_max
    assert max(aw_use, jerk_use, speed_use) > 0.97


def test_random_routes_were_mostly_planned():
    """Runs after the hypothesis test above (file order): plausible routes must plan."""
    if not _RESULTS:  # run alone
        test_random_route_meets_every_limit()
    assert len(_RESULTS) >= 12
    assert sum(_RESULTS) >= 0.9 * len(_RESULTS), _RESULTS


def test_hostile_campaign_every_exit_0_plan_holds(tmp_path):
    """Seeded campaign through the ``plan`` command: short legs, sharp turns, random limits.

    Every exit-0 plan's CSV is re-checked from its t, x, y, theta columns. Exit 2 (a
    route with no valid path), 3 (solver) and 5 (verification failed) are honest
    refusals but must stay a minority. ~1 s per route.
    """
    rng = np.random.default_rng(9)
    codes = collections.Counter()
    for seed in range(16):
        route = hostile_route(1000 + seed)
        lim = Limits() if seed % 2 == 0 else random_limits(rng)
        src, out = tmp_path / f"r{seed}.csv", tmp_path / f"t{seed}.csv"
        src.write_text(format_route(route))
        argv = [str(src), "-o", str(out)] + [
            f"--{k.replace('_', '-')}={getattr(lim, k)!r}"
            for k in ("aw_max", "v_max", "a_max", "jerk_max", "k_factor")
        ]
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = plan_main(argv)
        codes[code] += 1
        assert code in (0, 2, 3, 5), (seed, code, err.getvalue())
        if code != 0:
            assert len(err.getvalue().strip().splitlines()) == 1, err.getvalue()
            # Refused input or a failed solver write nothing; a plan outside its limits
            # (5) is written with its verdict.
            assert out.exists() == (code == 5)
            continue
        d = read_trajectory_csv(out)
        check = verify_samples(
            d["t"], d["x"], d["y"], d["segment"].astype(int), lim, theta=d["theta"]
        )
        assert check.ok, (seed, check.describe())
    assert codes[0] >= 0.6 * sum(codes.values()), codes
