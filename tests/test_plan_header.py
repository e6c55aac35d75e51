"""``verify`` knows the plan (issue 22 item 5): ``plan`` writes its limits, boundary states,
segments and rests as ``#`` lines above the table, ``verify`` reads them (the command line
overrides), so ``verify out.csv`` passes on every plan output at any ``--dt``; the heading
at rest is the file's θ; what verification must catch it still catches."""

from __future__ import annotations

import numpy as np
import pytest

import comfort_planner as cp
from comfort_planner.cli.plan import main as plan_main
from comfort_planner.cli.verify import main as verify_main
from comfort_planner.errors import TrajectoryCSVError
from comfort_planner.timing.stops import stops_from_route
from comfort_planner.trajectory.csv_io import (
    HEADER_MAGIC,
    parse_plan_header,
    plan_header,
    read_trajectory_csv,
    write_trajectory_csv,
)
from comfort_planner.verification.checks import direction_checks, verify_samples
from waypoints import bundled, load_route

AL = str(bundled("AL.csv"))
STOPS = (
    "name,x,y,theta,stop,dwell_s\nA,0,0,0,,\nB,12,0,0,,\nC,14,2,1.5707963267948966,,\n"
    "D,14,10,1.5707963267948966,1,2\nE,16,12,0,,\nF,22,12,0,1,0\nG,24,14,1.5707963267948966,,\n"
)


@pytest.fixture(scope="module")
def stop_route(tmp_path_factory):
    f = tmp_path_factory.mktemp("route") / "stops.csv"
    f.write_text(STOPS)
    return f


CASES = {
    "A-L": (AL, []),
    "stops": (None, []),
    "moving ends": (None, ["--start-speed", "0.5", "--end-speed", "0.3"]),
    "free end": (None, ["--end-speed", "free"]),
}


@pytest.mark.parametrize("dt", ["0.01", "0.05", "0.1"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_verify_passes_on_every_plan_output_without_options(case, dt, stop_route, tmp_path, capsys):
    route, extra = CASES[case]
    out = tmp_path / "t.csv"
    assert plan_main([route or str(stop_route), "--dt", dt, "-o", str(out), *extra]) == 0
    capsys.readouterr()
    code = verify_main([str(out)])
    assert code == 0, capsys.readouterr().err
    if route == AL:  # the case: the route given too (segments from it)
        assert verify_main([str(out), "--waypoints", route]) == 0, capsys.readouterr().err


def test_the_header_is_the_plan(stop_route, tmp_path):
    route = load_route(stop_route)
    limits = cp.Limits(aw_max=0.4, v_max_reverse=0.3)
    traj = cp.time_parameterize(
        cp.smooth_path(route), limits, start=cp.PathState(0.5), end=None,
        stops=stops_from_route(route),
    )  # fmt: skip
    f = tmp_path / "t.csv"
    write_trajectory_csv(traj, f, 0.05)
    text = f.read_text()
    lines = text.splitlines()
    assert lines[0] == f"# {HEADER_MAGIC}: 1"
    assert len([ln for ln in lines if ln.startswith("#")]) == len(plan_header(traj))
    h = read_trajectory_csv(f).header
    assert h == parse_plan_header(text, f)
    assert h.limits == limits and h.method == "casadi"
    assert h.start == cp.PathState(0.5) and h.end is None
    assert h.segment_names == traj.path.segment_names and h.directions == (1,) * 6
    assert h.stop_waypoints == (3, 5)  # D and F
    assert h.stops_s == traj.stops and h.cusps_s == ()
    assert h.dwell == tuple((d["s"], d["dwell_s"]) for d in traj.info["dwell"])


@pytest.mark.parametrize(
    "header, match, line",
    [
        ("# comfort-planner-trajectory: 2\n", "version 2 is newer", 1),
        ("# comfort-planner-trajectory: 1\n# limits {}\n", "is not 'key: JSON'", 2),
        (
            "# comfort-planner-trajectory: 1\n# limits: {nope}\n",
            "'limits': the value is not JSON",
            2,
        ),
        ("# comfort-planner-trajectory: 1\n# start: {}\n", "'limits': missing", None),
        (
            '# comfort-planner-trajectory: 1\n# limits: {"aw_max": -1}\n# start: {"v": 0, "a": 0}'
            "\n# end: null\n",
            "aw_max must be between",
            2,
        ),
        (
            '# comfort-planner-trajectory: 1\n# limits: {}\n# start: {"v": -1, "a": 0}\n'
            "# end: null\n",
            "'start': PathState.v must be >= 0",
            3,
        ),
    ],
)
def test_a_malformed_header_is_one_line_naming_the_line(header, match, line, tmp_path, capsys):
    f = tmp_path / "t.csv"
    f.write_text(header + "t,x,y\n0,0,0\n1,0,0\n2,0,0\n3,0,0\n")
    with pytest.raises(TrajectoryCSVError, match=match) as info:
        read_trajectory_csv(f)
    assert info.value.row == line
    assert verify_main([str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match.split("'")[-1].strip() in err


def test_other_tools_comments_are_not_a_header(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("# from another planner: v1\n# limits: whatever\nt,x,y\n0,0,0\n1,1,0\n")
    assert read_trajectory_csv(f).header is None


# --------------------------------------------------------- what verification still catches


@pytest.fixture(scope="module")
def al():
    return cp.plan(load_route(AL))


def _vs(t, x, y, seg, limits, th, d, stops=()):
    return verify_samples(t, x, y, seg, limits, theta=th, direction=d, stop_waypoints=stops)


@pytest.mark.parametrize("dt", [0.01, 0.1])
def test_mutations_are_still_caught(al, dt):
    s = al.sample(dt)
    assert _vs(s.t, s.x, s.y, s.segment, al.limits, s.theta, s.direction).ok
    th = s.theta.copy()
    th[(s.t > 20) & (s.t < 25)] += 0.05  # the heading off by 0.05 rad for 5 s
    bad = {c.name: c for c in _vs(s.t, s.x, s.y, s.segment, al.limits, th, s.direction).failures()}
    assert set(bad) == {"heading vs travel direction"}
    assert bad["heading vs travel direction"].value == pytest.approx(0.05, abs=0.02)
    # the whole route declared reverse: too fast for reverse, and moving the wrong way
    back = -np.ones_like(s.direction)
    bad = {c.name: c for c in _vs(s.t, s.x, s.y, s.segment, al.limits, s.theta, back).failures()}
    assert {"peak reverse speed", "motion against the declared direction"} <= set(bad)
    assert bad["motion against the declared direction"].value == pytest.approx(1.47, abs=0.01)


@pytest.mark.parametrize("dt", [0.01, 0.1])
def test_a_creep_backwards_in_a_dwell_is_named_as_such(stop_route, dt):
    route = load_route(stop_route)
    traj = cp.time_parameterize(cp.smooth_path(route), stops=stops_from_route(route))
    s = traj.sample(dt)
    d0 = traj.info["dwell"][0]
    t0 = float(s.t[np.abs(s.s - d0["s"]) < 1e-6][0])
    u = s.t - (t0 + 0.5)
    back = np.where((u > 0) & (u < 1.0), 0.01 * np.minimum(u, 1.0 - u), 0.0)  # 1 cm/s
    x, y = s.x - back * np.cos(s.theta), s.y - back * np.sin(s.theta)
    ok = _vs(s.t, s.x, s.y, s.segment, traj.limits, s.theta, s.direction, (3, 5))
    assert ok.ok, ok.describe()
    bad = _vs(s.t, x, y, s.segment, traj.limits, s.theta, s.direction, (3, 5))
    names = {c.name: c.value for c in bad.failures()}
    assert names["motion against the declared direction"] == pytest.approx(0.01, rel=0.05)
    assert "heading vs travel direction" not in names  # not a heading of π


def test_heading_at_rest_is_the_files_theta():
    """From rest the first divided difference of a jerk-limited start points backwards
    (−J dt²/3 at 0.1 s): nothing is differenced at rest, the chords judge the heading."""
    t = np.arange(0.0, 3.0, 0.1)
    x = np.where(t < 1.0, 0.0, (t - 1.0) ** 3 / 6.0)  # at rest for 1 s, then j = 1 m/s³
    theta = np.full(t.size, 0.0)
    against, offset = direction_checks(t, x, 0 * x, theta)
    assert np.all(against == 0.0) and np.all(offset < 1e-12)
    against, offset = direction_checks(t, x, 0 * x, theta + np.pi)  # the heading turned round
    assert np.max(against) > 0.3 and np.all(offset == 0.0)  # moving backwards: said so
    against, _ = direction_checks(t, x, 0 * x, theta + np.pi, -np.ones(t.size))
    assert np.all(against == 0.0)  # ... unless declared in reverse


def test_reverse_rows_from_another_tool(tmp_path, capsys):
    """A reversing file without a direction column: its signed v says which rows reverse;
    without either, the motion against the heading is named with a hint."""
    import sys

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
    from _rs_dubins import three_point_turn

    from comfort_planner.paths.segments import path_from_segments

    traj = cp.time_parameterize(path_from_segments(*three_point_turn()))
    s = traj.sample(0.01)
    cols = {"t": s.t, "x": s.x, "y": s.y, "theta": s.theta, "v": s.v}
    f = tmp_path / "other.csv"
    f.write_text(
        "t,x,y,theta,v\n"
        + "".join(",".join(repr(float(cols[c][i])) for c in cols) + "\n" for i in range(len(s)))
    )
    assert verify_main([str(f)]) == 0, capsys.readouterr().err
    assert "reverse rows from the sign of v" in capsys.readouterr().out
    cols["v"] = np.abs(s.v)
    f.write_text(
        "t,x,y,theta,v\n"
        + "".join(",".join(repr(float(cols[c][i])) for c in cols) + "\n" for i in range(len(s)))
    )
    assert verify_main([str(f)]) == 5
    err = capsys.readouterr().err
    assert "motion against the declared direction" in err and "declare it with a direction" in err
    f.write_text("t,x,y,direction\n0,0,0,1\n1,1,0,0.5\n2,2,0,1\n3,3,0,1\n")
    assert verify_main([str(f)]) == 2
    assert "column direction: 0.5 is not +1 (forward) or -1 (reverse)" in capsys.readouterr().err
