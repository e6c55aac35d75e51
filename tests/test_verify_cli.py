"""The ``verify`` command: the planner's own output passes, a tampered one fails naming the
limit and the segment, bad input is one line and exit 2."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import comfort_planner as cp
from comfort_planner import verify
from comfort_planner.cli.verify import build_parser, main
from comfort_planner.trajectory.csv_io import read_trajectory_csv, write_trajectory_csv
from waypoints import bundled, load_route

PATH1 = str(bundled("path1.csv"))


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    traj = cp.plan(load_route(PATH1))
    f = tmp_path_factory.mktemp("verify") / "path1.csv"
    write_trajectory_csv(traj, f, 0.01)
    return traj, f


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _write(path, table: dict) -> None:
    names = list(table)
    rows = np.column_stack([table[n] for n in names])
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")


def _columns(csv) -> dict:
    table = read_trajectory_csv(csv)
    return {n: np.array(table[n]) for n in table.names}


def test_planner_output_passes_with_the_same_numbers(planned, tmp_path, capsys):
    traj, csv = planned
    rep = tmp_path / "v.json"
    code, out, err = run([csv, "--waypoints", PATH1, "--report", rep], capsys)
    assert code == 0, err
    assert err == "" and "verdict: all" in out
    report = json.loads(rep.read_text())
    assert report["ok"] and report["segmentation"] == f"waypoints {PATH1}"
    names = [s["name"] for s in report["segments"]]
    assert names == list(traj.path.segment_names)
    for name in names:  # the table names every segment
        assert f"\n{name:>8} " in "\n" + out
    # One truth: the command's checks are the library's on the same samples (the CSV
    # keeps positions to 1e-12 m, so the figures agree to ~1e-6, CSV_DECIMALS).
    got = {c["name"]: c["value"] for c in report["verification"]["checks"]}
    want = {c.name: c.value for c in verify(traj).checks}
    # Segment boundaries found from the waypoints are within a sample of the path's, so
    # only the per-segment figures may differ (slightly).
    by_segment = {k for k in want if k.startswith("a_w ")} | {"min speed at interior waypoints"}
    same = set(want) - by_segment
    assert {k: got[k] for k in same} == pytest.approx(
        {k: want[k] for k in same}, rel=1e-6, abs=1e-6
    )
    for k in by_segment:
        assert got[k] == pytest.approx(want[k], abs=2e-3)


def test_segment_column_gives_the_librarys_values(planned, tmp_path, capsys):
    traj, csv = planned
    rep = tmp_path / "v.json"
    code, out, _ = run([csv, "--report", rep], capsys)
    assert code == 0 and "from column segment" in out
    got = [c["value"] for c in json.loads(rep.read_text())["verification"]["checks"]]
    want = [c.value for c in verify(traj).checks]
    assert got == pytest.approx(want, rel=1e-6, abs=1e-6)
    assert [c["ok"] for c in json.loads(rep.read_text())["verification"]["checks"]] == [
        c.ok for c in verify(traj).checks
    ]


def test_tampered_segment_fails_naming_limit_and_segment(planned, tmp_path, capsys):
    traj, csv = planned
    cols = _columns(csv)
    seg = cols["segment"] == 2  # CD
    t = cols["t"]
    t0, t1 = t[seg][0], t[seg][-1]
    # A smooth lateral wiggle (2 cm at 1 Hz) inside CD only: a_n rises by ~0.8 m/s².
    window = np.where(seg, np.sin(np.pi * (t - t0) / (t1 - t0)) ** 2, 0.0)
    cols["y"] = cols["y"] + 0.02 * window * np.sin(2 * np.pi * 1.0 * (t - t0))
    bad = tmp_path / "tampered.csv"
    _write(bad, cols)
    rep = tmp_path / "v.json"
    code, out, err = run([bad, "--waypoints", PATH1, "--report", rep], capsys)
    assert code == 5
    assert len(err.strip().splitlines()) == 1 and "limits violated" in err
    assert "a_w of segment CD" in err
    for other in ("AB", "BC", "DE", "EF"):
        assert f"segment {other}" not in err
    rows = {line.split()[0]: line for line in out.splitlines() if line.strip()}
    assert rows["CD"].endswith("VIOLATED") and rows["AB"].endswith("ok")
    assert "verdict: LIMITS VIOLATED" in out
    report = json.loads(rep.read_text())  # written on a violation too
    assert report["ok"] is False
    failed = {c["name"] for c in report["verification"]["checks"] if not c["ok"]}
    assert "a_w CD" in failed and not failed & {"a_w AB", "a_w BC", "a_w DE", "a_w EF"}


def test_faster_timing_fails_the_speed_limit(planned, tmp_path, capsys):
    _, csv = planned
    cols = _columns(csv)
    cols["t"] = cols["t"] * 0.8  # same path, 25 % faster
    bad = tmp_path / "fast.csv"
    _write(bad, cols)
    code, _, err = run([bad, "--segments", "segment"], capsys)
    assert code == 5 and "peak speed" in err and "a_w of segment segment 0" in err


def test_any_t_x_y_table_and_looser_limits(planned, tmp_path, capsys):
    _, csv = planned
    cols = _columns(csv)
    minimal = tmp_path / "minimal.csv"
    _write(minimal, {k: cols[k] for k in ("x", "y", "t")})
    code, out, err = run([minimal], capsys)
    assert code == 0, err
    assert "1 segment(s) from one segment" in out and "whole trajectory" in out
    assert "heading vs travel direction" not in out  # no theta column, no heading check
    # the same file against a tighter a_w bound fails
    code, _, err = run([minimal, "--aw-max", "0.2"], capsys)
    assert code == 5 and "a_w of segment whole trajectory" in err


BAD = {
    "missing file": (["nope.csv"], "no such file"),
    "both segmentations": (["{csv}", "--waypoints", PATH1, "--segments", "segment"], "not allowed"),
    "no such column": (["{csv}", "--segments", "lane"], "no column 'lane'"),
    "bad limit": (["{csv}", "--aw-max", "-1"], "aw_max"),
    "bad tol": (["{csv}", "--waypoints", PATH1, "--waypoint-tol", "0"], "--waypoint-tol"),
    "wrong route": (["{csv}", "--waypoints", str(bundled("AL.csv"))], "does not"),
    "report is a dir": (["{csv}", "--report", "{tmp}"], "cannot write"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_exit_2(case, planned, tmp_path, capsys):
    _, csv = planned
    argv, needle = BAD[case]
    argv = [a.format(csv=csv, tmp=tmp_path) for a in argv]
    code, out, err = run(argv, capsys)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert err.startswith("verify: ")
    assert list(tmp_path.iterdir()) == []


def test_segments_that_come_back_are_refused(planned, tmp_path, capsys):
    _, csv = planned
    cols = _columns(csv)
    cols["segment"][-5:] = 0
    bad = tmp_path / "back.csv"
    _write(bad, cols)
    code, _, err = run([bad], capsys)
    assert code == 2 and "segment 0 comes back" in err


def test_waypoint_not_passed_is_named(planned, tmp_path, capsys):
    _, csv = planned
    route = tmp_path / "moved.csv"
    text = bundled("path1.csv").read_text().replace("C,9.0,1.5,0.0", "C,9.0,2.5,0.0")
    assert text != bundled("path1.csv").read_text()
    route.write_text(text)
    code, _, err = run([csv, "--waypoints", route], capsys)
    assert code == 2 and "does not pass waypoint C" in err and "closest 1 m" in err


def test_help_shows_defaults_and_the_console_script_exists():
    text = " ".join(build_parser().format_help().split())
    for needle in (
        "(default: the file's plan header, else 0.31)",
        "(default: the file's plan header, else 1.5)",
        "(default: 0.1)",
        "(default: the file's plan header, else 1.4)",
        "(default: the file's plan header, else 0.5)",  # the reverse limits
    ):
        assert needle in text
    assert "else 0.31) (default: None)" not in text  # one default, said once
    exe = subprocess.run(
        [sys.executable, "-m", "comfort_planner.cli.verify", "--help"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert exe.returncode == 0 and "usage: verify" in exe.stdout


def test_fifo_and_other_number_grammars_are_refused_at_once(tmp_path, capsys):
    import os
    import time

    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    code, _, err = run([str(fifo)], capsys)  # no writer: a blocking read would hang
    assert code == 2 and "regular file" in err and time.monotonic() - t0 < 10
    under = tmp_path / "under.csv"
    under.write_text("t,x,y\n0,0,0\n1_0,1,0\n")  # read as 10 by float(): refused here
    code, _, err = run([str(under)], capsys)
    assert code == 2 and "1_0" in err and err.count("\n") == 1


def test_waypoint_reached_only_at_the_end_is_one_line_not_a_traceback(planned, tmp_path, capsys):
    _, traj_csv = planned
    route = load_route(PATH1)
    last = route.waypoints[-1]
    near_end = tmp_path / "w.csv"
    near_end.write_text(
        "name,x,y,theta\n"
        f"A,{route.waypoints[0].x},{route.waypoints[0].y},0\n"
        f"B,{last.x},{last.y},0\nC,{last.x + 0.01},{last.y},0\nD,{last.x},{last.y},0\n"
    )
    code, _, err = run([str(traj_csv), "--waypoints", str(near_end)], capsys)
    assert code == 2 and "Traceback" not in err  # (a heading warning may come first)
    assert "reaches waypoint B only at its end" in err.splitlines()[-1]


# ------------------------------------------------------------ boundary states and stops

STOP_ROUTE = "name,x,y,theta,stop,dwell_s\nA,0,0,0,,\nB,6,0,0,1,2\nC,8,2,1.5708,,\nD,8,6,1.5708,,\n"


@pytest.fixture(scope="module")
def moving(tmp_path_factory):
    """A plan with a moving start, a stop with a dwell at B and a free end, via ``plan``."""
    from comfort_planner.cli.plan import main as plan_main

    d = tmp_path_factory.mktemp("boundary")
    (d / "r.csv").write_text(STOP_ROUTE)
    argv = [str(d / "r.csv"), "-o", str(d / "t.csv"), "--start-speed", "0.3", "--end-speed", "free"]
    assert plan_main(argv) == 0
    return d


def test_verify_judges_the_boundary_states_and_stops_it_is_told(moving, tmp_path, capsys):
    """Certified by plan, so verify agrees when told what plan was told (the stops from
    the route's columns or --stops); rest to rest, the same samples fail."""
    csv, route = moving / "t.csv", moving / "r.csv"
    told = ["--start-speed", "0.3", "--end-speed", "free"]
    rep = tmp_path / "v.json"
    code, out, err = run([csv, "--waypoints", route, *told, "--report", rep], capsys)
    assert code == 0, err
    report = json.loads(rep.read_text())
    assert report["boundary"] == {
        "start": {"v": 0.3, "a": 0.0},
        "end": None,
        "stop_waypoints": [1],
    }
    checks = {c["name"] for c in report["verification"]["checks"]}
    assert "speed at stops" in checks and "speed at end" not in checks
    code, _, err = run([csv, *told, "--stops", "1"], capsys)  # the segment column
    assert code == 0, err
    # Nothing told: the file's plan header says it all (the moving ends, the stop at B).
    code, out, err = run([csv, "--report", rep], capsys)
    assert code == 0, err
    assert "judged against its plan header" in out
    assert json.loads(rep.read_text())["boundary"] == report["boundary"]
    # Without the header the same rows are judged rest to rest with no stop: they fail.
    bare = tmp_path / "bare.csv"
    bare.write_text("".join(ln for ln in csv.read_text().splitlines(True) if ln[0] != "#"))
    code, _, err = run([bare], capsys)
    assert code == 5 and "min speed at interior waypoints" in err
    assert "speed at start" in err
    # The command line overrides the header: told rest to rest, the ends fail.
    code, _, err = run([csv, "--start-speed", "0", "--end-speed", "0"], capsys)
    assert code == 5 and "speed at start" in err and "speed at end" in err
    code, _, err = run([csv, "--waypoints", route, "--start-speed", "0"], capsys)
    assert code == 5 and "speed at start" in err and "speed at end" not in err


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--stops", "0"], "--stops 0 is not an interior waypoint"),
        (["--stops", "3"], "--stops 3 is not an interior waypoint"),
        (["--stops", "b"], "--stops must be waypoint numbers"),
        (["--stops", "1_0"], "--stops must be waypoint numbers"),
        (["--end-speed", "fast"], "--end-speed must be a number of m/s or 'free'"),
        (["--end-speed", "free", "--end-accel", "0.1"], "--end-accel needs a numeric"),
        (["--start-speed", "-1"], "verify: "),
    ],
)
def test_bad_boundary_options_are_one_line_and_exit_2(moving, capsys, extra, needle):
    code, out, err = run([moving / "t.csv", *extra], capsys)
    assert code == 2 and needle in err and err.count("\n") == 1 and out == ""
