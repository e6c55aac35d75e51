"""Trials that vary like real ones, and settling judged on the truth (issue 24).

``--spread`` (default): for path1 and path2, odometry (Table 2) and markers with the
encoders-only EKF (Table 3), the range (largest − smallest) of each Table-3 column over
three trials of one batch, median over ``--seeds`` seeds, without variation, with
:meth:`smc.variation.TrialVariation.plausible`, with it but no castors, and with the start
placement alone; the paper's range of trials I–III and the means beside them.

``--settling``: from a (−1, −1, 0) start on path1 and A–L (markers every 5 m), with
odometry, markers and markers + gyro, 8 runs each (seed 0): when the controller's error
(estimate) enters the 5 cm band, ‖true − estimate‖ then, the true pose's largest error
after that, when the truth enters the band, and when each stays inside to the end
(:func:`smc.metrics.truth_settling`); median and range over the runs.

Usage::

    python benchmarks/bench_trials.py [--spread] [--settling] [--seeds 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

import comfort_planner
from smc.gyro import YawGyro
from smc.msr import place_markers
from smc.navigation import (
    PAPER_TABLE2,
    PAPER_TABLE3,
    TABLE3_COLUMNS,
    NavigationMode,
    run_trials,
    with_navigation,
)
from smc.plant import PlantParameters
from smc.reference import Reference
from smc.track import TrackOptions, track_batch
from smc.variation import TrialVariation
from waypoints import bundled, load_markers

COLUMNS = tuple(c for c in TABLE3_COLUMNS if c != "a_wz")
CASES = {
    "no variation": None,
    "plausible": TrialVariation.plausible(),
    "plausible, no castors": dataclasses.replace(TrialVariation.plausible(), castor=None),
    "placement only": TrialVariation(start_position_std=0.02, start_heading_std=math.radians(1)),
}


def _route(name: str):
    traj = comfort_planner.plan(bundled(f"{name}.csv"), comfort_planner.Limits())
    ref = Reference.from_trajectory(traj, dt=0.01)
    if name == "AL":
        return ref, place_markers(traj.path, 5.0)
    return ref, load_markers(bundled(f"{name}_markers.csv"))


def spread(seeds: int) -> None:
    """The spread table (module notes)."""
    for path in ("path1", "path2"):
        ref, markers = _route(path)
        for mode, paper in (("odometry", PAPER_TABLE2), ("markers", PAPER_TABLE3)):
            rows = paper[path][:3]
            print(f"\n{path}, {mode}: {'':24}" + " ".join(f"{c:>11}" for c in COLUMNS))
            line = {c: max(r[c] for r in rows) - min(r[c] for r in rows) for c in COLUMNS}
            print(f"  {'paper range I-III':34}" + " ".join(f"{line[c]:11.4f}" for c in COLUMNS))
            print(f"  {'paper mean':34}" + " ".join(f"{paper[path][3][c]:11.4f}" for c in COLUMNS))
            for name, var in CASES.items():
                plant = dataclasses.replace(PlantParameters.realistic(), variation=var)
                opts = TrackOptions(plant=plant)
                if mode == "markers":
                    opts = with_navigation(opts, NavigationMode.MARKERS, markers)
                t0 = time.process_time()
                ranges, means = [], []
                for seed in range(seeds):
                    trial = run_trials(ref, opts, trials=3, seed=seed).rows()
                    ranges.append([max(r[c] for r in trial) - min(r[c] for r in trial)
                                   for c in COLUMNS])  # fmt: skip
                    means.append([np.mean([r[c] for r in trial]) for c in COLUMNS])
                med, mean = np.median(ranges, axis=0), np.mean(means, axis=0)
                cpu = time.process_time() - t0
                print(f"  {name + ' range':34}" + " ".join(f"{v:11.4f}" for v in med)
                      + f"   ({cpu:.0f} s CPU)")  # fmt: skip
                print(f"  {name + ' mean':34}" + " ".join(f"{v:11.4f}" for v in mean), flush=True)


def settling() -> None:
    """The settling table (module notes)."""
    keys = ("entered_s", "estimate_error_at_entry_m", "true_error_after_entry_m",
            "entered_true_s", "settled_s", "settled_true_s")  # fmt: skip
    print("route, navigation | " + " | ".join(keys))
    for name in ("path1", "AL"):
        ref, markers = _route(name)
        for nav in ("odometry", "markers", "markers + gyro"):
            opts = TrackOptions(plant=PlantParameters.realistic(), init_error=(-1.0, -1.0, 0.0))
            if nav != "odometry":
                opts = with_navigation(opts, NavigationMode.MARKERS, markers,
                                       gyro=YawGyro() if "gyro" in nav else None)  # fmt: skip
            runs = [r.truth_settling().as_dict() for r in track_batch(ref, opts, 8)]

            def med(key, runs=runs):
                v = [r[key] for r in runs if r[key] is not None]
                never = len(runs) - len(v)
                if not v:
                    return "never"
                text = f"{np.median(v):.2f} ({min(v):.2f}-{max(v):.2f})"
                return text + (f" [{never} never]" if never else "")

            print(f"{name}, {nav} | " + " | ".join(med(k) for k in keys), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spread", action="store_true", help="the Table 2/3 spread (default)")
    ap.add_argument("--settling", action="store_true", help="settling on the truth")
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    if args.seeds < 1:
        raise SystemExit("bench_trials: --seeds must be >= 1")
    if args.spread or not args.settling:
        spread(args.seeds)
    if args.settling:
        settling()


if __name__ == "__main__":
    main()
