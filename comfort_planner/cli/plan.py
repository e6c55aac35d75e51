"""``plan``: waypoints CSV → comfort-optimal trajectory, report and figures.

Exit codes: 0 success; 2 bad input (one line naming the file, row and problem);
3 the timing method failed (with its diagnosis); 4 the swept footprint hits an
obstacle; 5 the plan is outside its limits (the independent verification failed), the
tracked run is outside its thresholds (settling, error after settling, tracked a_w per
segment, the true footprint's excursion, the navigation not lost with markers) or
closed-loop certification refused
(``--certify closed-loop``: the figures are printed and written in the report). On 2
and 3 nothing is written; on 4 only the report and the figure (with the contact marked),
so the user can see where it hits; on 0 and 5 all outputs (whose report carries the
verdict) are written together, atomically.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from comfort_planner.cli.common import (
    Parser,
    UsageError,
    add_boundary_options,
    add_limit_options,
    boundary_from_args,
    check_outputs,
    cli_terms,
    integer,
    limits_from_args,
    number,
    run_main,
    write_outputs,
)
from comfort_planner.cli.track import add_tracking_options, tracking_options
from comfort_planner.errors import FigureFormatError
from comfort_planner.timing.registry import method_names
from comfort_planner.trajectory.csv_io import (
    write_trajectory_csv,
)

__all__ = ["build_parser", "main"]


class _Unset:
    """The default of an option that was not given (``str`` shows the default in --help)."""

    __slots__ = ("value",)

    def __init__(self, value) -> None:
        self.value = value

    def __str__(self) -> str:
        return str(self.value)


class _DefaultsFormatter(argparse.HelpFormatter):
    """Every option's help ends with its default, unless the help already states it."""

    def _get_help_string(self, action) -> str:
        text = action.help or ""
        default = action.default.value if isinstance(action.default, _Unset) else action.default
        if (
            not action.option_strings
            or default in (None, False, argparse.SUPPRESS)
            or "%(default)" in text
            or "default" in text
            or f"({default})" in text
        ):
            return text
        return text + " (default: %(default)s)"


def _given(args, dests) -> list[str]:
    """Replace every :class:`_Unset` default in ``args`` by its value; return the
    options among ``dests`` that were given on the command line, as ``--name``."""
    given = []
    for dest in dests:
        value = getattr(args, dest, None)
        if isinstance(value, _Unset):
            setattr(args, dest, value.value)
        elif hasattr(args, dest):
            given.append("--" + dest.replace("_", "-"))
    return given


#: Options that only mean something for the CasADi method (their dests).
_CASADI_ONLY = ("ds", "max_iter")
#: Options of closed-loop certification (their dests): they need --certify.
_CERTIFY_ONLY = ("certify_runs", "certify_margin", "certify_validation_runs")

# The exit code of each verdict is comfort_planner.app.pipeline.Status.exit_code; bad command
# line or input exits with ._cli.EXIT_INPUT (2), an interrupt with 130.


def build_parser() -> argparse.ArgumentParser:
    """The ``plan`` argument parser."""
    p = Parser(
        prog="plan",
        description="Plan a comfort-optimal (ISO 2631-1) trajectory through waypoints.",
        formatter_class=_DefaultsFormatter,
    )
    p.add_argument("waypoints", help="CSV with columns name,x,y,theta (metres, radians)")
    p.add_argument(
        "-o",
        "--output",
        help="write the sampled trajectory CSV here; with --method all one file per "
        "method, NAME.<method>.csv",
    )
    p.add_argument("--report", help="write the JSON report here")
    p.add_argument(
        "--plot",
        metavar="FIG",
        help="write the path (with obstacles, footprint, clearance), profiles and "
        "per-segment a_w here; .png, .svg or .pdf",
    )
    p.add_argument(
        "--method",
        choices=(*method_names(), "all"),
        default="casadi",
        help="timing method, or 'all' to compare them",
    )
    p.add_argument(
        "--obstacles",
        metavar="MAP",
        help="WKT or GeoJSON polygons (m): check the swept footprint, exit 4 on contact",
    )
    p.add_argument("--degrees", action="store_true", help="theta column is in degrees")
    p.add_argument("--dt", type=number, default=0.01, help="output sample period, s")
    p.add_argument("--ds", type=number, default=0.25, help="CasADi grid spacing, m")
    p.add_argument("--max-iter", type=integer, default=3000, help="CasADi/IPOPT iteration limit")
    p.add_argument(
        "--tuning",
        choices=("fast", "full"),
        default="fast",
        help="how toppra and ruckig tune their bounds to the a_w bound: fast or "
        "full (exhaustive search, several times slower)",
    )
    add_limit_options(p)
    add_boundary_options(p.add_argument_group("boundary states (default: rest to rest)"))
    t = p.add_argument_group("closed-loop verification (smc)")
    t.add_argument(
        "--track",
        action="store_true",
        help="verify the plan with the simulated SM-TT tracker; the report gains 'track'",
    )
    t.add_argument(
        "--certify",
        choices=("closed-loop",),
        default=None,
        help="closed-loop: track the plan on N seeded realisations of the chair, tighten "
        "every segment whose tracked a_w exceeds the bound, re-plan until all hold, then "
        "check on fresh seeds; implies --track (casadi only; exit 5 when refused)",
    )
    t.add_argument(
        "--certify-runs",
        type=integer,
        default=3,
        metavar="N",
        help="closed-loop certification: realisations per iteration",
    )
    t.add_argument(
        "--certify-margin",
        type=number,
        default=0.025,
        metavar="F",
        help="closed-loop certification: segments are tightened to aw_max/(1 + F)",
    )
    t.add_argument(
        "--certify-validation-runs",
        type=integer,
        default=10,
        metavar="V",
        help="closed-loop certification: fresh realisations (another seed) the "
        "certificate is checked on",
    )
    t.add_argument("--track-output", metavar="CSV", help="write the tracking time series here")
    t.add_argument(
        "--track-plot",
        metavar="FIG",
        help="write Figs. 9, 11, 12 of the tracking here; .png, .svg or .pdf",
    )
    before = {a.dest for a in p._actions}
    add_tracking_options(t)
    track_only = tuple(a.dest for a in p._actions if a.dest not in before)
    # Options that need another one: their defaults are marked so run() can tell
    # "not given" from "given the default value".
    p.set_defaults(
        _track_only=track_only,
        **{d: _Unset(p.get_default(d)) for d in (*track_only, *_CASADI_ONLY, *_CERTIFY_ONLY)},
    )
    return p


def _timing(args):
    from comfort_planner.app.pipeline import TimingOptions

    if not 1e-3 <= args.ds <= 10.0:
        raise UsageError(f"plan: --ds must be between 1e-3 and 10 m, got {args.ds}")
    if args.max_iter < 1:
        raise UsageError(f"plan: --max-iter must be at least 1, got {args.max_iter}")
    return TimingOptions(ds=args.ds, max_iter=args.max_iter, tuning=args.tuning)


def _stops_line(report: dict) -> str | None:
    b = report.get("boundary")
    if not b or not (b["stops_s"] or b["dwell"]):
        return None
    stops = ", ".join(f"{s:.2f} m" for s in b["stops_s"]) or "none"
    dwell = ", ".join(f"{d['dwell_s']:g} s at {d['s']:.2f} m" for d in b["dwell"]) or "none"
    return f"stops (v = 0): {stops}; dwell: {dwell}"


def _segment_table(report: dict) -> str:
    k = report["limits"]["k_factor"]
    width = max([8, *(len(s["name"]) for s in report["segments"])])
    rows = [
        f"{'segment':>{width}} {'length m':>9} {'time s':>8} {'k·a_wx':>7} {'k·a_wy':>7} "
        f"{'a_w':>7}  comfort   (m/s², k = {k:g} on both axes: "
        "a_w = √((k·a_wx)² + (k·a_wy)²))"
    ]
    for s in report["segments"]:
        rows.append(
            f"{s['name']:>{width}} {s['length_m']:9.2f} {s['duration_s']:8.2f} "
            f"{k * s['a_wx']:7.3f} {k * s['a_wy']:7.3f} {s['a_w']:7.3f}  {s['comfort']}"
        )
    fw = report["frequency_weighted"]
    bound = report["limits"]["aw_max"]
    held = "hold" if report["verification"]["ok"] else "VIOLATED"
    rows.append(
        f"{report['method']}: trip {report['duration_s']:.2f} s over {report['length_m']:.2f} m, "
        f"worst segment a_w {report['worst_segment_a_w']:.3f} m/s² (bound {bound:g}), "
        f"Wd-weighted a_w {fw['a_w']:.3f} m/s², "
        f"planned in {report['planning_time_s'] * 1e3:.0f} ms, limits {held}"
    )
    stops = _stops_line(report)
    if stops:
        rows.append(stops)
    ignored = report["solver"].get("ignored")
    if ignored:  # what a baseline cannot honour of the boundary states
        rows.append(f"{report['method']} ignores: " + "; ".join(ignored))
    return "\n".join(rows)


def _comparison_table(reports: dict) -> str:
    head = (
        f"{'method':>7} {'trip s':>8} {'ratio':>6} {'worst a_w':>9} {'Wd a_w':>7} {'|a_t|':>6} "
        f"{'|a_n|':>6} {'jerk_t':>9} {'jerk_n':>7} {'plan ms':>8}  limits"
    )
    ref = reports.get("casadi", next(iter(reports.values())))["duration_s"]
    tunings = {r["solver"]["tuning"] for r in reports.values() if r["solver"].get("tuning")}
    rows = [head]
    for name, r in reports.items():
        pk = r["peaks"]
        rows.append(
            f"{name:>7} {r['duration_s']:8.2f} {r['duration_s'] / ref:6.3f} "
            f"{r['worst_segment_a_w']:9.3f} {r['frequency_weighted']['a_w']:7.3f} {pk['a_t']:6.3f} "
            f"{pk['a_n']:6.3f} {_fmt_jerk(r):>9} {pk['jerk_n']:7.3f} "
            f"{r['planning_time_s'] * 1e3:8.0f}  "
            + (
                "hold"
                if r["verification"]["ok"]
                else "violated: "
                + ", ".join(c["name"] for c in r["verification"]["checks"] if not c["ok"])
            )
        )
    if tunings:
        rows.append(f"baselines tuned: {', '.join(sorted(tunings))} (--tuning fast|full)")
    return "\n".join(rows)


def _fmt_jerk(report: dict) -> str:
    """The report's tangential jerk peak; "unbounded" where it is null (a_t jumps)."""
    jt = report["peaks"]["jerk_t"]
    return "unbounded" if jt is None else f"{jt:.3f}"


def cases(args) -> list:
    """The :class:`~comfort_planner.app.pipeline.Case` of each method ``plan`` runs."""
    from comfort_planner.app.pipeline import Case
    from comfort_planner.io.formats import figure_format

    track_only = _given(args, getattr(args, "_track_only", ()))
    casadi_only = _given(args, _CASADI_ONLY)
    certify_only = _given(args, _CERTIFY_ONLY)
    if certify_only and not args.certify:
        raise UsageError(f"plan: {', '.join(certify_only)} need --certify closed-loop")
    certify = None
    if args.certify:
        if args.method != "casadi":
            raise UsageError(
                f"plan: --certify closed-loop needs --method casadi (per-segment a_w bounds), "
                f"not {args.method}"
            )
        args.track = True  # certified for the chair the tracking options describe
        from comfort_planner.app.certification import ClosedLoopCertification

        try:
            certify = ClosedLoopCertification(
                runs=args.certify_runs,
                margin=args.certify_margin,
                validation_runs=args.certify_validation_runs,
            )
        except ValueError as exc:
            raise UsageError(f"plan: --certify: {exc}") from None
    check_outputs(  # before any work: no output on an input, on another output, on a device
        "plan",
        [
            *(
                ("-o", out)
                for out in (
                    _trajectory_files(args.output, list(method_names()), args.method == "all")
                    if args.output
                    else [None]
                )
            ),
            ("--report", args.report),
            ("--plot", args.plot),
            ("--track-output", args.track_output),
            ("--track-plot", args.track_plot),
        ],
        [args.waypoints, args.obstacles, getattr(args, "markers", None)],
    )
    if not 1e-4 <= args.dt <= 1.0:
        raise UsageError(f"plan: --dt must be between 1e-4 and 1 s, got {args.dt}")
    if (args.track_output or args.track_plot) and not args.track:
        raise UsageError("plan: --track-output and --track-plot need --track")
    if track_only and not args.track:
        raise UsageError(f"plan: {', '.join(track_only)} need --track")
    if casadi_only and args.method not in ("casadi", "all"):
        raise UsageError(
            f"plan: {', '.join(casadi_only)} only apply to --method casadi (or all), "
            f"not {args.method}"
        )
    for fig in (args.plot, args.track_plot):
        if fig:
            try:
                figure_format(fig)
            except FigureFormatError as exc:
                raise UsageError(f"plan: {exc}") from None
    limits = limits_from_args(args, "plan")
    timing = _timing(args)
    start, end = boundary_from_args(args, "plan")
    try:
        track_opts = (
            tracking_options(args, prog="plan", route_path=args.waypoints, limits=limits)
            if args.track
            else None
        )
    except ValueError as exc:  # a UsageError from tracking_options passes as it is
        raise UsageError(str(exc)) from None
    names = list(method_names()) if args.method == "all" else [args.method]
    return [
        Case(
            route=args.waypoints,
            method=name,
            limits=limits,
            timing=timing,
            obstacles=args.obstacles,
            track=track_opts,
            trials=args.trials if args.track else 1,
            dt=args.dt,
            degrees=args.degrees,
            start=start,
            end=end,
            certify=certify,
        )
        for name in names
    ]


def run(args) -> int:
    """Run ``plan`` on parsed arguments; returns the exit code.

    Each method is one :func:`~comfort_planner.app.pipeline.run_case`. Bad input (2) or a
    failed planner (3) stops with one line on stderr and writes nothing. A collision (4)
    writes only the report and the figure (contact marked). A plan outside its limits or
    a tracked run that does not settle is printed and written with its verdict, and
    exits 5 after one line on stderr saying why.
    """
    from comfort_planner.app.pipeline import Status, run_case, worst_status
    from comfort_planner.io.formats import figure_format
    from comfort_planner.io.progress import Progress

    results = {}
    all_cases = cases(args)
    # Ticking: one long stage (an 800-waypoint solve, 100 trials) still shows it runs.
    with Progress("plan", total=len(all_cases), tick=True) as progress:
        for i, case in enumerate(all_cases):
            name = case.method_name
            result = run_case(case, stage=lambda st, m=name: progress.advance(0, f"{m}: {st}"))
            if result.status is Status.BAD_INPUT:
                raise UsageError(f"plan: {result.error}")
            if result.status is Status.PLANNER_FAILED:
                print(cli_terms(f"plan: {result.error}"), file=sys.stderr)
                return result.status.exit_code
            results[case.method_name] = result
            following = all_cases[i + 1].method_name if i + 1 < len(all_cases) else ""
            progress.advance(
                note=f"{case.method_name} done" + (f", {following} running" if following else "")
            )
    names = list(results)
    trajs = {name: r.trajectory for name, r in results.items()}
    reports = {name: r.report for name, r in results.items()}
    tracks = {name: r.tracking for name, r in results.items() if r.tracking is not None}
    status = worst_status(r.status for r in results.values())
    collided = status is Status.COLLISION

    if args.method == "all":
        print(_comparison_table(reports))
        report = {"status": status.value, "methods": reports}
    else:
        report = reports[args.method]
        print(_segment_table(report))
    for r in results.values():
        if r.certification is not None:
            print(r.certification.table())
    if tracks:
        from comfort_planner.cli.track import tracking_text

        for name, result in tracks.items():
            text = tracking_text(result)
            print(f"track {name}:" + ("\n" if args.trials > 1 else " ") + text)
    if args.obstacles is not None:
        clear = reports[names[0]]["obstacles"]["segments"]
        print(
            "min clearance m: "
            + ", ".join(
                f"{c['name']} " + ("contact" if c["collides"] else f"{c['min_clearance_m']:.2f}")
                for c in clear
            )
        )

    route = results[names[0]].route
    sweep_main = results[names[0]].clearance
    track_main = None
    if tracks:
        from comfort_planner.cli.track import first_run

        # The first method's run (or, if its tracking failed, the first that ran).
        track_main = first_run(tracks.get(names[0]) or next(iter(tracks.values())))
    outputs = []
    csv_files = []
    if args.output and not collided:
        csv_files = _trajectory_files(args.output, names, args.method == "all")
        for dest, name in zip(csv_files, names, strict=True):
            outputs.append((dest, lambda f, t=trajs[name]: write_trajectory_csv(t, f, args.dt)))
    if args.report:
        outputs.append((args.report, lambda f: f.write_text(json.dumps(report, indent=2) + "\n")))
    if args.plot:
        # With --track and no --track-plot, the tracking figure goes below the plan's.
        stacked = track_main if tracks and not args.track_plot else None
        fmt = figure_format(args.plot)
        outputs.append((args.plot, lambda f: _save_plot(trajs, route, f, fmt, stacked, sweep_main)))
    if args.track_output and track_main is not None and not collided:
        from smc.track import write_track_csv

        outputs.append((args.track_output, lambda f: write_track_csv(track_main, f)))
    if args.track_plot and track_main is not None and not collided:
        outputs.append(
            (args.track_plot, lambda f: _save_track_plot(track_main, f, args.track_plot))
        )
    write_outputs("plan", outputs)
    if len(csv_files) > 1:
        print("trajectories written: " + ", ".join(csv_files))
    skipped = [o for o in (args.output, args.track_output, args.track_plot) if o]
    note = f"; on a collision not written: {', '.join(skipped)}" if collided and skipped else ""
    for r in results.values():
        if not r.ok:
            extra = note if r.status is Status.COLLISION else ""
            note = "" if extra else note
            print(cli_terms(f"plan: {r.error}{extra}"), file=sys.stderr)
        elif r.warning:  # a degraded navigation is said, not passed over (exit 0)
            print(cli_terms(f"plan: {r.warning}"), file=sys.stderr)
    return status.exit_code


def _trajectory_files(output: str, names: list[str], per_method: bool) -> list[str]:
    """``output`` itself, or with ``--method all`` ``out.<method>.csv`` for ``out.csv``."""
    if not per_method:
        return [output]
    p = Path(output)
    return [str(p.with_name(f"{p.stem}.{name}{p.suffix}")) for name in names]


def _save_plot(trajs: dict, route, path: Path, fmt: str, track=None, sweep=None) -> None:
    """The plan figure in ``fmt``; with ``track`` (a TrackResult) the tracking figure is
    stacked below; with ``sweep`` the obstacles, footprint and clearance are drawn."""
    from comfort_planner.plots.layout import save_figure, save_stacked
    from comfort_planner.plots.plan import comparison_figure, plan_figure

    fig = (
        comparison_figure(trajs, route, sweep=sweep)
        if len(trajs) > 1
        else plan_figure(next(iter(trajs.values())), route, sweep=sweep)
    )
    if track is None:
        save_figure(fig, path, fmt)
        return
    from smc.plots import tracking_figure

    save_stacked([fig, tracking_figure(track)], path, fmt)


def _save_track_plot(track, path: Path, dest: str) -> None:
    """Figs. 9, 11, 12 of ``track`` in the format ``dest``'s suffix says."""
    from comfort_planner.io.formats import figure_format
    from comfort_planner.plots.layout import save_figure
    from smc.plots import tracking_figure

    save_figure(tracking_figure(track), path, figure_format(dest))


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``plan`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).
    """
    return run_main("plan", build_parser, run, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
