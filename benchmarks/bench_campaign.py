"""Campaign throughput: Dask with 1 and 2 workers, a bare in-process loop, a shell loop.

    python benchmarks/bench_campaign.py [--cases-per-route N] [--track]

The same cases (the example routes × N values of aw_max, CasADi) are run these ways in
one process run:

1. a bare in-process loop of :func:`comfort_planner.run_case` (the floor: no Dask), twice
   (before and after the 1-worker runs; the better one is the floor);
2. ``run_campaign`` on a ``LocalCluster`` of 1 worker process started as the campaign
   starts its own (``comfort_planner.app.campaign.workers``), short cases batched;
3. the same with one case per task (``MAX_BATCH = 1``: the submission before batching);
4. one case per task on a default ``LocalCluster`` without the campaign's worker plugin
   (the code before issue 25: ``MALLOC_TRIM_THRESHOLD_`` set, the stack profiler on);
5. as 2. with 2 worker processes;
6. a shell-style loop of ``plan`` processes, one per case (what the issue replaced).

Steady state on both sides: the bare loops follow an untimed one, and each cluster runs
the spec once untimed before its two timed campaigns (a fresh worker process pays
deferred imports, IPOPT's plugin and its caches once, reported apart); every timed loop
and campaign builds its NLPs anew, and each side's figure is the better of its two.

Worker system time and minor page faults per case (``resource.getrusage`` on the
workers) are the deterministic signal of the allocator setting.

Cluster start-up is timed apart from the campaign itself (the campaign is given the
cluster's address). Wall time and CPU time (this process plus its children or the
workers) are printed, and the CPU of this process while the cases run: with a
``LocalCluster`` it holds the scheduler, the client and the nannies, whose work per task
competes with the workers for the machine's cores; per-case overhead is the campaign's
wall time per case minus the bare loop's. The machine is shared and noisy: compare
ratios within one run.
"""

from __future__ import annotations

import argparse
import logging
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from comfort_planner.app.campaign.run import run_campaign  # noqa: E402
from comfort_planner.app.campaign.spec import load_spec  # noqa: E402
from comfort_planner.app.pipeline import run_case  # noqa: E402


def _spec(folder: Path, n: int, track: bool) -> Path:
    values = ", ".join(f"{0.2 + 0.12 * i / max(n - 1, 1):.4f}" for i in range(n))
    routes = ", ".join(f'"{p}"' for p in sorted((ROOT / "examples" / "routes").glob("*.csv")))
    text = f'routes = [{routes}]\nmethods = ["casadi"]\n[limits]\naw_max = [{values}]\n'
    if track:
        text += "[track]\ninit_error = [-0.5, -0.5, 0.0]\n"
    spec = folder / "bench.toml"
    spec.write_text(text)
    return spec


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _worker_cpu(client) -> float:
    return sum(client.run(time.process_time).values())


def _warm_imports():
    import importlib

    for name in (
        "comfort_planner.app.campaign.run",
        "comfort_planner.timing.casadi",
        "comfort_planner.comfort.segments",
        "comfort_planner.verification.checks",
        "smc.navigation",
        "smc.track",
    ):
        importlib.import_module(name)


NOOPS = 300


def _noop(i: int) -> int:
    return i


def _forget_nlps() -> None:
    """Empty this process's NLP cache (each timed loop builds its NLPs anew)."""
    from comfort_planner.timing import casadi_nlp

    casadi_nlp._build_solver.cache_clear()


def _nlp_builds():
    """(NLP builds, cached reuses) in this process, if the CasADi module caches with
    functools.lru_cache (None otherwise)."""
    from comfort_planner.timing import casadi as casadi_timing

    info = getattr(getattr(casadi_timing, "_build_solver", None), "cache_info", None)
    return None if info is None else (info().misses, info().hits)


def _worker_usage(client) -> tuple[float, int]:
    """(system CPU s, minor page faults) summed over the workers."""

    def usage():
        r = resource.getrusage(resource.RUSAGE_SELF)
        return r.ru_stime, r.ru_minflt

    got = client.run(usage).values()
    return sum(u[0] for u in got), sum(u[1] for u in got)


def bench_cluster(
    spec, n_workers: int, out: Path, dask_defaults: bool = False, batch: int | None = None
) -> dict:
    """One campaign on a fresh LocalCluster, started as ``run_campaign`` starts its own
    (workers.py: no MALLOC_TRIM_THRESHOLD_, no profiler, the worker plugin) or, with
    ``dask_defaults``, as a default LocalCluster without the plugin (the code before);
    ``batch`` overrides ``MAX_BATCH`` (1: one case per task)."""
    import contextlib

    import dask
    from distributed import Client, LocalCluster

    from comfort_planner.app.campaign import run as campaign_run
    from comfort_planner.app.campaign.workers import local_cluster_config

    saved_env = dict(os.environ)  # a default nanny writes its variables into this process
    config = {} if dask_defaults else local_cluster_config()
    t0 = time.perf_counter()
    with dask.config.set(config):
        cluster = LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
            silence_logs=logging.CRITICAL,
        )
    client = Client(cluster)
    client.run(_warm_imports)
    start = time.perf_counter() - t0
    with contextlib.ExitStack() as stack:
        if dask_defaults:  # the campaign as before: no worker plugin
            stack.enter_context(_patched(campaign_run, "_adjust_workers", lambda c: None))
        if batch is not None:
            stack.enter_context(_patched(campaign_run, "MAX_BATCH", batch))
        # A fresh worker process pays its first-time costs (deferred imports, IPOPT's
        # plugin, caches) once: a warm-up campaign pays them, as the bare loop's process
        # has paid them before its timed loops; the NLP builds are then forgotten, so
        # that both pay those again.
        w0 = _worker_cpu(client)
        run_campaign(spec, out.with_name(out.name + "-warm"), scheduler=cluster.scheduler_address)
        warm = _worker_cpu(client) - w0
        timed = []
        for k in range(2):  # the better of two, as the bare loop's figure
            client.run(_forget_nlps)
            cpu0, (sys0, flt0) = _worker_cpu(client), _worker_usage(client)
            t1, me0 = time.perf_counter(), time.process_time()
            folder = out if k == 0 else out.with_name(out.name + "-again")
            outcome = run_campaign(spec, folder, scheduler=cluster.scheduler_address)
            wall, me = time.perf_counter() - t1, time.process_time() - me0
            cpu = _worker_cpu(client) - cpu0
            sys1, flt1 = _worker_usage(client)
            builds = client.run(_nlp_builds)
            timed.append((cpu, wall, me, sys1 - sys0, flt1 - flt0, outcome, builds))
    cpu, wall, me, sys_s, faults, outcome, builds = min(timed, key=lambda t: t[0])
    # The fixed cost of a campaign (reading the parts, writing the results and
    # summary.png): a rerun on the finished folder does only that.
    t2, me2 = time.perf_counter(), time.process_time()
    again = run_campaign(spec, out, scheduler=cluster.scheduler_address)
    fixed, me_fixed = time.perf_counter() - t2, time.process_time() - me2
    # Dask's own cost per task, measured apart: no-op tasks on the same workers.
    cpu1, t3 = _worker_cpu(client), time.perf_counter()
    client.gather([client.submit(_noop, i, pure=False) for i in range(NOOPS)])
    noop_wall, noop_cpu = (time.perf_counter() - t3) / NOOPS, (_worker_cpu(client) - cpu1) / NOOPS
    client.close()
    cluster.close()
    os.environ.clear()
    os.environ.update(saved_env)
    assert outcome.ok, outcome.counts()
    assert again.ran == 0
    return {"start": start, "wall": wall, "cpu": cpu, "outcome": outcome,
            "me": me - me_fixed, "warm": warm,
            "builds": sorted(builds.values()), "fixed": fixed, "noop_wall": noop_wall,
            "noop_cpu": noop_cpu, "sys": sys_s, "faults": faults,
            "cpus": [t[0] for t in timed]}  # fmt: skip


class _patched:
    """Context manager: ``setattr(obj, name, value)`` for its duration."""

    def __init__(self, obj, name, value):
        self.obj, self.name, self.value = obj, name, value

    def __enter__(self):
        self.old = getattr(self.obj, self.name)
        setattr(self.obj, self.name, self.value)

    def __exit__(self, *exc):
        setattr(self.obj, self.name, self.old)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases-per-route", type=int, default=40)
    ap.add_argument("--shell-cases", type=int, default=8, help="plan processes to time (8)")
    ap.add_argument("--track", action="store_true", help="track every case in closed loop")
    ap.add_argument("--no-shell", action="store_true", help="skip the plan-process loop")
    args = ap.parse_args()
    os.environ.setdefault("MPLBACKEND", "Agg")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        spec = load_spec(_spec(folder, args.cases_per_route, args.track))
        cases = list(spec.cases())
        n = len(cases)
        print(
            f"{n} cases ({len(spec.routes)} routes x {args.cases_per_route} aw_max values"
            f"{', tracked' if args.track else ''}), CasADi; os.cpu_count() = {os.cpu_count()}"
        )

        # 1. Bare in-process loop (this process; NLPs built on first use, as on a worker).
        def bare():
            _forget_nlps()  # each loop builds, as the workers' timed campaigns
            r0 = resource.getrusage(resource.RUSAGE_SELF)
            c0, t0 = time.process_time(), time.perf_counter()
            for c in cases:
                r = run_case(c.pipeline_case())
                assert r.ok, r.error
                trips[c.case_id] = r.trajectory.duration
            r1 = resource.getrusage(resource.RUSAGE_SELF)
            return {
                "wall": time.perf_counter() - t0,
                "cpu": time.process_time() - c0,
                "sys": r1.ru_stime - r0.ru_stime,
                "faults": r1.ru_minflt - r0.ru_minflt,
            }

        trips: dict = {}
        runs: dict = {}
        # Interleaved: bare, 1 worker (campaign settings), 1 worker (Dask defaults), bare
        # again, then 2 workers; the bare figure is the better of its two loops.
        bare()  # the first-time costs of this process (the workers' warm-up campaign)
        order = [("bare", None, None), ("1", False, None), ("1 one per task", False, 1)]
        order += [("1 default", True, 1), ("bare2", None, None), ("2", False, None)]
        for label, defaults, batch in order:
            if defaults is None:
                runs[label] = bare()
                continue
            w = int(label[0])
            runs[label] = bench_cluster(spec, w, folder / f"out{label}", defaults, batch)
        b1, b2 = runs.pop("bare"), runs.pop("bare2")
        best = b1 if b1["cpu"] <= b2["cpu"] else b2
        bare_wall, bare_cpu = best["wall"], best["cpu"]
        print(
            f"bare run_case loop : {bare_wall:7.2f} s wall {bare_cpu:7.2f} s CPU  "
            f"{n / bare_wall:6.2f} cases/s  {bare_wall / n * 1e3:7.1f} ms/case  "
            f"(CPU of the two loops {b1['cpu']:.2f} / {b2['cpu']:.2f} s; "
            f"sys {best['sys'] / n * 1e3:.1f} ms/case, {best['faults'] / n:.0f} faults/case)"
        )
        for label, r in runs.items():
            w = int(label[0])
            for row in r["outcome"].rows:  # the same trajectories as the bare loop
                assert abs(row["trip_time_s"] - trips[row["case_id"]]) < 1e-9
            per_case = (r["wall"] - r["fixed"]) / n
            name = f"campaign {w} worker{'s' if w > 1 else ''}"
            name += ", one case per task" if "one per task" in label else ""
            name += ", one case per task, Dask defaults" if "default" in label else ""
            print(
                f"{name} : {r['wall']:7.2f} s wall "
                f"{r['cpu']:7.2f} s CPU  {n / r['wall']:6.2f} cases/s  "
                f"{r['wall'] / n * 1e3:7.1f} ms/case  (cluster start {r['start']:.1f} s, "
                f"merge + summary.png {r['fixed']:.2f} s)"
            )
            print(
                f"  without that fixed cost {per_case * 1e3:.1f} ms/case: "
                f"+{(per_case - bare_wall / n / w) * 1e3:.1f} ms/case over bare/{w}; "
                f"worker CPU {r['cpu'] / n * 1e3:.1f} ms/case = "
                f"{r['cpu'] / bare_cpu:.2f}x bare (the better of "
                f"{' / '.join(f'{c / n * 1e3:.1f}' for c in r['cpus'])} ms); "
                f"sys {r['sys'] / n * 1e3:.1f} ms/case, "
                f"{r['faults'] / n:.0f} faults/case; "
                f"NLP (builds, reuses) per worker {r['builds']}"
            )
            print(
                f"  this process (scheduler, client, nannies) while the cases ran: "
                f"{r['me'] / n * 1e3:.1f} ms CPU/case; workers and this process "
                f"{(r['cpu'] + r['me']) / bare_cpu:.2f}x bare; the warm-up campaign on the "
                f"fresh worker{'s' if w > 1 else ''}: {r['warm']:.2f} s worker CPU"
            )
            print(
                f"  Dask alone ({NOOPS} no-op tasks): {r['noop_wall'] * 1e3:.2f} ms wall, "
                f"{r['noop_cpu'] * 1e3:.2f} ms worker CPU per task"
            )
        print(f"2 workers / 1 worker throughput: {runs['1']['wall'] / runs['2']['wall']:.2f}")

        if not args.no_shell:
            shell = cases[:: max(1, n // args.shell_cases)][: args.shell_cases]
            cpu0, t0 = _cpu_children(), time.perf_counter()
            plan = [sys.executable, "-m", "comfort_planner.cli.plan"]
            for c in shell:
                argv = [*plan, c.route.path, "--aw-max", str(c.limits.aw_max)]
                if args.track:
                    argv += ["--track", "--init-error=-0.5,-0.5,0"]
                subprocess.run(argv, check=True, capture_output=True, cwd=ROOT)
            wall, cpu = time.perf_counter() - t0, _cpu_children() - cpu0
            k = len(shell)
            print(
                f"shell loop of plan : {wall:7.2f} s wall {cpu:7.2f} s CPU  "
                f"{k / wall:6.2f} cases/s  {wall / k * 1e3:7.1f} ms/case  ({k} of the cases)"
            )
            print(
                "per case, campaign on 2 workers against the plan loop: "
                f"{wall / k / (runs['2']['wall'] / n):.1f}x faster (wall), "
                f"{cpu / k / (runs['2']['cpu'] / n):.1f}x less CPU"
            )


if __name__ == "__main__":
    main()
