"""Fuzzing as a habit (issue 23 item 5): a fast seeded subset of the hostile routes and
the hostile trajectory CSVs (``tests/_hostile.py``); the larger count runs in
``benchmarks/bench_random_routes.py``.

Every hostile route: ``plan`` answers with an exit code of the contract and at most one
line on stderr, and every exit-0 plan is re-checked from its CSV alone (``t, x, y,
theta, segment`` read back, :func:`verify_samples`) and by ``verify``. Every hostile CSV:
``verify`` reaches the verdict an honest check must (exit 0, 2 or 5 as the family
says), with exactly one line on stderr when it is not 0 and no warning.
"""

from __future__ import annotations

import contextlib
import io
import warnings

import pytest
from _hostile import CSV_FAMILIES, EXPECT, hostile_trajectory_csv
from _planned import bundled_plan

from comfort_planner.cli.plan import main as plan_main
from comfort_planner.cli.verify import main as verify_main
from comfort_planner.limits import Limits
from comfort_planner.trajectory.csv_io import read_trajectory_csv
from comfort_planner.verification.checks import verify_samples
from waypoints.generate import HOSTILE_FAMILIES, hostile_family_csv, hostile_limits


def _cli(main, argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, err.getvalue()


def _limit_args(lim: Limits) -> list[str]:
    return [f"--aw-max={lim.aw_max!r}", f"--v-max={lim.v_max!r}", f"--a-max={lim.a_max!r}",
            f"--jerk-max={lim.jerk_max!r}", f"--k-factor={lim.k_factor!r}"]  # fmt: skip


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("family", list(HOSTILE_FAMILIES))
def test_hostile_routes_plan_or_are_refused_and_every_plan_rechecks(family, seed, tmp_path):
    text = hostile_family_csv(family, 1000 * seed + len(family))
    lim = hostile_limits(seed)
    src, out = tmp_path / "r.csv", tmp_path / "t.csv"
    src.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # HeadingWarning lines are allowed, one each
        code, err = _cli(plan_main, [src, "-o", out, *_limit_args(lim)])
    assert code in (0, 2, 3, 5), err
    assert "Traceback" not in err
    errors = [ln for ln in err.splitlines() if not ln.startswith("plan: warning: ")]
    assert len(errors) == (0 if code == 0 else 1), err
    if family == "repeated" and "same position" in err:
        assert code == 2
    if code != 0:
        assert not out.exists()
        return
    table = read_trajectory_csv(out)  # the independent re-check, from the CSV alone
    res = verify_samples(table["t"], table["x"], table["y"], table["segment"], lim,
                         theta=table["theta"])  # fmt: skip
    assert res.ok, res.describe()
    vcode, verr = _cli(verify_main, [out, *_limit_args(lim)])
    assert vcode == 0 and verr == "", verr


@pytest.fixture(scope="module")
def planned_table():
    traj = bundled_plan("path1.csv")
    tables = {}
    for dt in (0.01, 0.1):
        smp = traj.sample(dt)
        tables[dt] = {"t": smp.t, "x": smp.x, "y": smp.y, "theta": smp.theta,
                      "v": smp.v, "segment": smp.segment}  # fmt: skip
    return tables


@pytest.mark.parametrize("dt", [0.01, 0.1])
@pytest.mark.parametrize("family", list(CSV_FAMILIES))
def test_hostile_trajectory_csvs_get_an_honest_verdict(family, dt, planned_table, tmp_path):
    for seed in range(2):
        f = tmp_path / f"{seed}.csv"
        f.write_text(hostile_trajectory_csv(planned_table[dt], family, seed), encoding="utf-8")
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no numerical warning may reach the user
            code, err = _cli(verify_main, [f])
        assert "Traceback" not in err
        assert len(err.splitlines()) == (0 if code == 0 else 1), err
        if EXPECT[family] is not None:
            assert code == EXPECT[family], (family, seed, err)
