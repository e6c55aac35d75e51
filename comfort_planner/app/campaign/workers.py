"""The campaign's Dask workers: glibc's allocator left adaptive, no stack profiler.

A case costs about a third more CPU on a Dask worker than in a bare loop of
:func:`~comfort_planner.app.pipeline.run_case`, and not because of Dask's scheduling
(1–2 ms per task). Two settings of a default ``LocalCluster`` cause it:

* The nanny starts every worker with ``MALLOC_TRIM_THRESHOLD_=65536``
  (``distributed.nanny.pre-spawn-environ``). Setting any of glibc's trim or mmap
  parameters switches off its *dynamic* mmap threshold, so every block over 128 KiB —
  the numpy temporaries of the path evaluation, the verification and the after-solve
  check, IPOPT's and MUMPS's work arrays — is mmapped and unmapped again, and the heap is
  trimmed at 64 KiB: each case re-faults its pages (measured on A–L-size cases: ~2850
  minor faults, ~10 ms system time and +13 ms CPU per case, ×1.5; reproduced without
  Dask). The nanny also writes the variable into the *client's* ``os.environ``, so every
  process the campaign's process starts later inherits it.
* The worker samples the task thread's stack every 10 ms for the dashboard's profile
  page (~3–4 ms CPU per case).

:func:`local_cluster_config` is the ``dask.config`` under which the campaign starts its
own ``LocalCluster`` (the variable unset, the profiler off), and
:class:`CampaignWorkerPlugin`, registered on every cluster the campaign runs on (its own
or one given by address, whose workers were started by someone else), calls
:func:`relax_malloc_trim` on every worker, present and future, and stops its profiler.

The module is also the embedded cluster's Dask *preload*: the terminal sends Ctrl-C
(SIGINT) to the whole process group; the campaign's process handles it (cancels, commits,
closes the cluster), a worker that took it too would die printing a traceback, so
:func:`dask_setup` makes each worker ignore SIGINT as it starts (also one the nanny
restarts after a crash); the cluster's own shutdown stops it.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import signal

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["CampaignWorkerPlugin", "dask_setup", "local_cluster_config", "relax_malloc_trim"]

#: glibc's ``mallopt`` parameters (``<malloc.h>``).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3

#: Freed memory kept at the top of the heap before it is returned to the system, bytes.
TRIM_THRESHOLD = 128 << 20

#: Blocks at least this large are mmapped, bytes (glibc's largest allowed value on
#: 64-bit systems, where its dynamic threshold would also end up for our work arrays).
MMAP_THRESHOLD = 32 << 20


def relax_malloc_trim() -> bool:
    """Let glibc keep freed memory for reuse in this process.

    Sets the trim threshold to :data:`TRIM_THRESHOLD` and the mmap threshold to
    :data:`MMAP_THRESHOLD` (``mallopt``), which undoes what ``MALLOC_TRIM_THRESHOLD_=65536``
    did at start-up. A worker then keeps up to 128 MiB of freed heap for the next case.

    Returns
    -------
    bool
        ``True`` if both were set; ``False`` where the C library is not glibc (musl,
        macOS: there the environment variable has no effect either).
    """
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD)) and bool(
        mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)
    )


def local_cluster_config() -> dict:
    """The ``dask.config.set`` mapping the campaign's own ``LocalCluster`` starts under.

    ``MALLOC_TRIM_THRESHOLD_`` is dropped from the nanny's pre-spawn environment (None
    unsets a key there), and the workers' statistical profiler is off (the dashboard's
    profile page stays empty).
    """
    return {
        "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
        "distributed.worker.profile.enabled": False,
    }


class CampaignWorkerPlugin(WorkerPlugin):
    """On setup (every worker, present and future): :func:`relax_malloc_trim`, and the
    ``profile`` and ``profile-cycle`` periodic callbacks stopped."""

    name = "comfort-planner-campaign-worker"

    def setup(self, worker) -> None:
        """Adjust ``worker``'s process.

        Parameters
        ----------
        worker : distributed.Worker
            The worker being set up.
        """
        relax_malloc_trim()
        for key in ("profile", "profile-cycle"):
            callback = worker.periodic_callbacks.get(key)
            if callback is not None:
                callback.stop()


def dask_setup(worker) -> None:
    """Called by Dask in each worker process as it starts (preload): ignore SIGINT there.

    Parameters
    ----------
    worker : distributed.Worker
        The starting worker (unused).
    """
    with contextlib.suppress(ValueError):  # not the main thread: inherited SIG_IGN holds
        signal.signal(signal.SIGINT, signal.SIG_IGN)
