"""Benchmark the closed-loop tracking simulation: a 60 s route at Tc = 5 ms.

Simulates the SM-TT controller (Ts = 50 ms, 1 200 controller steps) with the PI-driven
DC drives, encoders and odometry (Tc = 5 ms, 12 000 plant cycles) on the analytic
52 m / five-turn route of :func:`smc.synthetic.route_reference`, timed to last exactly
60 s, for batches of B = 1 and B = 100 runs (initial errors spread over ±1 m, ±1 m,
±0.7 rad). Prints the best of ``--repeat`` wall-clock times of :func:`smc.simulation.simulate`
and of the full :func:`smc.track.track_trajectory` (simulation plus Table-2 metrics, B = 1).
Target (issue 4): B = 1 in ≤ 0.5 s.

Issue 11 adds two figures, in CPU time (the machine is shared):

* batch trials: :func:`smc.navigation.run_trials` with N = 1 and N = 100 (one vectorised
  batch; target: 100 trials in at most 10× the time of one);
* reach: the 125 starts xe, ye ∈ {−2, …, 2} m × θe ∈ {±1.5, ±0.75, 0} rad on the A–L
  plan (CasADi, default limits) and on a ruckig timing of a ``path_from_polyline``
  zig-zag, one batch each, for the default SM-TT, SM-TT with the unbounded lateral term
  (lateral_scale = ∞) and Kanayama: starts settled within 15 s, worst settling time,
  the starts in which a tyre reached the traction limit (``traction``: what a recovery
  from up to 2 m costs; issue 24), CPU time — with both command shapings (issue 21: the
  reference fed at 5 ms, the default, and the held 50 ms command).

Usage::

    python benchmarks/bench_tracking.py [--repeat N] [--batch 1 100] [--json rows.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import time

import numpy as np

from smc.controller import KanayamaController, SMTTController, SMTTGains
from smc.metrics import settle_times
from smc.navigation import run_trials
from smc.plant import PlantParameters
from smc.reference import Reference
from smc.simulation import CommandShaping, simulate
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


def _cpu(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def trials_rows(repeat: int = 3) -> list[dict]:
    """CPU time of N = 1 and N = 100 trials (one batch) on the 60 s route."""
    ref = sixty_second_route()
    opts = TrackOptions()
    one = _cpu(lambda: run_trials(ref, opts, 1), repeat)
    hundred = _cpu(lambda: run_trials(ref, opts, 100), repeat)
    return [
        {"what": "trials", "trials": 1, "cpu_s": one, "ratio": 1.0},
        {"what": "trials", "trials": 100, "cpu_s": hundred, "ratio": hundred / one},
    ]


REACH_GRID = np.array(
    list(itertools.product([-2.0, -1.0, 0.0, 1.0, 2.0], [-2.0, -1.0, 0.0, 1.0, 2.0],
                           [-1.5, -0.75, 0.0, 0.75, 1.5]))
)  # fmt: skip


def reach_rows(shaping: CommandShaping = CommandShaping.REFERENCE_5MS) -> list[dict]:
    """Reach over the 125-start grid, per reference and controller, with ``shaping``."""
    import comfort_planner as cp
    import waypoints

    al = cp.plan(waypoints.bundled("AL.csv"), cp.Limits())
    zig = cp.time_parameterize(
        cp.path_from_polyline([(0, 0), (5, 0), (5, -4), (10, -4)], rounding_m=0.5),
        cp.Limits(),
        cp.get_method("ruckig"),
    )
    refs = {"A-L casadi": al, "zig-zag ruckig": zig}
    laws = {
        "smtt": lambda: SMTTController(),
        "smtt unbounded": lambda: SMTTController(SMTTGains(lateral_scale=np.inf)),
        "kanayama": lambda: KanayamaController(),
    }
    rows = []
    for rname, traj in refs.items():
        ref = Reference.from_trajectory(traj, dt=0.01)
        for lname, make in laws.items():
            t0 = time.process_time()
            sim = simulate(ref, make(), plant=PlantParameters.realistic(),
                           init_error=REACH_GRID, seed=1, latency=1,
                           shaping=shaping)  # fmt: skip
            cpu = time.process_time() - t0
            st = settle_times(sim)
            ok = st <= 15.0
            rows.append(
                {
                    "what": "reach",
                    "reference": rname,
                    "controller": lname,
                    "shaping": shaping.value,
                    "settled_15s": int(ok.sum()),
                    "starts": len(REACH_GRID),
                    "worst_settle_s": float(np.nanmax(st)) if np.any(ok) else None,
                    "max_yaw_rate": float(np.max(np.abs(sim.omega_fast))),
                    # starts in which a tyre reached the traction limit (slipped)
                    "traction_limited_starts": int(
                        np.sum(
                            np.asarray(sim.traction_limited_fast)
                            .reshape(len(REACH_GRID), -1)
                            .any(axis=1)
                        )
                    ),  # fmt: skip
                    "cpu_s": cpu,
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
    trials = trials_rows(args.repeat)
    print(f"\n{'trials':>7} {'CPU [s]':>8} {'ratio':>6}")
    for r in trials:
        print(f"{r['trials']:>7} {r['cpu_s']:>8.3f} {r['ratio']:>6.2f}")
    reach = [r for sh in CommandShaping for r in reach_rows(sh)]
    print(f"\n{'reference':<15} {'controller':<15} {'shaping':<14} {'settled':>8} "
          f"{'worst [s]':>9} {'max |ω| [rad/s]':>15} {'traction':>8} {'CPU [s]':>8}")  # fmt: skip
    for r in reach:
        worst = "-" if r["worst_settle_s"] is None else f"{r['worst_settle_s']:.2f}"
        print(
            f"{r['reference']:<15} {r['controller']:<15} {r['shaping']:<14} "
            f"{str(r['settled_15s']) + '/' + str(r['starts']):>8} {worst:>9} "
            f"{r['max_yaw_rate']:>15.2f} {r['traction_limited_starts']:>8} {r['cpu_s']:>8.2f}"
        )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows + trials + reach, f, indent=2)


if __name__ == "__main__":
    main()
