"""Campaign: ``plan`` on hostile random routes of nine families; every exit-0 plan
re-checked from its CSV alone.

Route ``i`` is drawn from family ``FAMILIES[i % 9]``
(:func:`waypoints.generate.hostile_family_csv`: very short segments, near U-turns,
collinear runs with off-chord headings, zig-zags, spirals, 50–200 m straights, repeated
waypoints, headings at ±π, and the issue-9 sloppy routes) with seed ``i``, under the
default limits (even seeds) or random limits (odd seeds: a_w 0.1–0.6, v 0.3–1.9,
a 0.3–1.5, jerk 0.1–1.5, k 1 or 1.4). The ``plan`` command runs in-process with ``-o``;
an exit-0 plan's CSV is read back and checked by
:func:`comfort_planner.verification.checks.verify_samples` from its t, x, y, theta and
segment columns alone (the worst value/limit ratio over every check is kept), and by
the ``verify`` command. Prints Markdown: exit codes per family, how many exit-0 plans
hold every limit, CPU per route.

    python benchmarks/bench_random_routes.py --routes 450
    python benchmarks/bench_random_routes.py --routes 90 --families spiral zigzag

Runs sequentially (each case is ~0.1–10 s of single-core work; no pool).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import io
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from comfort_planner.cli.plan import main as plan_main
from comfort_planner.cli.verify import main as verify_main
from comfort_planner.limits import Limits
from comfort_planner.trajectory.csv_io import read_trajectory_csv
from comfort_planner.verification.checks import verify_samples
from waypoints.generate import HOSTILE_FAMILIES, hostile_family_csv, hostile_limits

FAMILIES = tuple(HOSTILE_FAMILIES)
MEANING = {0: "planned", 2: "refused input/path", 3: "planner failed", 4: "collision",
           5: "outside limits"}  # fmt: skip


def _limit_args(lim: Limits) -> list[str]:
    return [f"--aw-max={lim.aw_max!r}", f"--v-max={lim.v_max!r}", f"--a-max={lim.a_max!r}",
            f"--jerk-max={lim.jerk_max!r}", f"--k-factor={lim.k_factor!r}"]  # fmt: skip


def _quiet(main, argv):
    err = io.StringIO()
    with (
        contextlib.redirect_stderr(err),
        contextlib.redirect_stdout(io.StringIO()),
        warnings.catch_warnings(),
    ):
        warnings.simplefilter("ignore")
        code = main([str(a) for a in argv])
    return code, err.getvalue()


def run_case(seed: int, family: str, folder: Path) -> dict:
    """Plan one hostile route with ``plan``; return its exit code and the re-checks."""
    text = hostile_family_csv(family, seed)
    lim = hostile_limits(seed)
    src = folder / f"r{seed}.csv"
    out = folder / f"t{seed}.csv"
    src.write_text(text)
    t0 = time.process_time()
    code, err = _quiet(plan_main, [src, "-o", out, *_limit_args(lim)])
    cpu = time.process_time() - t0
    lines = [ln for ln in err.splitlines() if not ln.startswith("plan: warning: ")]
    result = {"seed": seed, "family": family, "code": code, "cpu_s": cpu, "held": None,
              "lines": len(lines), "traceback": "Traceback" in err}  # fmt: skip
    if code == 0:
        data = read_trajectory_csv(out)
        check = verify_samples(
            data["t"], data["x"], data["y"], data["segment"].astype(int), lim, theta=data["theta"]
        )
        result["held"] = check.ok
        result["failures"] = check.describe() if not check.ok else ""
        ratios = [c.value / c.limit for c in check.checks if c.limit > 0 and c.name[:4] in
                  ("peak", "a_w ")]  # fmt: skip
        result["worst_ratio"] = max(ratios) if ratios else 0.0
        result["verify"], _ = _quiet(verify_main, [out, *_limit_args(lim)])
        out.unlink()
    else:
        result["message"] = lines[-1] if lines else ""
    return result


def report(rows: list[dict], wall: float) -> bool:
    """Print the Markdown tables; True if every exit-0 plan holds every limit."""
    codes = sorted({r["code"] for r in rows})
    print("| family | routes | " + " | ".join(f"exit {c}" for c in codes)
          + " | exit-0 held | verify exit 0 | worst ratio | CPU median s |")  # fmt: skip
    print("|---" * (len(codes) + 6) + "|")
    for fam in [f for f in FAMILIES if any(r["family"] == f for r in rows)] + ["all"]:
        sub = [r for r in rows if fam in ("all", r["family"])]
        count = collections.Counter(r["code"] for r in sub)
        ok = [r for r in sub if r["code"] == 0]
        held = sum(bool(r["held"]) for r in ok)
        verified = sum(r["verify"] == 0 for r in ok)
        worst = max((r["worst_ratio"] for r in ok), default=float("nan"))
        cpu = np.median([r["cpu_s"] for r in sub])
        name = f"**{fam}**" if fam == "all" else fam
        cells = " | ".join(str(count[c]) for c in codes)
        tail = f"{held}/{len(ok)} | {verified}/{len(ok)} | {worst:.4f} | {cpu:.2f}"
        print(f"| {name} | {len(sub)} | {cells} | {tail} |")
    cpu = np.array([r["cpu_s"] for r in rows])
    print()
    print("exit codes: " + ", ".join(f"{c} {MEANING.get(c, '?')}" for c in codes))
    print(f"CPU per route: median {np.median(cpu):.2f} s, max {cpu.max():.2f} s; wall {wall:.0f} s")
    bad_lines = [r for r in rows if r["traceback"] or r["lines"] != (r["code"] != 0)]
    print(f"runs with a traceback or not exactly one error line: {len(bad_lines)}")
    ok = [r for r in rows if r["code"] == 0]
    for r in ok:
        if not r["held"]:
            print(f"  {r['family']} seed {r['seed']}: {r['failures']}")
    messages = collections.Counter(
        (r["family"], r["code"], r["message"].split(": ")[-1][:70]) for r in rows if r["code"]
    )
    print("\nmost frequent refusals (family, exit, message tail):")
    for (fam, code, msg), n in messages.most_common(12):
        print(f"  {n:4d}  {fam:9s} {code}  {msg}")
    return all(r["held"] for r in ok) and not bad_lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--routes", type=int, default=450)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--families", nargs="*", choices=FAMILIES, default=list(FAMILIES))
    args = ap.parse_args(argv)
    fams = tuple(args.families)
    rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.first_seed, args.first_seed + args.routes):
            rows.append(run_case(seed, fams[seed % len(fams)], Path(tmp)))
    wall = time.perf_counter() - t0
    print(f"routes: {len(rows)} (seeds {args.first_seed}–{args.first_seed + len(rows) - 1})\n")
    return 0 if report(rows, wall) else 1


if __name__ == "__main__":
    sys.exit(main())
