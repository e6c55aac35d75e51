"""A ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1 for the campaign tests:
started as subprocesses in their own sessions, so a test can kill a worker (and its
nanny) with one signal to its process group, as an operator or the OOM killer would."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

DASK = [sys.executable, "-c", "import sys; from dask.__main__ import main; sys.exit(main())"]


def start(args: list[str], log) -> subprocess.Popen:
    """Start ``dask ARGS`` in a new session, its output to ``log``."""
    return subprocess.Popen(
        DASK + args, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
    )


def stop(proc: subprocess.Popen) -> None:
    """Kill ``proc``'s whole process group (the worker and its nanny) if it still runs."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


def scheduler(folder: Path, log) -> tuple[subprocess.Popen, str, Path]:
    """A scheduler on 127.0.0.1 (any port): its process, address and scheduler file."""
    sched_file = folder / "scheduler.json"
    proc = start(
        ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
         "--scheduler-file", str(sched_file)],
        log,
    )  # fmt: skip
    t0 = time.monotonic()
    while not sched_file.exists() or not sched_file.read_text().strip():
        if time.monotonic() - t0 > 60:
            raise RuntimeError("dask scheduler did not start")
        time.sleep(0.2)
    return proc, json.loads(sched_file.read_text())["address"], sched_file


def worker_args(sched_file: Path) -> list[str]:
    """``dask worker`` arguments: one single-threaded worker process with its nanny."""
    return ["worker", "--scheduler-file", str(sched_file), "--nworkers", "1", "--nthreads",
            "1", "--no-dashboard", "--host", "127.0.0.1"]  # fmt: skip


def workers(address: str) -> set[str]:
    """Addresses of the workers the scheduler knows now."""
    from distributed import Client

    with Client(address, timeout="20s") as c:
        return set(c.scheduler_info()["workers"])


def wait_workers(address: str, n: int, timeout: float = 60.0) -> None:
    """Block until the scheduler has at least ``n`` workers."""
    from distributed import Client

    with Client(address, timeout="20s") as c:
        c.wait_for_workers(n, timeout=timeout)


def busy(address: str) -> set[str]:
    """Workers processing a task right now."""
    from distributed import Client

    with Client(address, timeout="20s") as c:
        return {w for w, keys in c.processing().items() if keys}
