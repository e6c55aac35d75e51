"""Mutation testing of the functions that hold the toolkit's promises, with mutmut.

    pip install -e '.[mutation]'
    python benchmarks/mutation.py            # every promise below (~1-2 h CPU on 2 cores)
    python benchmarks/mutation.py sizing     # one of them
    python benchmarks/mutation.py --report   # the table of the last run, no new run

mutmut (``[tool.mutmut]`` in pyproject.toml: the files, and the test files that may kill
their mutants) copies the source to ``mutants/``, mutates one function at a time
(operators, numbers, comparisons, arguments, strings) and runs the tests that call that
function; a mutant is *killed* when one of them fails or times out. Only the functions
listed in :data:`PROMISES` are mutated — the guards, checks and verdicts — not the
whole modules. Mutants listed in :data:`EQUIVALENT` change nothing observable (each
with the reason); they are left out of the score. Prints one row per promise: mutants,
killed, survived, equivalent, score = killed / (mutants − equivalent), and the
surviving ones by name (``mutmut show NAME`` prints the diff).

Not part of the test suite (it runs the selected tests once per mutant).
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Promise -> the functions that hold it, as mutmut names them
#: (``module.x_function`` or ``module.xǁClassǁmethod``). Left out of the verification:
#: the finite differences and the rounding bounds themselves (``_recompute``,
#: ``_divided_difference``, ``_rounding``, ``_unresolved`` and the stride loop of
#: ``_judge``): numerics whose results the analytic tests check to a tolerance, where
#: most mutants change a bound's constant, not a verdict.
PROMISES: dict[str, tuple[str, ...]] = {
    "verification": (
        "comfort_planner.verification.checks.x_verify_samples",
        "comfort_planner.verification.checks.x__segment_labels",
        "comfort_planner.verification.checks.x__real_array",
        "comfort_planner.verification.checks.x__pair",
        "comfort_planner.verification.checks.xǁ_Bookǁadd",
        "comfort_planner.verification.checks.xǁ_Bookǁplace",
        "comfort_planner.verification.checks.x__peak_checks",
        "comfort_planner.verification.checks.x__end_windows",
        "comfort_planner.verification.checks.x__boundary_checks",
        "comfort_planner.verification.checks.x__interior_checks",
        "comfort_planner.verification.checks.x__heading_check",
        "comfort_planner.verification.checks.x__direction_arrays",
        "comfort_planner.verification.checks.x__segment_aw",
        "comfort_planner.verification.checks.x_verify",
        "comfort_planner.verification.checks.x_certify",
    ),
    "sizing": (
        "comfort_planner.io.sizing.x_check_coordinates",
        "comfort_planner.io.sizing.x_check_grid",
        "comfort_planner.io.sizing.x_check_samples",
        "comfort_planner.io.sizing.x_check_trip",
        "comfort_planner.io.sizing.x_check_vertices",
        "comfort_planner.io.sizing.x_check_nesting",
    ),
    "inputs": (
        "comfort_planner.io.inputs.x_read_input_text",
        "comfort_planner.io.inputs.x_parse_number",
    ),
    "casadi certification": (
        "comfort_planner.timing.casadi.xǁCasadiTimingǁ_certifies",
        "comfort_planner.timing.casadi.xǁCasadiTimingǁ_certify",
    ),
    "tracker verdict": (
        "smc.verdict.xǁTrackThresholdsǁ__post_init__",
        "smc.verdict.xǁTrackThresholdsǁresolved_aw_max",
        "smc.verdict.x_settle_index",
        "smc.verdict.x_judge_run",
        "smc.verdict.x__segment_check",
        "smc.track.xǁTrackResultǁverdict",
    ),
    "campaign resume": (
        "comfort_planner.app.campaign.run.x__resume",
        "comfort_planner.app.campaign.results.xǁ_Committerǁadd",
    ),
    "EKF gate": ("smc.ekf.xǁMarkerEKFǁ_within_gate",),
}

#: Mutants that change nothing a caller can observe, with the reason (left out of the
#: score). Filled from the surviving mutants of a full run, each read by hand.
_SZ = "comfort_planner.io.sizing.x_"
_RD = "comfort_planner.io.inputs.x_read_input_text__mutmut_"
_CLOEXEC = "O_CLOEXEC left out: os.open makes every descriptor non-inheritable itself (PEP 446)"
_FALSY = "None instead of False: the flag is only ever truth-tested"
_STRERROR = "str(None) only if strerror is empty: an OSError of os.{} always has the C strerror"
_ALLOWANCE = (
    "asks for {} than the allowance left: a file within the cap is still read whole, one "
    "beyond it refused at the same read with the same message"
)
#: Keyed by mutmut's numbering, which follows the order of the mutations in a function:
#: a change to a listed function renumbers its mutants, so re-read these (``mutmut show``)
#: after one (the ``read_input_text`` keys moved by 6 with its NUL check).
EQUIVALENT: dict[str, str] = {
    f"{_SZ}check_coordinates__mutmut_24": "1e+300 is the same literal as 1e300",
    f"{_SZ}check_nesting__mutmut_15": f"in_string, escaped start as {_FALSY}",
    f"{_SZ}check_nesting__mutmut_17": f"escaped reset to {_FALSY}",
    f"{_SZ}check_nesting__mutmut_25": f"in_string reset to {_FALSY}",
    f"{_SZ}check_nesting__mutmut_32": (
        "depth >= worst: at depth == worst the assignment changes nothing, and worst > "
        "MAX_NESTING raised already when worst first got there"
    ),
    "comfort_planner.io.inputs.x_parse_number__mutmut_15": (
        'lstrip("XX+-XX") strips "X" too, which s.lower() never contains'
    ),
    f"{_RD}44": _CLOEXEC,  # getattr(None, "O_CLOEXEC", 0) is 0: the flag left out
    f"{_RD}50": _CLOEXEC,
    f"{_RD}51": _CLOEXEC,
    f"{_RD}55": _STRERROR.format("open"),
    f"{_RD}94": _STRERROR.format("fstat and os.read"),
    f"{_RD}77": "reads of 2 MiB instead of 1 MiB: the same bytes; the cap is on the total",
    f"{_RD}78": "reads of 2 MiB instead of 1 MiB: the same bytes; the cap is on the total",
    f"{_RD}79": _ALLOWANCE.format("more (up to 1 MiB)"),
    f"{_RD}81": _ALLOWANCE.format("one byte more"),
    f"{_RD}101": '"UTF-8-SIG" is the codec "utf-8-sig" (codec names are case-insensitive)',
    "comfort_planner.app.campaign.run.x__resume__mutmut_3": (
        "read_results(out) when out is not a folder: out/parts globs to nothing, so [] as "
        "before (pyarrow, imported there, is a hard dependency)"
    ),
    "smc.verdict.x_judge_run__mutmut_147": (
        "start = first when first is None: a[run, None:] is a[run, 0:], the same samples"
    ),
    "smc.verdict.x_judge_run__mutmut_152": (
        "xe_true -> None: footprint_lateral_excursion never reads xe (along-track)"
    ),
    "comfort_planner.verification.checks.x__real_array__mutmut_31": (
        'dtype kinds "XXiufXX": no dtype has kind "X", the same kinds pass'
    ),
    "comfort_planner.verification.checks.x__real_array__mutmut_42": (
        "astype(None) is astype(float64)"
    ),
    "comfort_planner.verification.checks.x__segment_labels__mutmut_14": (
        'dtype kinds "XXiufXX": no dtype has kind "X", the same kinds pass'
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_12": (
        'searchsorted side defaults to "left"'
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_24": (
        "forward: j > i already (t increases, gap > 0), max(j, i - 1) = max(j, i + 1) = j"
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_49": (
        "backward: j < i already (t increases, gap > 0), min(j, i + 1) = min(j, i - 1) = j"
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_57": (
        "forward(n - 1) is n - 1, the else branch"
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_59": (
        "forward(n - 1) is n - 1, the else branch"
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_60": (
        "forward(n - 1) is n - 1, the else branch (a1 <= n - 1 always)"
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_61": (
        "at a1 = n - 2, forward(a1) is n - 1 too"
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_63": (
        "a1 = n - 1: a2 = n - 2 or n - 1 both give a2 <= a1, the (1, 2) fallback"
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_74": (
        "backward(0) is 0, the else branch"
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_76": (
        "backward(0) is 0, the else branch"
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_77": (
        "at b1 = 1, backward(1) is 0 too"
    ),
    "comfort_planner.verification.checks.x__end_windows__mutmut_78": (
        "b1 = 0: b0 = 1 or 0 both give b0 >= b1, the (n - 2, n - 3) fallback"
    ),
    "comfort_planner.verification.checks.x_verify_samples__mutmut_96": (
        "direction None: ones as float instead of int, every comparison and product the same"
    ),
    "comfort_planner.verification.checks.x_verify_samples__mutmut_98": (
        "direction None: ones as float instead of int, every comparison and product the same"
    ),
    "comfort_planner.verification.checks.x_verify_samples__mutmut_154": (
        "with segment_names, _segment_labels made the last label len(names) - 1"
    ),
    "comfort_planner.verification.checks.x__boundary_checks__mutmut_36": (
        "i1 never equals i0 (_end_windows: i1 >= i0 + 1 at the start, <= i0 - 1 at the end)"
    ),
    "comfort_planner.verification.checks.x__interior_checks__mutmut_22": (
        "np.isin(labels, []) is all False, the zeros of the else branch"
    ),
    "comfort_planner.verification.checks.xǁ_Bookǁadd__mutmut_6": (
        "every caller passes float values; minus the float noise they are float anyway"
    ),
    "comfort_planner.verification.checks.xǁ_Bookǁadd__mutmut_8": (
        "every caller passes float values; minus the float noise they are float anyway"
    ),
    "comfort_planner.verification.checks.xǁ_Bookǁadd__mutmut_15": (
        "an int atol gives the same differences and float(atol[i])"
    ),
    "comfort_planner.verification.checks.xǁ_Bookǁadd__mutmut_17": (
        "an int atol gives the same differences and float(atol[i])"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_35": (
        "no chord judged: zeros of length 1 or 2, float or int: the same check at sample 0"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_37": (
        "no chord judged: zeros of length 1 or 2, float or int: the same check at sample 0"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_39": (
        "no chord judged: zeros of length 1 or 2, float or int: the same check at sample 0"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_40": (
        "no chord judged: zeros of length 1 or 2, float or int: the same check at sample 0"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_45": (
        "no chord judged: where=None places the value at index 0, as where=[0] does"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_50": (
        "no chord judged: where=None places the value at index 0, as where=[0] does"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_57": (
        "no chord judged: where=None places the value at index 0, as where=[0] does"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_62": (
        "no chord judged: where=None places the value at index 0, as where=[0] does"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_49": (
        "no chord judged: value 0 <= limit holds whatever the atol (not in the Check)"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_52": (
        "no chord judged: value 0 <= limit holds whatever the atol (not in the Check)"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_61": (
        "no chord judged: value 0 <= limit holds whatever the atol (not in the Check)"
    ),
    "comfort_planner.verification.checks.x__heading_check__mutmut_63": (
        "no chord judged: value 0 <= limit holds whatever the atol (not in the Check)"
    ),
    "comfort_planner.verification.checks.x__segment_aw__mutmut_34": (
        "the value appended after the pieces is in no [first, last) window ([::2])"
    ),
    "comfort_planner.verification.checks.x__segment_aw__mutmut_41": (
        "zip of four lists of the same length: strict changes nothing"
    ),
    "comfort_planner.verification.checks.x__segment_aw__mutmut_46": (
        "zip of four lists of the same length: strict changes nothing"
    ),
    "comfort_planner.verification.checks.x__segment_aw__mutmut_47": (
        "zip of four lists of the same length: strict changes nothing"
    ),
    "comfort_planner.verification.checks.x__segment_aw__mutmut_65": (
        "masks beyond 2^len(sides) repeat the same subsets (only bits below len(sides) are read)"
    ),
    "comfort_planner.verification.checks.x__segment_aw__mutmut_90": (
        "best is never inf: >= 4 samples, so every segment has a window of positive duration"
    ),
    "comfort_planner.verification.checks.x__segment_aw__mutmut_99": (
        "best is never inf: >= 4 samples, so every segment has a window of positive duration"
    ),
}


def _patterns(names: list[str]) -> list[str]:
    return [f"{f}__mutmut_*" for name in names for f in PROMISES[name]]


def _statuses() -> dict[str, int | None]:
    """Exit code of every mutant mutmut has run (``mutants/**/*.meta``)."""
    out: dict[str, int | None] = {}
    for meta in (ROOT / "mutants").rglob("*.meta"):
        data = json.loads(meta.read_text())
        out.update(data.get("exit_code_by_key", {}))
    return out


def _status(code: int | None) -> str:
    """mutmut's own reading of a mutant's exit code, folded into killed (a test failed,
    timed out or crashed), survived, no tests (no selected test calls it) and not run."""
    from mutmut.stats import status_by_exit_code

    status = status_by_exit_code[code]
    if status in ("killed", "timeout", "segfault", "caught by type check"):
        return "killed"
    if status in ("survived", "no tests"):
        return status
    return "not run"  # not checked, skipped, interrupted, suspicious: run it again


def _forget_survivors(names: list[str]) -> None:
    """Mark the surviving (and untested) mutants of ``names`` as not run yet."""
    patterns = _patterns(names)
    for meta in (ROOT / "mutants").rglob("*.meta"):
        data = json.loads(meta.read_text())
        codes = data.get("exit_code_by_key", {})
        for key, code in codes.items():
            if _status(code) in ("survived", "no tests") and any(
                fnmatch.fnmatchcase(key, p) for p in patterns
            ):
                codes[key] = None
        meta.write_text(json.dumps(data, indent=4))


def report(names: list[str]) -> int:
    statuses = _statuses()
    rows = []
    survivors = []
    for name in names:
        keys = [k for k in statuses if any(fnmatch.fnmatchcase(k, p) for p in _patterns([name]))]
        counts = {"killed": 0, "survived": 0, "no tests": 0, "not run": 0, "equivalent": 0}
        for k in keys:
            s = _status(statuses[k])
            if s == "survived" and k in EQUIVALENT:
                s = "equivalent"
            counts[s] += 1
            if s in ("survived", "no tests"):
                survivors.append(f"{s:9s} {k}")
        judged = len(keys) - counts["equivalent"] - counts["not run"]
        score = 100.0 * counts["killed"] / judged if judged else float("nan")
        rows.append((name, len(keys), counts, score))
    print("| promise | mutants | killed | survived | no tests | equivalent | score |")
    print("|---|---|---|---|---|---|---|")
    for name, n, c, score in rows:
        print(f"| {name} | {n} | {c['killed']} | {c['survived']} | {c['no tests']} | "
              f"{c['equivalent']} | {score:.1f} % |")  # fmt: skip
    total = sum(r[1] for r in rows)
    killed = sum(r[2]["killed"] for r in rows)
    equivalent = sum(r[2]["equivalent"] for r in rows)
    not_run = sum(r[2]["not run"] for r in rows)
    judged = total - equivalent - not_run
    print(f"| all | {total} | {killed} | | | {equivalent} | "
          f"{100.0 * killed / judged if judged else float('nan'):.1f} % |")  # fmt: skip
    if survivors:
        print("\nnot killed (mutmut show NAME for the diff):")
        print("\n".join(f"  {s}" for s in sorted(survivors)))
    if EQUIVALENT:
        print("\nequivalent (left out of the score):")
        for k, why in sorted(EQUIVALENT.items()):
            print(f"  {k}: {why}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("promise", nargs="*", help=f"default: all of {', '.join(PROMISES)}")
    ap.add_argument("--report", action="store_true", help="only print the last run's table")
    ap.add_argument("--max-children", type=int, default=2, help="mutants run at once")
    ap.add_argument(
        "--retest-survivors",
        action="store_true",
        help="forget the results of the mutants not killed and run them again (after adding tests)",
    )
    args = ap.parse_args(argv)
    unknown = [p for p in args.promise if p not in PROMISES]
    if unknown:
        ap.error(f"unknown promise {unknown[0]!r}; known: {', '.join(PROMISES)}")
    names = list(args.promise) or list(PROMISES)
    if args.retest_survivors:
        _forget_survivors(names)
    if not args.report:
        mutmut = Path(sys.executable).with_name("mutmut")
        cmd = [str(mutmut), "run", "--max-children", str(args.max_children), *_patterns(names)]
        log = ROOT / "mutants" / "mutmut-run.log"
        log.parent.mkdir(exist_ok=True)
        with open(log, "w") as f:  # mutmut's own progress and errors
            done = subprocess.run(cmd, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT)
        if done.returncode != 0:
            print(f"mutmut exited {done.returncode}; see {log}", file=sys.stderr)
            return done.returncode
    return report(names)


if __name__ == "__main__":
    sys.exit(main())
