"""Benchmark the closed-loop tracking simulation: a 60 s route at Tc = 5 ms.

Simulates the SM-TT controller (Ts = 50 ms, 1 200 controller steps) with the PI-driven
DC drives, encoders and odometry (Tc = 5 ms, 12 000 plant cycles) on the analytic
52 m / five-turn route of :func:`smc.synthetic.route_reference`, timed to last exactly
60 s, for batches of B = 1 and B = 100 runs (initial errors spread over ±1 m, ±1 m,
±0.7 rad). Prints the best of ``--repeat`` wall-clock times of :func:`smc.simulation.simulate`
and of the full :func:`smc.track.track_trajectory` (simulation plus Table-2 metrics, B = 1).
Target (issue 4): B = 1 in ≤ 0.5 s.

Usage::

    python benchmarks/bench_tracking.py [--repeat N] [--batch 1 100] [--json rows.json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from smc.controller import SMTTController
from smc.simulation import simulate
from smc.synthetic import DEFAULT_LEGS, route_reference
from smc.track import TrackOptions, track_trajectory

DURATION_S = 60.0
RAMP_S = 4.0


def sixty_second_route():
    """The default route with the cruise speed chosen so the trip lasts 60 s."""
    length = sum(ell for ell, _ in DEFAULT_LEGS)
    # duration = ramp + length / V for cosine ramps at both ends
    speed = length / (DURATION_S - RAMP_S)
    return route_reference(cruise_speed=speed, ramp_time=RAMP_S)


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run(batches=(1, 100), repeat: int = 3) -> list[dict]:
    """Time the simulation for each batch size; one row per measurement."""
    ref = sixty_second_route()
    rng = np.random.default_rng(0)
    rows = []
    simulate(ref, SMTTController(), init_error=(-1.0, -1.0, 0.0))  # warm-up (imports, caches)
    for b in batches:
        init = np.column_stack(
            [rng.uniform(-1, 1, b), rng.uniform(-1, 1, b), rng.uniform(-0.7, 0.7, b)]
        )
        if b == 1:
            init = np.array([[-1.0, -1.0, 0.0]])
        t = _best(lambda init=init: simulate(ref, SMTTController(), init_error=init), repeat)
        rows.append(
            {
                "what": "simulate",
                "batch": b,
                "sim_time_s": ref.duration,
                "plant_cycles": int(round(ref.duration / 0.005)),
                "wall_s": t,
                "wall_per_run_s": t / b,
            }
        )
    opts = TrackOptions(init_error=(-1.0, -1.0, 0.0))
    t = _best(lambda: track_trajectory(ref, opts), repeat)
    rows.append(
        {
            "what": "track_trajectory",
            "batch": 1,
            "sim_time_s": ref.duration,
            "plant_cycles": int(round(ref.duration / 0.005)),
            "wall_s": t,
            "wall_per_run_s": t,
        }
    )
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3, help="runs per measurement, best kept")
    p.add_argument("--batch", type=int, nargs="+", default=[1, 100], help="batch sizes")
    p.add_argument("--json", help="also write the rows here")
    args = p.parse_args()
    rows = run(tuple(args.batch), args.repeat)
    print(f"{'what':<17} {'B':>4} {'sim [s]':>8} {'cycles':>7} {'wall [s]':>9} {'per run [s]':>12}")
    for r in rows:
        print(
            f"{r['what']:<17} {r['batch']:>4} {r['sim_time_s']:>8.1f} {r['plant_cycles']:>7} "
            f"{r['wall_s']:>9.3f} {r['wall_per_run_s']:>12.4f}"
        )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=2)


if __name__ == "__main__":
    main()
