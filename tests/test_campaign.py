"""``campaign``: specs, Dask (LocalCluster and a dask scheduler/worker pair), resume,
killed workers, interrupts, failures recorded per case, and rows equal to ``plan``."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from comfort_planner.app.campaign.results import read_results
from comfort_planner.app.campaign.run import run_campaign
from comfort_planner.app.campaign.spec import load_spec
from comfort_planner.app.pipeline import run_case
from comfort_planner.app.sitemap import parse_map
from comfort_planner.cli.campaign import main
from comfort_planner.cli.plan import main as plan_main
from comfort_planner.errors import MapError

CORNER = "name,x,y,theta\nA,0,0,0\nB,4,0,0\nC,6,2,1.5707963267948966\n"
SHORT = "name,x,y,theta\nA,0,0,0\nB,3,0,0\nC,5,1,0.7853981633974483\n"
BAD = "name,x,y\nA,0,0\nB,1,0\n"


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def rows_of(out: Path) -> list[dict]:
    return pq.read_table(out / "results.parquet").to_pylist()


# ---------------------------------------------------------------------------------------
# A real LocalCluster of two worker processes
# ---------------------------------------------------------------------------------------

# 4 cases: one ok, one outside its limits (toppra's jerk), two with a bad route.
LOCAL_SPEC = """
routes = ["routes/*.csv"]
methods = ["casadi", "toppra"]
"""


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("local")
    write(d / "routes" / "corner.csv", CORNER)
    write(d / "routes" / "bad.csv", BAD)
    spec = write(d / "spec.toml", LOCAL_SPEC)
    out = d / "out"
    code = main([str(spec), "--out", str(out), "--workers", "2"])
    return d, spec, out, code


def test_local_cluster_records_every_case_with_its_status(local_run, capsys):
    d, spec, out, code = local_run
    rows = rows_of(out)
    assert code == 5  # not every case is ok
    assert len(rows) == 4 and len({r["case_id"] for r in rows}) == 4
    by = {(r["route"], r["method"]): r for r in rows}
    for method in ("casadi", "toppra"):
        bad = by[("routes/bad.csv", method)]
        assert bad["status"] == "bad_input" and "theta" in bad["error"]
        assert bad["trip_time_s"] is None and bad["verified"] is None
    ok = by[("routes/corner.csv", "casadi")]
    assert ok["status"] == "ok" and ok["verified"] and ok["error"] == ""
    assert ok["aw_max"] == 0.31 and ok["worst_segment_a_w"] <= 0.31 * 1.02
    violated = by[("routes/corner.csv", "toppra")]
    assert violated["status"] == "limits_violated" and violated["verified"] is False
    assert "peak tangential jerk" in violated["error"]
    # Both workers took cases, and the CSV holds what the Parquet file holds.
    assert len({r["worker"] for r in rows}) == 2
    csv_rows = pacsv.read_csv(out / "results.csv").to_pylist()
    assert [r["case_id"] for r in csv_rows] == [r["case_id"] for r in rows]
    assert [r["status"] for r in csv_rows] == [r["status"] for r in rows]
    assert [r["trip_time_s"] for r in csv_rows] == [r["trip_time_s"] for r in rows]
    assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rows_equal_plan_for_the_case_alone(local_run, tmp_path, capsys):
    d, spec, out, _ = local_run
    for row in rows_of(out):
        if row["trip_time_s"] is None:
            continue
        rep = tmp_path / f"{row['case_id']}.json"
        code = plan_main(
            [str(d / row["route"]), "--method", row["method"], "--aw-max", str(row["aw_max"]),
             "--report", str(rep)]
        )  # fmt: skip
        assert code == (0 if row["status"] == "ok" else 5)
        report = json.loads(rep.read_text())
        assert row["trip_time_s"] == pytest.approx(report["duration_s"], rel=1e-9, abs=1e-9)
        assert row["worst_segment_a_w"] == pytest.approx(report["worst_segment_a_w"], rel=1e-9)
        assert report["status"] == row["status"]


def test_resume_runs_no_finished_case_again(local_run, cluster, capsys):
    d, spec, out, _ = local_run
    before = rows_of(out)
    parts = sorted(p.name for p in (out / "parts").iterdir())
    capsys.readouterr()
    assert main([str(spec), "--out", str(out)]) == 5
    text = capsys.readouterr().out
    assert "ran 0, 4 already done" in text
    assert rows_of(out) == before  # same rows, same workers and elapsed times
    assert sorted(p.name for p in (out / "parts").iterdir()) == parts
    # A larger spec runs only its new cases; the old rows stay as they were.
    bigger = write(
        d / "bigger.toml", 'routes = ["routes/*.csv"]\n[limits]\naw_max = [0.31, 0.25]\n'
    )
    assert main([str(bigger), "--out", str(out), "--scheduler", cluster["address"]]) == 5
    text = capsys.readouterr().out
    assert "4 cases" in text and "ran 2, 2 already done" in text
    after = {r["case_id"]: r for r in rows_of(out)}
    for r in before:
        if r["method"] == "casadi":
            assert after[r["case_id"]] == r
    new = [r for r in after.values() if r["aw_max"] == 0.25]
    assert sorted(r["status"] for r in new) == ["bad_input", "ok"]
    slower = next(r for r in new if r["status"] == "ok")
    assert slower["trip_time_s"] > next(r for r in before if r["status"] == "ok")["trip_time_s"]


def test_compacting_parts_keeps_every_row_once(local_run, tmp_path):
    import shutil

    from comfort_planner.app.campaign.results import compact_parts

    copy = tmp_path / "out"
    shutil.copytree(local_run[2], copy)
    before = read_results(copy)
    # A crash between writing a merged part and removing the old ones leaves duplicates.
    old = sorted((copy / "parts").glob("part-*.parquet"))
    shutil.copy(old[0], copy / "parts" / "part-zzzz-duplicate.parquet")
    assert read_results(copy) == before
    compact_parts(copy)
    assert len(list((copy / "parts").glob("part-*.parquet"))) == 1
    assert read_results(copy) == before


# ---------------------------------------------------------------------------------------
# dask scheduler / dask worker started as subprocesses
# ---------------------------------------------------------------------------------------

DASK = [sys.executable, "-c", "import sys; from dask.__main__ import main; sys.exit(main())"]


def _start(args, log):
    return subprocess.Popen(
        DASK + args, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
    )


def _stop(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


def _wait_workers(address, n, timeout=60.0):
    from distributed import Client

    with Client(address, timeout="20s") as c:
        c.wait_for_workers(n, timeout=timeout)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    d = tmp_path_factory.mktemp("dask")
    sched_file = d / "scheduler.json"
    log = open(d / "dask.log", "w")  # noqa: SIM115
    procs = [
        _start(
            ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(sched_file)],
            log,
        )
    ]  # fmt: skip
    worker = ["worker", "--scheduler-file", str(sched_file), "--nworkers", "1", "--nthreads",
              "1", "--no-dashboard", "--host", "127.0.0.1"]  # fmt: skip
    try:
        t0 = time.monotonic()
        while not sched_file.exists() or not sched_file.read_text().strip():
            assert time.monotonic() - t0 < 60, "dask scheduler did not start"
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        procs.append(_start(worker, log))
        _wait_workers(address, 1)
        yield {"address": address, "worker": worker, "log": log, "dir": d}
    finally:
        for p in reversed(procs):
            _stop(p)
        log.close()


# 2 initial errors x 2 seeds = 4 tracked cases.
# Tracked cases are certified in closed loop first (issue 21): an open-loop plan tracks
# above its per-segment bound, which the verdict fails.
TRACK_SPEC = """
routes = ["corner.csv"]
[limits]
aw_max = 0.31
[track]
init_error_grid = { xe = [-0.5, 0.5], ye = -0.5 }
seeds = [0, 1]
certify = "closed-loop"
"""


def _worker_addresses(address):
    from distributed import Client

    with Client(address, timeout="20s") as c:
        return set(c.scheduler_info()["workers"])


def test_dask_scheduler_and_workers_with_one_killed_mid_run(cluster, tmp_path):
    """``campaign --scheduler`` on ``dask scheduler`` + two ``dask worker`` processes; the
    second worker (with its nanny) is killed while it runs a case: no case is lost, none
    appears twice."""
    from distributed import Client

    write(tmp_path / "corner.csv", CORNER)
    spec = write(tmp_path / "track.toml", TRACK_SPEC)
    first = _worker_addresses(cluster["address"])
    extra = _start(cluster["worker"], cluster["log"])
    try:
        _wait_workers(cluster["address"], 2)
        addresses = _worker_addresses(cluster["address"])
        (victim,) = addresses - first
        out = tmp_path / "out"
        proc = subprocess.Popen(
            [sys.executable, "-m", "comfort_planner.cli.campaign", str(spec), "--out", str(out),
             "--scheduler", cluster["address"]],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        with Client(cluster["address"], timeout="20s") as watch:
            t0 = time.monotonic()
            while not watch.processing(workers=[victim]).get(victim):
                assert proc.poll() is None and time.monotonic() - t0 < 120
                time.sleep(0.02)
            os.killpg(extra.pid, signal.SIGKILL)  # the worker and its nanny, mid-case
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        _stop(extra)
    assert proc.returncode == 0, stderr
    assert stderr == ""  # no Dask log lines, no progress line when not a terminal
    rows = rows_of(out)
    assert len(rows) == 4 and len({r["case_id"] for r in rows}) == 4
    assert {r["seed"] for r in rows} == {0, 1}
    assert all(r["status"] == "ok" for r in rows)
    # The cases ran on the dask worker processes, not in the campaign's.
    assert {r["worker"] for r in rows} <= addresses
    assert all(r["settle_time_s"] > 0 and r["max_xe"] < 0.05 for r in rows)
    committed = [r["case_id"] for p in (out / "parts").glob("part-*.parquet")
                 for r in pq.read_table(p).to_pylist()]  # fmt: skip
    assert sorted(committed) == sorted(r["case_id"] for r in rows)  # none committed twice


def test_interrupt_leaves_a_consistent_resumable_folder(cluster, tmp_path):
    write(tmp_path / "corner.csv", CORNER)
    spec_file = write(
        tmp_path / "sweep.toml",
        'routes = ["corner.csv"]\n[limits]\naw_max = [0.2, 0.22, 0.24, 0.26, 0.28, 0.3]\n',
    )
    spec = load_spec(spec_file)
    out = tmp_path / "out"
    seen = []

    def ctrl_c_after_two(done, total, failed):
        seen.append(done)
        if done >= 2:
            raise KeyboardInterrupt

    first = run_campaign(spec, out, scheduler=cluster["address"], progress=ctrl_c_after_two)
    assert first.interrupted and not first.ok
    assert 2 <= len(first.rows) < 6 and len(rows_of(out)) == len(first.rows)
    assert {r["case_id"] for r in read_results(out)} == {r["case_id"] for r in first.rows}
    second = run_campaign(spec, out, scheduler=cluster["address"])
    assert second.ok and second.skipped == len(first.rows)
    assert second.ran == 6 - len(first.rows)
    rows = rows_of(out)
    assert len(rows) == 6 and len({r["case_id"] for r in rows}) == 6
    assert [r["aw_max"] for r in rows] == [0.2, 0.22, 0.24, 0.26, 0.28, 0.3]
    trips = [r["trip_time_s"] for r in rows]
    assert trips == sorted(trips, reverse=True)  # a looser bound never slows the trip


def test_obstacles_are_swept_for_every_case(cluster, tmp_path, capsys):
    write(tmp_path / "corner.csv", CORNER)
    write(tmp_path / "short.csv", SHORT)
    # A pillar on the short route's second segment, clear of the corner route's path.
    write(tmp_path / "map.wkt", "POLYGON ((4.4 0.6, 4.6 0.6, 4.6 0.8, 4.4 0.8, 4.4 0.6))\n")
    spec = write(tmp_path / "s.toml", 'routes = ["*.csv"]\nobstacles = "map.wkt"\n')
    outcome = run_campaign(load_spec(spec), tmp_path / "out", scheduler=cluster["address"])
    by = {r["route"]: r for r in outcome.rows}
    assert by["short.csv"]["status"] == "collision" and "line 1" in by["short.csv"]["error"]
    assert by["corner.csv"]["status"] == "ok"
    rep = tmp_path / "r.json"
    code = plan_main(
        [str(tmp_path / "corner.csv"), "--obstacles", str(tmp_path / "map.wkt"),
         "--report", str(rep)]
    )  # fmt: skip
    assert code == 0
    clear = min(s["min_clearance_m"] for s in json.loads(rep.read_text())["obstacles"]["segments"])
    assert by["corner.csv"]["min_clearance_m"] == pytest.approx(clear, abs=1e-12)
    assert plan_main([str(tmp_path / "short.csv"), "--obstacles", str(tmp_path / "map.wkt")]) == 4


def test_marker_navigation_cases(cluster, tmp_path):
    write(tmp_path / "corner.csv", CORNER)
    markers = "".join(f"m{i},{x},{y}\n" for i, (x, y) in enumerate([(1, 0), (2, 0), (3, 0)]))
    write(tmp_path / "markers.csv", "name,x,y\n" + markers)
    plain = (
        'routes = ["corner.csv"]\n[track]\ninit_error = [0.0, 0.3, 0.0]\ncertify = "closed-loop"\n'
    )
    spec_file = write(
        tmp_path / "nav.toml",
        plain + 'navigation = ["odometry", "markers", "markers-gyro"]\nmarkers = "markers.csv"\n',
    )
    spec = load_spec(spec_file)
    outcome = run_campaign(spec, tmp_path / "out", scheduler=cluster["address"])
    navs = [r["navigation"] for r in outcome.rows]
    assert outcome.ok and navs == ["odometry", "markers", "markers-gyro"]
    # The odometry case is the one a spec without navigation has (same id).
    odo_only = load_spec(write(tmp_path / "plain.toml", plain))
    assert [c.case_id for c in odo_only.cases()] == [outcome.rows[0]["case_id"]]
    # The marker case ran the EKF: the same case in process gives the same settling.
    case = list(spec.cases())[1].pipeline_case()
    assert case.track.estimator is not None
    alone = run_case(case)
    assert alone.ok and alone.settle_time_s == outcome.rows[1]["settle_time_s"]
    assert alone.tracking.navigation_summary()["mode"] == "markers"
    assert alone.tracking.navigation_summary()["gyro"] is None
    # markers-gyro: the same EKF with the gyro, a case id of its own
    gyro_case = list(spec.cases())[2].pipeline_case()
    with_gyro = run_case(gyro_case)
    assert with_gyro.ok and with_gyro.settle_time_s == outcome.rows[2]["settle_time_s"]
    assert with_gyro.tracking.navigation_summary()["gyro"]["bias_std_rad_s"] > 0
    assert len({r["case_id"] for r in outcome.rows}) == 3
    # the navigation integrity of each marker case is in its row (issue 24); none for
    # odometry, which has no monitor
    assert outcome.rows[0]["nav_state"] is None
    for row, res in zip(outcome.rows[1:], (alone, with_gyro), strict=True):
        nav = res.tracking.navigation_status()
        assert nav.monitored and row["nav_state"] == nav.worst.label
        assert row["nav_degraded_at_s"] == nav.degraded_at_s
        settled = res.tracking.truth_settling()
        assert row["true_error_after_settling_m"] == pytest.approx(settled.true_error_after_entry_m)


# ---------------------------------------------------------------------------------------
# Specs and maps
# ---------------------------------------------------------------------------------------

BAD_SPECS = {
    "not toml": ("routes = [", "not TOML"),
    "unknown key": ('routes = ["r.csv"]\nroute = 1\n', "'route'"),
    "neither": ('methods = ["casadi"]\n', "either routes"),
    "glob": ('routes = ["nope/*.csv"]\n', "matches no file"),
    "missing file": ('routes = ["missing.csv"]\n', "missing.csv"),
    "method": ('routes = ["r.csv"]\nmethods = ["fast"]\n', "'fast'"),
    "limit value": ('routes = ["r.csv"]\n[limits]\naw_max = [0.3, -1]\n', "aw_max"),
    "limit field": ('routes = ["r.csv"]\n[limits]\nspeed = 1\n', "'speed'"),
    "limit type": ('routes = ["r.csv"]\n[limits]\naw_max = "high"\n', "aw_max"),
    "seeds": ('routes = ["r.csv"]\n[track]\nseeds = [-1]\n', "seeds"),
    "init error": ('routes = ["r.csv"]\n[track]\ninit_error = [[1, 2]]\n', "init_error"),
    "controller": ('routes = ["r.csv"]\n[track]\ncontroller = "pid"\n', "'pid'"),
    "markers": ('routes = ["r.csv"]\n[track]\nnavigation = "markers"\n', "track.markers"),
    "certify": ('routes = ["r.csv"]\n[track]\ncertify = "open-loop"\n', "track.certify"),
    "ds": ('routes = ["r.csv"]\n[timing]\nds = 0\n', "ds"),
    "obstacles": ('routes = ["r.csv"]\nobstacles = "none.wkt"\n', "none.wkt"),
    "map": ('[all_pairs]\nmap = "site.toml"\n', "no path from"),
    "too many": ('routes = ["r.csv"]\n[limits]\naw_max = [0.1, 0.2, 0.3]\n', "more than"),
    # 400³ initial errors: refused from the axis lengths, before the grid is built.
    "error grid": (
        'routes = ["r.csv"]\n[track.init_error_grid]\n'
        + "".join(f"{k} = [{', '.join(str(i) for i in range(400))}]\n" for k in ("xe", "ye"))
        + f"theta_e = [{', '.join(str(i / 100) for i in range(400))}]\n",
        "64000000 initial errors",
    ),
}


@pytest.mark.parametrize("name", sorted(BAD_SPECS))
def test_bad_spec_is_one_line_exit_2_nothing_written(name, tmp_path, capsys):
    text, needle = BAD_SPECS[name]
    write(tmp_path / "r.csv", CORNER)
    write(
        tmp_path / "site.toml",
        'edges = [["a", "b"]]\n[nodes]\na = [0, 0]\nb = [1, 0]\nc = [5, 5]\n',
    )
    spec = write(tmp_path / "spec.toml", text)
    out = tmp_path / "out"
    code = main([str(spec), "--out", str(out), "--max-cases", "2"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert needle in err and "spec.toml" in err
    assert not out.exists()


@pytest.mark.parametrize(
    "argv", [["--workers", "0"], ["--scheduler", "localhost:8786"], ["--max-cases", "0"]]
)
def test_bad_options_exit_2(argv, tmp_path, capsys):
    spec = write(tmp_path / "spec.toml", 'routes = ["r.csv"]\n')
    write(tmp_path / "r.csv", CORNER)
    assert main([str(spec), "--out", str(tmp_path / "out"), *argv]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_case_ids_are_stable_and_follow_the_content(tmp_path):
    write(tmp_path / "r.csv", CORNER)
    spec = write(tmp_path / "s.toml", 'routes = ["r.csv"]\n[limits]\naw_max = [0.25, 0.31]\n')
    ids = [c.case_id for c in load_spec(spec).cases()]
    assert ids == [c.case_id for c in load_spec(spec).cases()] and len(set(ids)) == 2
    write(tmp_path / "r.csv", SHORT)  # same file name, other content: other cases
    assert set(ids).isdisjoint(c.case_id for c in load_spec(spec).cases())


def test_tracked_case_ids_follow_the_tracking_model(tmp_path, monkeypatch):
    """A default of the chair, the estimator or the verdict that changes changes the id
    of every tracked case (a resumed campaign re-runs them), not of an untracked one."""
    import dataclasses

    from comfort_planner.app.campaign import spec as cm
    from smc import ekf

    write(tmp_path / "r.csv", CORNER)
    write(tmp_path / "markers.csv", "name,x,y\nm0,1,0\nm1,2,0\n")
    plain = write(tmp_path / "plain.toml", 'routes = ["r.csv"]\n')
    tracked = write(
        tmp_path / "t.toml",
        'routes = ["r.csv"]\n[track]\nnavigation = ["odometry", "markers"]\n'
        'markers = "markers.csv"\n',
    )

    def ids():
        untracked = next(iter(load_spec(plain).cases())).case_id
        return [c.case_id for c in load_spec(tracked).cases()], untracked

    before = ids()
    assert len(set(before[0])) == 2
    cm._tracking_model_digest.cache_clear()
    stricter = dataclasses.replace(ekf.EKFParameters(), gate_probability=0.99)
    monkeypatch.setattr(ekf, "EKFParameters", lambda: stricter)
    from smc import navigation

    monkeypatch.setattr(navigation, "EKFParameters", lambda: stricter)
    after = ids()
    cm._tracking_model_digest.cache_clear()
    assert after[0][0] == before[0][0]  # the odometry case does not use the EKF
    assert after[0][1] != before[0][1]  # the marker case does
    assert after[1] == before[1]  # untracked: unchanged


def test_all_pairs_routes_follow_the_shortest_path():
    site = parse_map(
        'places = ["a", "c"]\n'
        'edges = [["a", "b"], ["b", "c"], ["a", "d"], ["d", "c"]]\n'
        "[nodes]\na = [0, 0]\nb = [4, 0]\nc = [4, 4]\nd = [0, 9]\n"
    )
    routes = site.routes()
    assert set(routes) == {("a", "c"), ("c", "a")}
    from waypoints import parse_route

    there = parse_route(routes[("a", "c")])
    assert there.names == ("a", "b", "c")  # via b (8 m), not d (9 + 5.7 m)
    assert there.theta[0] == pytest.approx(0.0)
    assert there.theta[1] == pytest.approx(0.7853981633974483)  # bisector at the corner
    assert there.theta[2] == pytest.approx(1.5707963267948966)
    back = parse_route(routes[("c", "a")])
    assert back.names == ("c", "b", "a") and back.theta[0] == pytest.approx(-1.5707963267948966)
    with pytest.raises(MapError, match="unknown node"):
        parse_map('edges = [["a", "x"]]\n[nodes]\na = [0, 0]\nb = [1, 0]\n', "m.toml")


def test_progress_line_counts_failures_and_eta(monkeypatch):
    import io

    from comfort_planner.cli.campaign import _CampaignProgress
    from comfort_planner.io import progress as prog

    monkeypatch.setattr(prog, "DELAY_S", 0.0)
    monkeypatch.setattr(prog, "INTERVAL_S", 0.0)
    shown = io.StringIO()
    bar = _CampaignProgress(enabled=True, stream=shown)
    bar(2, 6, 0)  # two cases already done (a resume): no ETA yet
    bar(4, 6, 1)
    bar.close()
    text = shown.getvalue()
    assert "campaign: 2/6" in text and "ETA ?" in text
    assert "campaign: 4/6" in text and "1 failed, ETA 0m0" in text
    assert text.endswith("\r")  # the line is cleared at the end
    quiet = io.StringIO()
    silent = _CampaignProgress(enabled=None, stream=quiet)  # not a terminal
    silent(1, 2, 0)
    silent.close()
    assert quiet.getvalue() == ""


def test_a_foreign_part_in_the_output_folder_is_one_line_exit_2(tmp_path, capsys):
    write(tmp_path / "r.csv", CORNER)
    spec = write(tmp_path / "spec.toml", 'routes = ["r.csv"]\nmethods = ["casadi"]\n')
    parts = tmp_path / "out" / "parts"
    parts.mkdir(parents=True)
    (parts / "part-x.parquet").write_text("not parquet")
    code = main([str(spec), "--out", str(tmp_path / "out"), "--workers", "1", "-q"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "part-x.parquet" in err
