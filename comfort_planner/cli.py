"""``plan``: waypoints CSV → comfort-optimal trajectory, report and figures.

Exit codes: 0 success; 2 bad input (one line naming the file, row and problem);
3 the timing method failed (with its diagnosis); 4 the swept footprint hits an
obstacle; 5 the plan is outside its limits (the independent verification failed) or
the tracked run never settles. On 2, 3 and 4 nothing is written; on 0 and 5 the outputs
(whose report carries the verdict) are written all together, atomically.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from smc.cli import add_tracking_options, tracking_options

from ._cli import Parser, UsageError, run_main, write_outputs
from .timing import method_names

__all__ = ["main", "write_trajectory_csv"]

# The exit code of each verdict is comfort_planner.pipeline.Status.exit_code; bad command
# line or input exits with ._cli.EXIT_INPUT (2), an interrupt with 130.


def build_parser() -> argparse.ArgumentParser:
    """The ``plan`` argument parser."""
    p = Parser(
        prog="plan",
        description="Plan a comfort-optimal (ISO 2631-1) trajectory through waypoints.",
    )
    p.add_argument("waypoints", help="CSV with columns name,x,y,theta (metres, radians)")
    p.add_argument("-o", "--output", help="write the sampled trajectory CSV here")
    p.add_argument("--report", help="write the JSON report here")
    p.add_argument("--plot", help="write a PNG with the path, profiles and per-segment a_w")
    p.add_argument(
        "--method",
        choices=(*method_names(), "all"),
        default="casadi",
        help="timing method, or 'all' to compare them (default casadi)",
    )
    p.add_argument(
        "--obstacles",
        metavar="MAP",
        help="WKT or GeoJSON polygons (m): check the swept footprint, exit 4 on contact",
    )
    p.add_argument("--degrees", action="store_true", help="theta column is in degrees")
    p.add_argument("--dt", type=float, default=0.01, help="output sample period, s (0.01)")
    p.add_argument("--ds", type=float, default=0.25, help="CasADi grid spacing, m (0.25)")
    p.add_argument("--max-iter", type=int, default=3000, help="CasADi/IPOPT iteration limit")
    p.add_argument(
        "--tuning",
        choices=("fast", "full"),
        default="fast",
        help="how toppra and ruckig tune their bounds to the a_w bound: fast (default) or "
        "full (exhaustive search, several times slower)",
    )
    p.add_argument("--aw-max", type=float, default=0.31, help="per-segment a_w bound, m/s²")
    p.add_argument("--v-max", type=float, default=1.5, help="speed bound, m/s")
    p.add_argument("--a-max", type=float, default=1.0, help="peak |a_t|, |a_n| bound, m/s²")
    p.add_argument(
        "--jerk-max", type=float, default=1.0, help="tangential/lateral jerk bound, m/s³"
    )
    p.add_argument(
        "--k-factor",
        type=float,
        default=1.4,
        help="eq. 15 factor on x and y (1.4 as in the paper; ISO comfort uses 1.0)",
    )
    t = p.add_argument_group("closed-loop verification (smc)")
    t.add_argument(
        "--track",
        action="store_true",
        help="verify the plan with the simulated SM-TT tracker; the report gains 'track'",
    )
    t.add_argument("--track-output", metavar="CSV", help="write the tracking time series here")
    t.add_argument("--track-plot", metavar="PNG", help="write Figs. 9, 11, 12 of the tracking here")
    add_tracking_options(t)
    return p


def write_trajectory_csv(traj, path: Path, dt: float) -> None:
    """Write ``traj`` sampled at ``dt`` with the columns of :data:`CSV_COLUMNS`.

    Values are written with 17 significant digits so finite differences of the file
    reproduce the trajectory's derivatives.
    """
    from .trajectory import CSV_COLUMNS

    smp = traj.sample(dt)
    cols = [smp.column(c) for c in CSV_COLUMNS[:-1]]
    table = np.column_stack(cols)
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(",".join(CSV_COLUMNS) + "\n")
        for row, seg in zip(table, smp.segment, strict=True):
            f.write(",".join(f"{v:.17g}" for v in row) + f",{int(seg)}\n")


def _limits(args):
    from .limits import Limits

    try:
        return Limits(
            aw_max=args.aw_max,
            v_max=args.v_max,
            a_max=args.a_max,
            jerk_max=args.jerk_max,
            k_factor=args.k_factor,
        )
    except ValueError as exc:
        raise UsageError(f"plan: {exc}") from None


def _timing(args):
    from .pipeline import TimingOptions

    if not 1e-3 <= args.ds <= 10.0:
        raise UsageError(f"plan: --ds must be between 1e-3 and 10 m, got {args.ds}")
    if args.max_iter < 1:
        raise UsageError(f"plan: --max-iter must be at least 1, got {args.max_iter}")
    return TimingOptions(ds=args.ds, max_iter=args.max_iter, tuning=args.tuning)


def _segment_table(report: dict) -> str:
    rows = [
        f"{'segment':>8} {'length m':>9} {'time s':>8} {'a_wx':>7} {'a_wy':>7} {'a_w':>7}  comfort"
    ]
    for s in report["segments"]:
        rows.append(
            f"{s['name']:>8} {s['length_m']:9.2f} {s['duration_s']:8.2f} {s['a_wx']:7.3f} "
            f"{s['a_wy']:7.3f} {s['a_w']:7.3f}  {s['comfort']}"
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
    return "\n".join(rows)


def _comparison_table(reports: dict) -> str:
    head = (
        f"{'method':>7} {'trip s':>8} {'ratio':>6} {'worst a_w':>9} {'Wd a_w':>7} {'|a_t|':>6} "
        f"{'|a_n|':>6} {'jerk_t':>7} {'jerk_n':>7} {'plan ms':>8}  limits"
    )
    ref = reports.get("casadi", next(iter(reports.values())))["duration_s"]
    tunings = {r["solver"]["tuning"] for r in reports.values() if r["solver"].get("tuning")}
    rows = [head]
    for name, r in reports.items():
        pk = r["peaks"]
        rows.append(
            f"{name:>7} {r['duration_s']:8.2f} {r['duration_s'] / ref:6.3f} "
            f"{r['worst_segment_a_w']:9.3f} {r['frequency_weighted']['a_w']:7.3f} {pk['a_t']:6.3f} "
            f"{pk['a_n']:6.3f} {_fmt_jerk(r):>7} {pk['jerk_n']:7.3f} "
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
    jt = report["peaks"]["jerk_t"]
    return "inf" if report["solver"].get("jerk_bounded") is False else f"{jt:.3f}"


def cases(args) -> list:
    """The :class:`~comfort_planner.pipeline.Case` of each method ``plan`` runs."""
    from .pipeline import Case

    if not 1e-4 <= args.dt <= 1.0:
        raise UsageError(f"plan: --dt must be between 1e-4 and 1 s, got {args.dt}")
    if (args.track_output or args.track_plot) and not args.track:
        raise UsageError("plan: --track-output and --track-plot need --track")
    if not args.track and (args.navigation != "odometry" or args.markers or args.trials != 1):
        raise UsageError("plan: --navigation, --markers and --trials need --track")
    limits = _limits(args)
    timing = _timing(args)
    try:
        track_opts = (
            tracking_options(args, prog="plan", route_path=args.waypoints) if args.track else None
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
        )
        for name in names
    ]


def run(args) -> int:
    """Run ``plan`` on parsed arguments; returns the exit code.

    Each method is one :func:`~comfort_planner.pipeline.run_case`. Bad input (2), a
    failed planner (3) or a collision (4) stops with one line on stderr and writes
    nothing. A plan outside its limits or a tracked run that does not settle is printed
    and written with its verdict, and exits 5 after one line on stderr saying why.
    """
    from .pipeline import Status, run_case, worst_status

    results = {}
    for case in cases(args):
        result = run_case(case)
        if result.status is Status.BAD_INPUT:
            raise UsageError(f"plan: {result.error}")
        if result.status in (Status.PLANNER_FAILED, Status.COLLISION):
            print(f"plan: {result.error}", file=sys.stderr)
            return result.status.exit_code
        results[case.method_name] = result
    names = list(results)
    trajs = {name: r.trajectory for name, r in results.items()}
    reports = {name: r.report for name, r in results.items()}
    tracks = {name: r.tracking for name, r in results.items() if r.tracking is not None}
    status = worst_status(r.status for r in results.values())

    if args.method == "all":
        print(_comparison_table(reports))
        report = {"status": status.value, "methods": reports}
    else:
        report = reports[args.method]
        print(_segment_table(report))
    if tracks:
        from smc.cli import tracking_text

        for name, result in tracks.items():
            text = tracking_text(result)
            print(f"track {name}:" + ("\n" if args.trials > 1 else " ") + text)
    if args.obstacles is not None:
        clear = reports[names[0]]["obstacles"]["segments"]
        print(
            "min clearance m: "
            + ", ".join(f"{c['name']} {c['min_clearance_m']:.2f}" for c in clear)
        )

    main_traj = trajs[names[0]]
    route = results[names[0]].route
    track_main = None
    if tracks:
        from smc.cli import first_run

        track_main = first_run(tracks[names[0]])
    outputs = []
    if args.output:
        outputs.append((args.output, lambda f: write_trajectory_csv(main_traj, f, args.dt)))
    if args.report:
        outputs.append((args.report, lambda f: f.write_text(json.dumps(report, indent=2) + "\n")))
    if args.plot:
        # With --track and no --track-plot, the tracking figure goes below the plan's.
        stacked = track_main if tracks and not args.track_plot else None
        outputs.append((args.plot, lambda f: _save_plot(trajs, route, f, stacked)))
    if args.track_output:
        from smc.track import write_track_csv

        outputs.append((args.track_output, lambda f: write_track_csv(track_main, f)))
    if args.track_plot:
        from smc.plots import plot_tracking

        outputs.append((args.track_plot, lambda f: plot_tracking(track_main, f)))
    write_outputs("plan", outputs)
    for r in results.values():
        if not r.ok:
            print(f"plan: {r.error}", file=sys.stderr)
    return status.exit_code


def _save_plot(trajs: dict, route, path: Path, track=None) -> None:
    """The plan figure; with ``track`` (a TrackResult) the tracking figure is stacked below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plots import comparison_figure, plan_figure

    fig = (
        comparison_figure(trajs, route)
        if len(trajs) > 1
        else plan_figure(next(iter(trajs.values())), route)
    )
    if track is None:
        fig.savefig(path, format="png", dpi=110)
        plt.close(fig)
        return
    from smc.plots import tracking_figure

    parts = []
    for f in (fig, tracking_figure(track.simulation)):
        f.set_dpi(110)
        f.canvas.draw()
        parts.append(np.asarray(f.canvas.buffer_rgba()))
        plt.close(f)
    width = max(p.shape[1] for p in parts)
    padded = [
        np.pad(p, ((0, 0), (0, width - p.shape[1]), (0, 0)), constant_values=255) for p in parts
    ]
    plt.imsave(path, np.vstack(padded), format="png")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``plan`` console script."""
    return run_main("plan", build_parser, run, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
