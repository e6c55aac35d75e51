"""Running a campaign's cases on Dask (an embedded LocalCluster or any cluster by address).

:func:`run_campaign` skips the cases already recorded in the folder, submits the rest,
commits rows as they finish and writes the merged results and ``summary.png``.

What a dying worker cannot take with it
---------------------------------------
* Every input a case needs (its route's text, the obstacle map, the markers) reaches
  the workers as the result of a task that returns it (:func:`_same`), not as
  scattered data: the task's arguments stay with the scheduler, so a result lost with
  its worker is computed again — scattered data is gone with the last worker holding
  it, and every case depending on it was cancelled ("already forgotten").
* A case whose worker dies is rescheduled by Dask (up to its ``allowed-failures``, 3);
  if it still ends in an error (``KilledWorker``, a cancelled input, a lost
  connection), the client submits it again, up to :data:`MAX_ATTEMPTS` times in all;
  then it is recorded as a ``worker_lost`` row with the reason. Every case of the spec
  ends as exactly one row: a committed case is never committed again.
* Short cases run several to a task (:class:`_Batcher`: about :data:`BATCH_TARGET_S`
  of work each), since Dask's own cost per task would otherwise rival a 25 ms planning
  case. A task that fails, or whose future is cancelled, has each of its cases submitted
  again alone (its attempts counted), so a case that kills its worker takes only itself
  down after that.
* With no worker in the cluster for :data:`NO_WORKER_TIMEOUT_S`, the run stops; the
  cases not finished are reported as lost and a rerun resumes them.
* The output folder is checked before any case runs by creating a file in it (a
  read-only or full file system is refused up front, for root too); a write that fails
  later (a full disk) names its file.
* Ctrl-C: the embedded cluster's workers ignore SIGINT (the terminal sends it to the
  whole process group; their tracebacks would flood the terminal), the client cancels
  what is pending and closes the cluster, what finished is committed.
"""

from __future__ import annotations

import contextlib
import os
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from comfort_planner.app.campaign.results import (
    COMPACT_PARTS,
    _Committer,
    _write_results,
    check_writable,
    compact_parts,
    read_results,
)
from comfort_planner.app.campaign.spec import (
    _TRACK_METRICS,
    COLUMNS,
    LIMIT_FIELDS,
    Spec,
    _markers,
    _Params,
    _route_arg,
)
from comfort_planner.app.pipeline import (
    CaseResult,
    Status,
    run_case,
)
from comfort_planner.errors import SpecError

__all__ = [
    "CampaignOutcome",
    "run_campaign",
    "MAX_ATTEMPTS",
    "NO_WORKER_TIMEOUT_S",
    "MAX_BATCH",
    "BATCH_TARGET_S",
    "QUEUED_PER_WORKER",
]

#: Submissions of one case from the client (each one rescheduled by Dask itself up to
#: its ``distributed.scheduler.allowed-failures`` times when a worker dies running it)
#: before the case is recorded as a ``worker_lost`` row.
MAX_ATTEMPTS = 3
#: With no worker in the cluster for this long (s), the run stops; the unfinished cases
#: are lost for this run and resumed by the next.
NO_WORKER_TIMEOUT_S = 120.0
#: Tasks kept queued per worker: one running, one waiting, one in transit.
QUEUED_PER_WORKER = 3
#: Cases of one task at most.
MAX_BATCH = 16
#: The wall time a task of several cases aims at, s. Dask costs about 10 ms of the
#: campaign process's CPU (scheduler and client) and 2 ms of the worker's per task,
#: whatever the task: a planning case of 25 ms run alone pays that again and again,
#: and on a machine of few cores the scheduler's share is taken from the workers. Half
#: a second makes it ~2 %; what a lost worker or Ctrl-C takes is at most that much work.
BATCH_TARGET_S = 0.5


def _same(value):
    """The task that holds a case input (see the module notes): returns its argument."""
    return value


def _execute(params: _Params, route, obstacles, markers=None) -> dict:
    """Run one case on a worker; never raises (a failure is a row)."""
    worker = ""
    with contextlib.suppress(Exception):
        from distributed import get_worker

        worker = get_worker().address
    t0 = time.perf_counter()
    try:
        result = run_case(params.case(route, obstacles, markers))
        row = result_row(params, result)
    except Exception as exc:  # noqa: BLE001 - the campaign goes on; the row says why
        row = _base_row(params)
        row["status"] = Status.PLANNER_FAILED.value
        row["error"] = f"{params.route}: unexpected {type(exc).__name__}: {exc}"
        row["elapsed_s"] = time.perf_counter() - t0
    row["worker"] = worker
    return row


def _base_row(params: _Params) -> dict[str, Any]:
    row: dict[str, Any] = {name: None for name, _ in COLUMNS}
    row.update(case_id=params.case_id, route=params.route, method=params.method)
    for name in LIMIT_FIELDS:
        row[name] = float(getattr(params.limits, name))
    if params.track is not None:
        t = params.track
        row["controller"] = t["controller"]
        row["navigation"] = t.get("navigation", "odometry")
        row["init_xe"], row["init_ye"], row["init_theta_e"] = (float(v) for v in t["init_error"])
        row["seed"] = int(t["seed"])
    return row


def result_row(params: _Params, result: CaseResult) -> dict[str, Any]:
    """The results-table row of one case."""
    row = _base_row(params)
    row["status"] = result.status.value
    row["error"] = result.error
    row["elapsed_s"] = result.elapsed_s
    traj = result.trajectory
    if traj is not None:
        row["trip_time_s"] = float(traj.duration)
        row["planning_time_s"] = float(traj.planning_time_s)
        row["length_m"] = float(traj.length)
    if result.report is not None:
        row["worst_segment_a_w"] = float(result.report["worst_segment_a_w"])
    if result.verification is not None:
        row["verified"] = bool(result.verification.ok)
    if result.clearance is not None:
        row["min_clearance_m"] = float(min(s.min_clearance_m for s in result.clearance.segments))
    if result.tracking is not None:
        first = getattr(result.tracking, "results", (result.tracking,))[0]
        row["settle_time_s"] = first.settle_time_s
        if first.metrics is not None:
            m = first.metrics.as_dict()
            for key in _TRACK_METRICS:
                row[key] = m[key]
        worst = first.worst_segment  # tracked a_w per segment, the judged ones
        if worst is not None:
            row["tracked_worst_segment"] = worst.name
            row["tracked_worst_segment_a_w"] = float(worst.a_w)
            row["tracked_worst_segment_planned"] = float(worst.planned_a_w)
            row["tracked_segments_over"] = sum(1 for s in first.segments if not s.ok)
        row["true_error_after_settling_m"] = first.truth_settling().true_error_after_entry_m
        nav = first.navigation_status()  # the navigation integrity (issue 24)
        if nav.monitored:
            row["nav_state"] = nav.worst.label
            row["nav_degraded_at_s"] = nav.degraded_at_s
            row["nav_reason"] = nav.reason
    cert = result.certification
    if cert is not None:
        row["certified"] = bool(cert.ok)
        row["certification_cost"] = cert.trip_time_cost if cert.ok else None
        row["certification_iterations"] = cert.iterations
        row["open_loop_tracked_worst_a_w"] = float(cert.worst("open_loop").max())
    return row


@dataclass(frozen=True)
class CampaignOutcome:
    """What :func:`run_campaign` did.

    Attributes
    ----------
    rows : list of dict
        One row per case of the spec that has a result, in spec order.
    total : int
        Cases in the spec.
    ran : int
        Cases run (and committed) by this call.
    skipped : int
        Cases already recorded in the output folder, not run again.
    lost : int
        Cases that neither finished nor were recorded (workers lost them repeatedly, or
        the run was interrupted); a rerun resumes them.
    lost_reason : str
        Why the first lost case was lost (the task's exception), "" if none.
    interrupted : bool
        Stopped by Ctrl-C.
    elapsed_s : float
        Wall time, s.
    workers : int
        Workers the cases ran on (0 if none were needed).
    """

    rows: list[dict]
    total: int
    ran: int
    skipped: int
    lost: int
    lost_reason: str
    interrupted: bool
    elapsed_s: float
    workers: int

    @property
    def ok(self) -> bool:
        """Every case of the spec finished with status ``ok``."""
        return (
            not self.interrupted
            and len(self.rows) == self.total
            and all(r["status"] == Status.OK.value for r in self.rows)
        )

    def counts(self) -> dict[str, int]:
        """Rows per status, in :class:`Status` order (statuses with rows only)."""
        out = {}
        for s in Status:
            n = sum(r["status"] == s.value for r in self.rows)
            if n:
                out[s.value] = n
        return out


class _Lock:
    """An exclusive lock on the output folder (two campaigns never write one folder)."""

    def __init__(self, out: Path):
        import fcntl

        self.f = open(out / ".lock", "w")  # noqa: SIM115 - held for the whole run
        try:
            fcntl.flock(self.f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.f.close()
            raise SpecError(f"{out}: another campaign is writing this folder") from None

    def release(self) -> None:
        self.f.close()


def run_campaign(
    spec: Spec,
    out: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, int], None] | None = None,
) -> CampaignOutcome:
    """Run the spec's cases not yet recorded in ``out`` and merge all results.

    Parameters
    ----------
    spec : Spec
        The validated spec.
    out : str or os.PathLike
        Output folder: ``parts/`` (committed rows), ``results.parquet``,
        ``results.csv``, ``summary.png``. Created if missing.
    workers : int, optional
        Worker processes of the embedded ``LocalCluster`` (default: the core count).
    scheduler : str, optional
        ``tcp://HOST:PORT`` of an existing Dask scheduler to run on instead.
    progress : callable, optional
        ``progress(done, total, failed)`` after each finished case (``done`` counts the
        skipped cases too).

    Returns
    -------
    CampaignOutcome

    Raises
    ------
    SpecError
        If the scheduler cannot be reached or another campaign holds the folder (nothing
        is written then).
    """
    t0 = time.perf_counter()
    out = Path(out)
    cases = list(spec.cases())
    ids = [c.case_id for c in cases]
    if out.exists() and not out.is_dir():
        raise SpecError(f"{out}: exists and is not a folder")
    check_writable(out)  # creates it; a read-only or full file system: refused, nothing run
    lock = None
    if out.is_dir():
        lock = _Lock(out)
    try:
        done_rows, todo = _resume(cases, out)
        done = {r["case_id"] for r in done_rows}
        skipped = len(cases) - len(todo)
        ran, lost, interrupted, n_workers = 0, 0, False, 0
        lost_reasons: list[str] = []
        if todo:
            client, cluster = _connect(workers, scheduler)
            try:
                if lock is None:
                    out.mkdir(parents=True, exist_ok=True)
                    lock = _Lock(out)
                (out / "parts").mkdir(exist_ok=True)
                _clean_temporaries(out)
                n_workers = len(client.scheduler_info().get("workers", {}))
                committer = _Committer(out, done)
                wanted = set(ids)
                failed = sum(
                    r["status"] != Status.OK.value for r in done_rows if r["case_id"] in wanted
                )
                try:
                    ran, failed = _submit_all(
                        client,
                        spec,
                        todo,
                        committer,
                        skipped,
                        len(cases),
                        failed,
                        progress,
                        lost_reasons,
                    )
                except KeyboardInterrupt:
                    interrupted = True
                finally:
                    committer.flush()
                    ran = committer.committed
            finally:
                _close(client, cluster)
            lost = len(todo) - ran
        else:
            out.mkdir(parents=True, exist_ok=True)
            if lock is None:
                lock = _Lock(out)
        committed = read_results(out)
        if not interrupted and len(list((out / "parts").glob("part-*.parquet"))) > COMPACT_PARTS:
            compact_parts(out, committed)
        by_id = {r["case_id"]: r for r in committed}
        rows = [by_id[i] for i in ids if i in by_id]
        _write_results(out, rows, spec)
        return CampaignOutcome(
            rows=rows,
            total=len(cases),
            ran=ran,
            skipped=skipped,
            lost=lost,
            lost_reason=lost_reasons[0] if lost_reasons else "",
            interrupted=interrupted,
            elapsed_s=time.perf_counter() - t0,
            workers=n_workers,
        )
    finally:
        if lock is not None:
            lock.release()


def _resume(cases: list, out: Path) -> tuple[list[dict], list]:
    """The rows already committed in ``out`` and the cases of ``cases`` not among them
    (in spec order): a resumed campaign runs only those."""
    done_rows = read_results(out) if out.is_dir() else []
    done = {r["case_id"] for r in done_rows}
    return done_rows, [c for c in cases if c.case_id not in done]


def _connect(workers: int | None, scheduler: str | None):
    import logging

    from distributed import Client, LocalCluster

    # The campaign reports what matters (failed and lost cases) itself; Dask's own log
    # lines (a rescheduled key after a worker died, ...) would only break the output.
    # Importing distributed has configured its loggers; quieten each of them.
    names = [n for n in logging.root.manager.loggerDict if n.startswith(("distributed", "tornado"))]
    for name in ("distributed", "tornado", *names):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="15s")
        except (OSError, TimeoutError, ValueError) as exc:
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise SpecError(f"cannot reach the Dask scheduler at {scheduler}: {reason}") from None
        try:
            client.wait_for_workers(1, timeout=60)
        except (OSError, TimeoutError) as exc:
            client.close()
            raise SpecError(f"the Dask scheduler at {scheduler} has no workers") from exc
        _adjust_workers(client)
        return client, None
    import dask

    from comfort_planner.app.campaign.workers import local_cluster_config

    n = workers or os.cpu_count() or 1
    # workers.py: allocator, profiler; SIGINT ignored by the workers started now
    with dask.config.set(local_cluster_config()), _sigint_ignored():
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",  # scheduler, workers and their HTTP endpoints: this machine only
            dashboard_address="127.0.0.1:0",
            silence_logs=logging.CRITICAL,
            preload=["comfort_planner.app.campaign.workers"],  # and by those restarted later
        )
    client = Client(cluster)
    _adjust_workers(client)
    return client, cluster


def _adjust_workers(client) -> None:
    """Every worker of ``client``'s cluster, present and future, set up for cases
    (:class:`~comfort_planner.app.campaign.workers.CampaignWorkerPlugin`)."""
    from comfort_planner.app.campaign.workers import CampaignWorkerPlugin

    client.register_plugin(CampaignWorkerPlugin())


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored in this process while the block runs (main thread only)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _close(client, cluster) -> None:
    import logging

    # Closing after Ctrl-C or a lost worker: whatever Dask would log about it is noise.
    for name in [n for n in logging.root.manager.loggerDict if n.startswith("distributed")]:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    with contextlib.suppress(Exception):
        client.close(timeout=10)
    if cluster is not None:
        with contextlib.suppress(Exception), _sigint_ignored():
            cluster.close(timeout=10)


def _clean_temporaries(out: Path) -> None:
    """Remove temporary files a killed run left (never a committed part)."""
    leftovers = [*(out / "parts").glob(".part-*.tmp"), *out.glob(".results.*.tmp"),
                 *out.glob(".summary.png.*.tmp")]  # fmt: skip
    for p in leftovers:
        with contextlib.suppress(OSError):
            p.unlink()


def _submit_all(client, spec, todo, committer, skipped, total, failed, progress, lost_reasons):
    """Run ``todo`` on ``client``'s cluster, committing each row as it arrives.

    Cases are submitted as they are needed (a few tasks queued per worker), in batches of
    one route and method sized by :class:`_Batcher`; a batch that fails is split and its
    cases are submitted again one by one, so a case that kills its worker takes its batch
    down once and then only itself.
    """
    import itertools
    from collections import deque

    from distributed import as_completed

    from comfort_planner.verification.obstacles import load_obstacles

    # Each input goes to the cluster once, as a task's argument (see the module notes).
    token = uuid.uuid4().hex[:8]

    def hold(value, name):
        return client.submit(_same, value, key=f"input-{name}-{token}", pure=False)

    routes = {}
    for c in todo:
        if c.route.label not in routes:
            routes[c.route.label] = hold(_route_arg(c.route), f"route-{len(routes)}")
    obstacles = None
    if spec.obstacles is not None:
        obstacles = hold(load_obstacles(spec.obstacles), "obstacles")
    markers = _markers(spec)
    if markers is not None:
        markers = hold(markers, "markers")
    attempts: dict[str, int] = {}
    pending: dict = {}  # future -> the cases it runs
    fresh, again = deque(todo), deque()  # never submitted; to submit alone after a failure
    batcher = _Batcher()
    serial = itertools.count()
    # as_completed: bound to these futures' client; a cancelled or erred future comes
    # out as finished (its result() raises, and the case is retried), a lost one when it
    # has been computed again.
    ac = as_completed()

    def submit(cases):
        for case in cases:
            attempts[case.case_id] = attempts.get(case.case_id, 0) + 1
        key = f"case-{cases[0].case_id}-{next(serial)}-{token}"
        if len(cases) == 1:
            args = (_execute, cases[0].params(), routes[cases[0].route.label])
        else:
            args = (_execute_batch, tuple(c.params() for c in cases),
                    tuple(routes[c.route.label] for c in cases))  # fmt: skip
        fut = client.submit(*args, obstacles, markers, key=key, pure=False)
        pending[fut] = cases
        ac.add(fut)

    def top_up(workers):
        queued = max(2, QUEUED_PER_WORKER * workers)  # keeps every worker busy
        while (fresh or again) and len(pending) < queued:
            if again:
                submit([again.popleft()])
                continue
            group = _group(fresh[0])
            n = batcher.size(group, len(fresh), workers)
            cases = [fresh.popleft()]
            while fresh and len(cases) < n and _group(fresh[0]) == group:
                cases.append(fresh.popleft())
            submit(cases)

    ran, done = 0, skipped
    if progress is not None:
        progress(done, total, failed)
    watch = _Watchdog(client)
    try:
        while fresh or again or pending:
            top_up(watch.workers())
            finished = ac.next_batch(block=False)
            if not finished:
                if watch.idle_too_long():
                    if not lost_reasons:
                        idle = f"no worker in the cluster for {NO_WORKER_TIMEOUT_S:g} s"
                        lost_reasons.append(idle)
                    break
                time.sleep(0.05)
                continue
            for fut in finished:
                cases = pending.pop(fut)
                rows = []
                try:
                    got = fut.result()
                    rows = got if isinstance(got, list) else [got]
                except Exception as exc:  # noqa: BLE001 - KilledWorker, cancelled input, ...
                    reason = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
                    for case in cases:
                        if attempts[case.case_id] < MAX_ATTEMPTS:
                            again.append(case)
                        else:
                            rows.append(_lost_row(case.params(), attempts[case.case_id], reason))
                finally:
                    fut.release()
                for row in rows:
                    batcher.observe(_group(cases[0]), row.get("elapsed_s"))
                    if committer.add(row):
                        ran += 1
                        done += 1
                        failed += row["status"] != Status.OK.value
                        if progress is not None:
                            progress(done, total, failed)
    except BaseException:
        with contextlib.suppress(Exception):
            client.cancel(list(pending))
        raise
    with contextlib.suppress(Exception):
        client.cancel(list(pending))
    return ran, failed


def _execute_batch(params: tuple, routes: tuple, obstacles, markers=None) -> list[dict]:
    """Run several cases on a worker, one after the other (:func:`_execute` each)."""
    return [_execute(p, r, obstacles, markers) for p, r in zip(params, routes, strict=True)]


def _group(case) -> tuple[str, str]:
    """Cases expected to take alike long: one route, one method (the spec's tracking
    options are the same for all its cases)."""
    return case.route.label, case.method


class _Batcher:
    """How many cases of one group (:func:`_group`) the next task runs: one until cases of
    the group have been timed, then as many as fit in :data:`BATCH_TARGET_S` at the
    third quartile of the group's last 32 case times (at most :data:`MAX_BATCH`), and
    never so many that the cases left cannot be shared among the workers (two tasks each
    at least)."""

    def __init__(self) -> None:
        self.times: dict[tuple, list[float]] = {}

    def observe(self, group: tuple, elapsed_s) -> None:
        """Record one finished case's wall time, s (None and non-finite values ignored)."""
        if isinstance(elapsed_s, (int, float)) and 0.0 <= elapsed_s < float("inf"):
            self.times[group] = [*self.times.get(group, [])[-31:], float(elapsed_s)]

    def size(self, group: tuple, left: int, workers: int) -> int:
        """Cases of ``group`` for the next task, with ``left`` cases not yet submitted."""
        times = sorted(self.times.get(group, ()))
        if not times:
            return 1
        typical = times[(3 * len(times)) // 4]
        fit = int(BATCH_TARGET_S / typical) if typical > 0 else MAX_BATCH
        share = left // (2 * max(workers, 1))
        return max(1, min(fit, MAX_BATCH, share, left))


def _lost_row(params: _Params, attempts: int, reason: str) -> dict:
    """The row of a case whose worker died every time it ran."""
    row = _base_row(params)
    row["status"] = Status.WORKER_LOST.value
    row["error"] = (
        f"{params.route}: the worker running it died on each of {attempts} submissions "
        f"(last: {reason[:300]})"
    )
    row["worker"] = ""
    return row


class _Watchdog:
    """Counts the cluster's workers (every ``every_s``) and notices a cluster left without
    any for :data:`NO_WORKER_TIMEOUT_S`."""

    def __init__(self, client, every_s: float = 2.0):
        self.client, self.every_s = client, every_s
        self.checked = -float("inf")
        self.since: float | None = None
        self.count = 0

    def workers(self) -> int:
        """The workers in the cluster, as last counted (counted again every ``every_s``)."""
        now = time.monotonic()
        if now - self.checked >= self.every_s:
            self.checked = now
            try:
                self.count = len(self.client.scheduler_info().get("workers", {}))
            except Exception:  # noqa: BLE001 - a scheduler that does not answer has none
                self.count = 0
            if self.count:
                self.since = None
            elif self.since is None:
                self.since = now
        return self.count

    def idle_too_long(self) -> bool:
        """No worker for :data:`NO_WORKER_TIMEOUT_S`."""
        self.workers()
        return self.since is not None and time.monotonic() - self.since >= NO_WORKER_TIMEOUT_S
