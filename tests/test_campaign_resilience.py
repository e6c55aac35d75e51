"""Campaigns lose nothing, whatever dies (issue 23 item 3).

Every worker killed at once, workers killed repeatedly (``dask scheduler`` + ``dask
worker`` processes on 127.0.0.1), a case that fails on every submission, Ctrl-C to the
process group, a read-only or full results folder and foreign parts: every case of the
spec ends as exactly one row (or the run stops with one line saying why), nothing is
committed twice, nothing reaches stderr but that line.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import _dask_cluster as dc
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from comfort_planner.app.campaign import run as run_mod
from comfort_planner.app.campaign.results import _Committer, read_results
from comfort_planner.app.campaign.run import MAX_ATTEMPTS, run_campaign
from comfort_planner.app.campaign.spec import load_spec
from comfort_planner.cli.campaign import main
from comfort_planner.errors import OutputError, SpecError

CORNER = "name,x,y,theta\nA,0,0,0\nB,4,0,0\nC,6,2,1.5707963267948966\n"
# 3 x 2 initial errors x 2 seeds = 12 tracked cases of about 1.5 s each on a worker.
TRACK12 = """
routes = ["corner.csv"]
[track]
init_error_grid = { xe = [-0.5, 0.0, 0.5], ye = [-0.5, 0.5] }
seeds = [0, 1]
"""
SWEEP = 'routes = ["corner.csv"]\n[limits]\naw_max = [0.2, 0.25, 0.3]\n'


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def committed_ids(out: Path) -> list[str]:
    """Every case id in every committed part (duplicates kept)."""
    return [r["case_id"] for p in (out / "parts").glob("part-*.parquet")
            for r in pq.read_table(p).to_pylist()]  # fmt: skip


# ---------------------------------------------------------------------------------------
# A scheduler with two worker processes that the tests kill
# ---------------------------------------------------------------------------------------


@pytest.fixture
def cluster(tmp_path):
    log = open(tmp_path / "dask.log", "w")  # noqa: SIM115
    sched, address, sched_file = dc.scheduler(tmp_path, log)
    procs = [dc.start(dc.worker_args(sched_file), log) for _ in range(2)]
    try:
        dc.wait_workers(address, 2)
        yield {"address": address, "file": sched_file, "log": log, "workers": procs}
    finally:
        for p in procs:
            dc.stop(p)
        dc.stop(sched)
        log.close()


def _campaign(spec: Path, out: Path, address: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "comfort_planner.cli.campaign", str(spec), "--out", str(out),
         "--scheduler", address],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def _wait_busy(address: str, proc: subprocess.Popen, n: int, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while len(dc.busy(address)) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, "the workers never got busy"
        time.sleep(0.05)


def _every_case_once(spec: Path, out: Path) -> list[dict]:
    ids = [c.case_id for c in load_spec(spec).cases()]
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert sorted(r["case_id"] for r in rows) == sorted(ids)  # each case once, none missing
    assert sorted(committed_ids(out)) == sorted(ids)  # and committed once
    return rows


#: What a tracked case of TRACK12 may end as: run to the end, judged. Since the verdict
#: judges the chair's true a_w against the plan's own bound, about half of these
#: open-loop plans end "tracking_failed" (tracked a_w 0.310-0.311 > 0.31): an outcome,
#: not a loss. A case lost with its worker would be "worker_lost" (or missing).
RUN_TO_THE_END = {"ok", "tracking_failed"}


def _exit_for(rows: list[dict]) -> int:
    """The campaign's exit code for these rows (5 when a case ends outside its limits)."""
    return 0 if all(r["status"] == "ok" for r in rows) else 5


def test_killing_every_worker_at_once_loses_no_case(cluster, tmp_path):
    """Both workers (and their nannies) are killed while both run a case; new workers
    join; the campaign ends with every case once, run to the end (before: 15 of 20 lost,
    "FutureCancelledError ... already forgotten")."""
    write(tmp_path / "corner.csv", CORNER)
    spec = write(tmp_path / "track.toml", TRACK12)
    out = tmp_path / "out"
    proc = _campaign(spec, out, cluster["address"])
    try:
        _wait_busy(cluster["address"], proc, 2)
        time.sleep(0.3)  # well inside the cases
        for w in cluster["workers"]:
            os.killpg(w.pid, signal.SIGKILL)
        for w in cluster["workers"]:
            w.wait(timeout=30)
        cluster["workers"][:] = [
            dc.start(dc.worker_args(cluster["file"]), cluster["log"]) for _ in range(2)
        ]
        stdout, stderr = proc.communicate(timeout=400)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert stderr == ""
    rows = _every_case_once(spec, out)
    assert {r["status"] for r in rows} <= RUN_TO_THE_END, rows
    assert proc.returncode == _exit_for(rows), (stdout, stderr)
    assert "ran 12, 0 already done" in stdout


def test_killing_workers_repeatedly_loses_no_case(cluster, tmp_path):
    """Four rounds: one busy worker killed and a fresh one started each time. Every case
    ends once: run to the end, whatever the kills."""
    write(tmp_path / "corner.csv", CORNER)
    spec = write(tmp_path / "track.toml", TRACK12)
    out = tmp_path / "out"
    proc = _campaign(spec, out, cluster["address"])
    kills = 0
    try:
        for _ in range(4):
            _wait_busy(cluster["address"], proc, 1)
            if proc.poll() is not None:
                break
            victim = cluster["workers"].pop(0)
            os.killpg(victim.pid, signal.SIGKILL)
            victim.wait(timeout=30)
            kills += 1
            cluster["workers"].append(dc.start(dc.worker_args(cluster["file"]), cluster["log"]))
            time.sleep(1.0)
        stdout, stderr = proc.communicate(timeout=400)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert kills >= 3
    assert stderr == ""
    rows = _every_case_once(spec, out)
    assert {r["status"] for r in rows} <= RUN_TO_THE_END, rows
    assert proc.returncode == _exit_for(rows), (stdout, stderr)


# ---------------------------------------------------------------------------------------
# Retries from the client, on an in-process cluster
# ---------------------------------------------------------------------------------------


@pytest.fixture
def threads_cluster(monkeypatch):
    """``run_campaign`` on an in-process cluster, so ``_execute`` can be replaced in the
    test; one thread (the CasADi solver cache is not shared between threads)."""
    from distributed import Client, LocalCluster

    made = []

    def connect(workers, scheduler):
        cluster = LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
        )
        client = Client(cluster)
        made.append((client, cluster))
        return client, cluster

    monkeypatch.setattr(run_mod, "_connect", connect)
    return made


def test_a_case_failing_every_submission_is_one_worker_lost_row(threads_cluster, tmp_path,
                                                                monkeypatch):  # fmt: skip
    """A case whose task fails on every submission (as a case that kills its worker
    ends in KilledWorker) is submitted MAX_ATTEMPTS times, then recorded as one
    ``worker_lost`` row naming the reason; the other cases run once."""
    write(tmp_path / "corner.csv", CORNER)
    spec = load_spec(write(tmp_path / "s.toml", SWEEP))
    doomed = next(iter(spec.cases())).case_id
    log = tmp_path / "calls.txt"  # the task is pickled by value: it logs to a file
    real = run_mod._execute

    def execute(params, route, obstacles, markers=None):
        with open(log, "a") as f:
            f.write(params.case_id + "\n")
        if params.case_id == doomed:
            raise ConnectionResetError("the worker's connection was lost")
        return real(params, route, obstacles, markers)

    monkeypatch.setattr(run_mod, "_execute", execute)
    outcome = run_campaign(spec, tmp_path / "out")
    calls = log.read_text().split()
    assert calls.count(doomed) == MAX_ATTEMPTS == 3
    assert sorted(calls) == sorted([*(c.case_id for c in spec.cases()), doomed, doomed])
    by = {r["case_id"]: r for r in outcome.rows}
    assert len(by) == 3 and outcome.lost == 0
    assert by[doomed]["status"] == "worker_lost"
    assert "3 submissions" in by[doomed]["error"] and "connection was lost" in by[doomed]["error"]
    assert all(r["status"] == "ok" for k, r in by.items() if k != doomed)
    assert sorted(committed_ids(tmp_path / "out")) == sorted(by)
    # A rerun runs nothing: the lost case is recorded, once.
    again = run_campaign(spec, tmp_path / "out")
    assert again.ran == 0 and again.skipped == 3 and len(log.read_text().split()) == 5


def test_a_transient_failure_is_retried_and_then_runs(threads_cluster, tmp_path, monkeypatch):
    write(tmp_path / "corner.csv", CORNER)
    spec = load_spec(write(tmp_path / "s.toml", SWEEP))
    flaky = next(iter(spec.cases())).case_id
    log = tmp_path / "calls.txt"
    real = run_mod._execute

    def execute(params, route, obstacles, markers=None):
        with open(log, "a") as f:
            f.write(params.case_id + "\n")
        if params.case_id == flaky and log.read_text().split().count(flaky) < MAX_ATTEMPTS:
            raise OSError("connection lost")
        return real(params, route, obstacles, markers)

    monkeypatch.setattr(run_mod, "_execute", execute)
    outcome = run_campaign(spec, tmp_path / "out")
    assert log.read_text().split().count(flaky) == MAX_ATTEMPTS and outcome.ok
    assert sorted(committed_ids(tmp_path / "out")) == sorted(c.case_id for c in spec.cases())


def _fast_rows(log: Path, doomed: str | None = None):
    """An ``_execute`` that logs its case, takes 10 ms of recorded time and fails for
    ``doomed`` (as a case whose worker dies)."""

    def execute(params, route, obstacles, markers=None):
        with open(log, "a") as f:
            f.write(params.case_id + "\n")
        if params.case_id == doomed:
            raise ConnectionResetError("the worker's connection was lost")
        row = run_mod._base_row(params)
        row.update(status="ok", error="", elapsed_s=0.01, worker="")
        return row

    return execute


def _sizes_logged(log: Path, ids: bool = False):
    """An ``_execute_batch`` that logs each batch: its size, or its case ids."""
    real = run_mod._execute_batch

    def execute_batch(params, routes, obstacles, markers=None):
        with open(log, "a") as f:
            f.write((" ".join(p.case_id for p in params) if ids else str(len(params))) + "\n")
        return real(params, routes, obstacles, markers)

    return execute_batch


MANY = 'routes = ["corner.csv"]\n[limits]\naw_max = [{}]\n'.format(
    ", ".join(f"{0.2 + 0.002 * i:.3f}" for i in range(40))
)


def test_short_cases_run_several_to_a_task_and_each_is_committed_once(
    threads_cluster, tmp_path, monkeypatch
):
    """40 cases of 10 ms: the first runs alone (not timed yet), then batches of up to
    MAX_BATCH; the 40 still end as 40 rows, committed once."""
    write(tmp_path / "corner.csv", CORNER)
    spec = load_spec(write(tmp_path / "s.toml", MANY))
    calls, sizes = tmp_path / "calls.txt", tmp_path / "sizes.txt"
    monkeypatch.setattr(run_mod, "_execute", _fast_rows(calls))
    monkeypatch.setattr(run_mod, "_execute_batch", _sizes_logged(sizes))
    outcome = run_campaign(spec, tmp_path / "out")
    ids = sorted(c.case_id for c in spec.cases())
    assert outcome.ok and outcome.ran == 40
    assert sorted(calls.read_text().split()) == ids  # each case run once
    assert sorted(committed_ids(tmp_path / "out")) == ids
    batched = [int(n) for n in sizes.read_text().split()]
    assert batched and max(batched) <= run_mod.MAX_BATCH and max(batched) > 1
    assert sum(batched) < 40  # some ran alone: the first, and the last few
    assert 40 - sum(batched) + len(batched) < 20  # far fewer tasks than cases


def test_a_failed_batch_is_split_and_only_the_failing_case_is_lost(
    threads_cluster, tmp_path, monkeypatch
):
    """A case failing inside a batch takes the batch down once; its cases are submitted
    again alone: the others run to the end, the failing one is submitted MAX_ATTEMPTS
    times in all and recorded as ``worker_lost``."""
    write(tmp_path / "corner.csv", CORNER)
    spec = load_spec(write(tmp_path / "s.toml", MANY))
    doomed = list(spec.cases())[10].case_id  # well after the first, timed case
    calls, sizes = tmp_path / "calls.txt", tmp_path / "sizes.txt"
    monkeypatch.setattr(run_mod, "_execute", _fast_rows(calls, doomed))
    monkeypatch.setattr(run_mod, "_execute_batch", _sizes_logged(sizes, ids=True))
    outcome = run_campaign(spec, tmp_path / "out")
    batches = [line.split() for line in sizes.read_text().splitlines()]
    assert any(doomed in b and len(b) > 1 for b in batches)  # it did fail inside a batch
    runs = calls.read_text().split()
    assert runs.count(doomed) == MAX_ATTEMPTS  # once in its batch, then twice alone
    by = {r["case_id"]: r for r in outcome.rows}
    assert len(by) == 40 and outcome.lost == 0
    assert by[doomed]["status"] == "worker_lost" and "3 submissions" in by[doomed]["error"]
    assert all(r["status"] == "ok" for k, r in by.items() if k != doomed)
    assert sorted(committed_ids(tmp_path / "out")) == sorted(by)


@pytest.mark.parametrize(
    ("times", "left", "workers", "size"),
    [
        ([], 100, 1, 1),  # nothing timed yet: one case
        ([0.025] * 5, 100, 1, run_mod.MAX_BATCH),  # 20 would fit: capped
        ([0.1, 0.1, 0.1], 100, 1, 5),  # 0.5 s / 0.1 s
        ([1.5], 100, 1, 1),  # long cases run alone
        ([0.025] * 5, 12, 1, 6),  # the 12 left shared as two tasks at least
        ([0.025] * 5, 12, 3, 2),  # ... per worker
        ([0.025] * 5, 1, 4, 1),
        ([0.01] * 7 + [1.0], 100, 1, run_mod.MAX_BATCH),  # one slow case: a quartile, not the max
        ([0.01, 0.01, 0.1, 0.1], 100, 1, 5),  # the third quartile, not the median
        ([float("nan"), float("inf"), None, -1.0], 100, 1, 1),  # not times
    ],
)
def test_batch_size(times, left, workers, size):
    b = run_mod._Batcher()
    for t in times:
        b.observe(("r", "casadi"), t)
    assert b.size(("r", "casadi"), left, workers) == size
    assert b.size(("other route", "casadi"), left, workers) == 1  # its own times, none yet


def test_a_batch_holds_one_route_and_method(threads_cluster, tmp_path, monkeypatch):
    """Cases of two routes, one of them slow: the slow route's cases are never batched
    on the fast route's times, and no task mixes the two."""
    write(tmp_path / "corner.csv", CORNER)
    write(tmp_path / "slow.csv", CORNER.replace("C,6,2", "C,7,2"))
    spec = load_spec(
        write(tmp_path / "s.toml", MANY.replace('["corner.csv"]', '["corner.csv", "slow.csv"]'))
    )
    calls, sizes = tmp_path / "calls.txt", tmp_path / "sizes.txt"
    fast = _fast_rows(calls)

    def execute(params, route, obstacles, markers=None):
        row = fast(params, route, obstacles, markers)
        row["elapsed_s"] = 0.6 if params.route == "slow.csv" else 0.01
        return row

    monkeypatch.setattr(run_mod, "_execute", execute)
    monkeypatch.setattr(run_mod, "_execute_batch", _sizes_logged(sizes, ids=True))
    outcome = run_campaign(spec, tmp_path / "out")
    assert outcome.ok and outcome.ran == 80
    batches = [line.split() for line in sizes.read_text().splitlines()]
    routes = {c.case_id: c.route.label for c in spec.cases()}
    assert any(len(b) > 1 for b in batches)
    for b in batches:
        assert len({routes[i] for i in b}) == 1  # one route per task
        assert all(routes[i] != "slow.csv" for i in b)  # 0.6 s cases run alone


def test_a_cancelled_case_is_submitted_again(threads_cluster, tmp_path, monkeypatch):
    """A case's future cancelled under the campaign (a lost scheduler connection, a lost
    input) is retried like any failed submission, not the end of the run."""
    write(tmp_path / "corner.csv", CORNER)
    spec = load_spec(write(tmp_path / "s.toml", SWEEP))
    victim = list(spec.cases())[1].case_id
    calls = tmp_path / "calls.txt"
    fast = _fast_rows(calls)

    def execute(params, route, obstacles, markers=None):
        row = fast(params, route, obstacles, markers)
        if params.case_id == victim and calls.read_text().split().count(victim) == 1:
            from distributed import Future, default_client

            client = default_client()  # the campaign's own (an in-process cluster)
            mine = [k for k in client.futures if str(k).startswith(f"case-{victim}-")]
            client.cancel([Future(k, client) for k in mine])
            (tmp_path / "cancelled.txt").write_text(str(len(mine)))
            time.sleep(0.5)  # the cancellation reaches the client before this returns
        return row

    monkeypatch.setattr(run_mod, "_execute", execute)
    outcome = run_campaign(spec, tmp_path / "out")
    assert (tmp_path / "cancelled.txt").read_text() == "1"  # its one future, cancelled
    assert outcome.ok and outcome.lost == 0
    assert calls.read_text().split().count(victim) == 2  # cancelled once, then run
    assert sorted(committed_ids(tmp_path / "out")) == sorted(c.case_id for c in spec.cases())


def test_cases_are_fed_a_few_tasks_per_worker(threads_cluster, tmp_path, monkeypatch):
    """The client keeps at most QUEUED_PER_WORKER tasks per worker in flight (2 at
    least), not the whole spec: counted as tasks submitted minus cases run."""
    write(tmp_path / "corner.csv", CORNER)
    spec = load_spec(write(tmp_path / "s.toml", MANY))
    calls = tmp_path / "calls.txt"
    fast = _fast_rows(calls)
    submitted: list[int] = []
    seen: list[int] = []

    def execute(params, route, obstacles, markers=None):
        time.sleep(0.005)
        return fast(params, route, obstacles, markers)

    def one_at_a_time(self, group, left, workers):  # each task one case: easy to count
        return 1

    import distributed

    orig = distributed.Client.submit

    def counting(self, func, *args, **kwargs):
        if str(kwargs.get("key", "")).startswith("case-"):
            ran = len(calls.read_text().split()) if calls.exists() else 0
            submitted.append(1)
            seen.append(len(submitted) - ran)
        return orig(self, func, *args, **kwargs)

    monkeypatch.setattr(run_mod, "_execute", execute)
    monkeypatch.setattr(run_mod._Batcher, "size", one_at_a_time)
    monkeypatch.setattr(distributed.Client, "submit", counting)
    outcome = run_campaign(spec, tmp_path / "out")
    assert outcome.ok and len(submitted) == 40
    assert max(seen) <= max(2, run_mod.QUEUED_PER_WORKER * 1)  # one worker


def test_a_cluster_without_workers_stops_after_the_timeout(tmp_path, monkeypatch):
    """No worker ever: the run stops after NO_WORKER_TIMEOUT_S with every case lost for
    this run (a rerun resumes them) and the reason."""
    from distributed import Client, LocalCluster

    def connect(workers, scheduler):
        cluster = LocalCluster(n_workers=0, processes=False, dashboard_address=":0")
        return Client(cluster), cluster

    write(tmp_path / "corner.csv", CORNER)
    spec = load_spec(write(tmp_path / "s.toml", SWEEP))
    monkeypatch.setattr(run_mod, "_connect", connect)
    monkeypatch.setattr(run_mod, "NO_WORKER_TIMEOUT_S", 1.0)
    t0 = time.monotonic()
    outcome = run_campaign(spec, tmp_path / "out")
    assert outcome.ran == 0 and outcome.lost == 3
    assert outcome.lost_reason == "no worker in the cluster for 1 s"
    assert time.monotonic() - t0 < 30


def test_resume_submits_only_the_cases_not_recorded(tmp_path, monkeypatch):
    """The resume's skip: a folder holding some cases' rows gets only the others
    submitted; a folder holding all of them connects to no cluster at all."""
    write(tmp_path / "corner.csv", CORNER)
    spec = load_spec(write(tmp_path / "s.toml", SWEEP))
    cases = list(spec.cases())
    out = tmp_path / "out"
    out.mkdir()
    (out / "parts").mkdir()
    first = run_mod._base_row(cases[0].params())
    first.update(status="ok", error="", elapsed_s=0.0, worker="")
    committer = _Committer(out, set())
    committer.add(first)
    committer.flush()
    submitted: list[list[str]] = []

    class FakeClient:
        def scheduler_info(self):
            return {"workers": {}}

    def submit_all(client, spec, todo, committer, *rest):
        submitted.append([c.case_id for c in todo])
        for c in todo:
            row = run_mod._base_row(c.params())
            row.update(status="ok", error="", elapsed_s=0.0, worker="")
            committer.add(row)
        return len(todo), 0

    monkeypatch.setattr(run_mod, "_connect", lambda w, s: (FakeClient(), None))
    monkeypatch.setattr(run_mod, "_submit_all", submit_all)
    outcome = run_campaign(spec, out)
    assert submitted == [[c.case_id for c in cases[1:]]]
    assert outcome.skipped == 1 and outcome.ran == 2 and outcome.ok
    assert sorted(committed_ids(out)) == sorted(c.case_id for c in cases)

    def no_cluster(workers, scheduler):
        raise AssertionError("a finished campaign needs no cluster")

    monkeypatch.setattr(run_mod, "_connect", no_cluster)
    again = run_campaign(spec, out)
    assert again.skipped == 3 and again.ran == 0 and submitted == [[c.case_id for c in cases[1:]]]


def test_a_row_committed_once_is_never_committed_again(tmp_path):
    (tmp_path / "parts").mkdir()
    committer = _Committer(tmp_path, {"already"})
    row = {"case_id": "x", "route": "r", "method": "casadi", "status": "ok"}
    assert committer.add(dict(row)) is True
    assert committer.add(dict(row)) is False  # a rescheduled case that came back twice
    assert committer.add({**row, "case_id": "already"}) is False
    committer.flush()
    assert [r["case_id"] for r in read_results(tmp_path)] == ["x"]


# ---------------------------------------------------------------------------------------
# Ctrl-C, files and folders
# ---------------------------------------------------------------------------------------


def test_ctrl_c_to_the_process_group_prints_one_line_and_resumes(tmp_path):
    """SIGINT to the whole process group (as a terminal sends it) while the embedded
    cluster's workers run: exit 130, one line on stderr (no worker traceback; before:
    67 lines), a folder a rerun completes with every case once."""
    write(tmp_path / "corner.csv", CORNER)
    spec = write(tmp_path / "track.toml", TRACK12)
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "comfort_planner.cli.campaign", str(spec), "--out", str(out),
            "--workers", "2"]  # fmt: skip
    proc = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        t0 = time.monotonic()
        while not list((out / "parts").glob("part-*.parquet")):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() - t0 < 240
            time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, (stdout, stderr)
    assert stderr.splitlines() == ["campaign: interrupted; rerun the same command to resume"]
    done = len(read_results(out))
    assert 1 <= done < 12
    rerun = subprocess.run(argv, capture_output=True, text=True, timeout=400)
    assert f"{done} already done" in rerun.stdout
    rows = _every_case_once(spec, out)
    assert {r["status"] for r in rows} <= RUN_TO_THE_END, rows
    assert rerun.returncode == _exit_for(rows), rerun.stderr


@contextlib.contextmanager
def _mounted_tmpfs(where: Path, options: str):
    """A tmpfs at ``where`` (root only; the test is skipped where mounting fails)."""
    where.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)],
                          capture_output=True)  # fmt: skip
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


def _no_cluster(monkeypatch):
    def connect(workers, scheduler):
        raise AssertionError("no case may run")

    monkeypatch.setattr(run_mod, "_connect", connect)


def test_a_read_only_results_folder_is_refused_before_any_case_runs(tmp_path, monkeypatch,
                                                                    capsys):  # fmt: skip
    """Even as root (permission bits do not stop root, a read-only mount does): the
    folder is tested by creating a file in it, before the cluster is reached."""
    write(tmp_path / "corner.csv", CORNER)
    spec = write(tmp_path / "s.toml", SWEEP)
    _no_cluster(monkeypatch)
    if os.geteuid() == 0:
        ctx = _mounted_tmpfs(tmp_path / "ro", "ro,size=1m")
    else:
        (tmp_path / "ro").mkdir()
        (tmp_path / "ro").chmod(0o555)
        ctx = contextlib.nullcontext(tmp_path / "ro")
    with ctx as ro:
        for out in (ro, ro / "new"):  # the folder itself, or one to create inside it
            code = main([str(spec), "--out", str(out), "-q"])
            err = capsys.readouterr().err
            assert code == 2 and len(err.strip().splitlines()) == 1, err
            assert str(ro) in err and "cannot create files" in err
        with pytest.raises(OutputError, match="cannot create files"):
            run_campaign(load_spec(spec), ro)


def test_a_full_disk_names_the_file(tmp_path, monkeypatch, capsys):
    """pyarrow's 'Error writing bytes to file ... [errno 28]' names no file; the campaign
    names the part it was writing."""
    from comfort_planner.app.campaign import results

    (tmp_path / "parts").mkdir()
    committer = _Committer(tmp_path, set())
    committer.add({"case_id": "x", "route": "r", "method": "casadi", "status": "ok"})

    def full(table, where):
        raise OSError("Error writing bytes to file. Detail: [errno 28] No space left on device")

    monkeypatch.setattr(pq, "write_table", full)
    with pytest.raises(OutputError) as err:
        committer.flush()
    msg = str(err.value)
    assert "parts/part-" in msg and msg.endswith("No space left on device")
    assert not list((tmp_path / "parts").iterdir())  # no temporary file left behind
    assert results  # the module under test


def test_a_full_tmpfs_is_one_line_naming_the_file(tmp_path, capsys):
    """A real full disk: the results folder on a 96 KiB tmpfs. The run stops with one
    line naming the file it could not write; what was committed stays readable."""
    write(tmp_path / "corner.csv", CORNER)
    spec = write(tmp_path / "s.toml", SWEEP)
    with _mounted_tmpfs(tmp_path / "small", "size=96k") as small:
        ballast = small / "ballast"
        ballast.write_bytes(b"\0" * (96 * 1024 - 16 * 1024))  # 16 KiB left
        code = main([str(spec), "--out", str(small / "out"), "--workers", "1", "-q"])
        err = capsys.readouterr().err
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert "No space left on device" in err and str(small / "out") in err
        with contextlib.suppress(SpecError):
            read_results(small / "out")  # the committed parts are whole
        leftovers = [p for p in (small / "out").rglob("*.tmp")]
        assert leftovers == []


def test_a_foreign_parquet_part_is_refused_with_its_name(tmp_path, monkeypatch, capsys):
    write(tmp_path / "corner.csv", CORNER)
    spec = write(tmp_path / "s.toml", SWEEP)
    parts = tmp_path / "out" / "parts"
    parts.mkdir(parents=True)
    pq.write_table(pa.table({"case_id": ["x"], "speed": [1.0]}), parts / "part-foreign.parquet")
    _no_cluster(monkeypatch)
    code = main([str(spec), "--out", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "part-foreign.parquet" in err and "not a results part" in err
    with pytest.raises(SpecError, match="part-foreign.parquet"):
        read_results(tmp_path / "out")


def test_rows_are_committed_every_n_rows_or_every_second(tmp_path, monkeypatch):
    (tmp_path / "parts").mkdir()

    def row(i):
        return {"case_id": f"c{i}", "route": "r", "method": "casadi", "status": "ok"}

    def parts():
        return len(list((tmp_path / "parts").glob("part-*.parquet")))

    by_count = _Committer(tmp_path, set(), every_s=1e9, every_n=3)
    by_count.add(row(0))
    by_count.add(row(1))
    assert parts() == 0 and by_count.committed == 0
    by_count.add(row(2))  # the third row: a part
    assert parts() == 1 and by_count.committed == 3
    clock = [1000.0]
    monkeypatch.setattr(time, "monotonic", lambda: clock[0])
    by_time = _Committer(tmp_path, set(), every_s=1.0, every_n=10**6)
    by_time.add(row(10))
    assert parts() == 1
    clock[0] += 1.0  # exactly a second later: a part
    by_time.add(row(11))
    assert parts() == 2 and by_time.committed == 2
