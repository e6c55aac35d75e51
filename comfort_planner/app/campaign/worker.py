"""Set-up of the embedded cluster's worker processes (a Dask preload module).

The terminal sends Ctrl-C (SIGINT) to the whole process group: the campaign's process
handles it (cancels, commits, closes the cluster); a worker that took it too would die
printing a traceback. Each worker therefore ignores SIGINT; the cluster's own shutdown
stops it.
"""

from __future__ import annotations

import contextlib
import signal

__all__ = ["dask_setup"]


def dask_setup(worker) -> None:
    """Called by Dask in each worker process as it starts: ignore SIGINT there.

    Parameters
    ----------
    worker : distributed.Worker
        The starting worker (unused).
    """
    with contextlib.suppress(ValueError):  # not the main thread: inherited SIG_IGN holds
        signal.signal(signal.SIGINT, signal.SIG_IGN)
