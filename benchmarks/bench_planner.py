"""Planner benchmark: planning time vs route size and grid density, trip time vs grid.

Run: ``python benchmarks/bench_planner.py`` (prints a Markdown table). Not a test.
Each timing is the best of ``--repeat`` runs in-process after imports; "cold" is the
first call for a grid layout (NLP built and cached), "warm" a repeat with the cached
NLP. Path construction is timed separately.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from comfort_planner import Limits
from comfort_planner.casadi_timing import CasadiTiming, _build_solver
from comfort_planner.path import smooth_path
from waypoints import bundled, load_route
from waypoints.generate import random_route


def _time(fn, repeat):
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(
        f"machine: {platform.machine()}, {platform.processor() or 'cpu'}, "
        f"python {platform.python_version()}"
    )
    limits = Limits()

    print(
        "\n| route | waypoints | length m | path ms | grid ds m | intervals | cold ms | warm ms "
        "| iterations | trip s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    routes = [("A–L", load_route(bundled("AL.csv")))] + [
        (f"random {n}", random_route(n, seed=n)) for n in (12, 48, 192)
    ]
    for label, route in routes:
        t_path, path = _time(lambda route=route: smooth_path(route), args.repeat)
        grids = (0.5, 0.25, 0.125, 0.0625) if label == "A–L" else (0.25,)
        for ds in grids:
            method = CasadiTiming(ds=ds)
            _build_solver.cache_clear()
            t0 = time.perf_counter()
            traj = method.parameterize(path, limits)
            cold = time.perf_counter() - t0
            warm, traj = _time(lambda m=method, p=path: m.parameterize(p, limits), args.repeat)
            print(
                f"| {label} | {len(route)} | {path.length:.1f} | {t_path * 1e3:.0f} | {ds} | "
                f"{traj.info['intervals']} | {cold * 1e3:.0f} | {warm * 1e3:.0f} | "
                f"{traj.info['iterations']} | {traj.duration:.3f} |"
            )


if __name__ == "__main__":
    main()
