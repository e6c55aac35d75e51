"""How ``path_from_polyline`` scales: CPU time for 10³, 10⁴ and 10⁵ vertices.

Two kinds of polyline: a smooth arc (3/4 of a 5 m circle, interpolated without
rounding) and a zig-zag of 0.5 m legs turning by 90° at every vertex (its corners are
rounded: the polyline is resampled every σ/4, so the fit has ~4 L/σ points). Prints one
Markdown row per size: CPU seconds (best of ``--repeat``), the deviation found, and
whether the call was refused up front (a :class:`~comfort_planner.errors.SizeError`, in
microseconds).

    python benchmarks/bench_polyline.py
    python benchmarks/bench_polyline.py --sizes 1000 10000 100000 --repeat 3
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from comfort_planner.errors import SizeError
from comfort_planner.paths.polyline import path_from_polyline


def arc(n: int) -> np.ndarray:
    th = np.linspace(0.0, 1.5 * np.pi, n)
    return np.column_stack([5.0 * np.cos(th), 5.0 * np.sin(th)])


def zigzag(n: int) -> np.ndarray:
    k = np.arange(n)
    return np.column_stack([0.5 * k, 0.5 * (k % 2)])


def measure(xy: np.ndarray, repeat: int) -> tuple[float, str]:
    best, what = float("inf"), ""
    for _ in range(repeat):
        t0 = time.process_time()
        try:
            path = path_from_polyline(xy)
            what = f"deviation {path.deviation_m:.3g} m"
        except SizeError as exc:
            what = f"refused: {str(exc)[:60]}…"
        best = min(best, time.process_time() - t0)
    return best, what


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[1000, 10000, 100000])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    measure(arc(200), 1)  # imports and warm-up
    print("| vertices | arc CPU s | arc | zig-zag CPU s | zig-zag |")
    print("|---|---|---|---|---|")
    for n in args.sizes:
        ta, wa = measure(arc(n), args.repeat)
        tz, wz = measure(zigzag(n), args.repeat)
        print(f"| {n} | {ta:.3f} | {wa} | {tz:.3f} | {wz} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
