"""``verify``: does a trajectory CSV — from this planner or any other — keep its limits?

Reads any CSV with at least ``t, x, y`` (s, m; an optional ``theta`` column, rad, is
checked against the direction of travel), splits it into waypoint segments (by
``--waypoints`` the trajectory must pass, by a ``--segments`` column, by the planner's
``segment`` column when present, else one segment), and runs the project's independent
verification (:func:`comfort_planner.verify_samples`: speed, accelerations, jerks, wheel
speeds and per-segment ISO 2631 a_w recomputed from the positions and times only).

What the motion is judged against comes, option by option, from the command line, else
from the file's own plan header (the ``#`` lines ``plan`` writes above the table:
limits, boundary states, segment names, the waypoints where it rests by design), else
from the defaults (the :class:`~comfort_planner.limits.Limits` defaults, rest at both
ends, no stop): so ``verify out.csv`` on any ``plan`` output needs no option, at any
``--dt``. ``--start-speed``/``--start-accel``/``--end-speed`` (``free``)/``--end-accel``
are as for ``plan``; the stops come from ``--stops``, else the route of ``--waypoints``
(its ``stop``/``dwell_s`` columns), else the header.

Reversing: the ``direction`` column (+1/-1) says which rows the chair drives in
reverse (else the sign of a ``v`` column, another tool's signed speed; else every row
forward). The heading ``theta`` is compared with the direction of each chord between
rows, with that sign; a chord moving against its declared direction is a check of its
own; reverse rows are checked against ``--v-max-reverse`` and ``--a-max-reverse``.

A column holds numbers in every row (a cell that is not a number is refused with its row
and column) or is a text column (labels, left out; but never ``segment`` or ``theta``);
the segment labels must be integers, each segment one run of rows. The checks
are valid at any sampling interval and at any coordinate the planner accepts (±2²³ m;
beyond, or with a sampling too fine for the coordinates' float resolution, the file is
refused with the reason): see :func:`comfort_planner.verify_samples`.

Prints the per-segment a_w table, every other check, and the verdict. Exit codes: 0 every
limit holds; 2 bad input (one line on stderr, nothing written); 5 a limit is violated
(one line on stderr naming each violated limit and segment; the report is still written);
130 interrupted. Nothing else reaches stderr: no warning, no traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

from comfort_planner.cli.common import (
    Parser,
    UsageError,
    add_boundary_options,
    add_limit_options,
    boundary_from_args,
    check_outputs,
    integer,
    number,
    run_main,
    write_outputs,
)
from comfort_planner.errors import (
    EXIT_LIMITS,
    EXIT_OK,
    SampleError,
    SizeError,
    TrajectoryCSVError,
)

__all__ = ["main", "build_parser", "run"]


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows the defaults, except where the help already says what the default is (the
    options whose default is the file's plan header)."""

    def _get_help_string(self, action):
        if action.default is None and "(default:" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


#: Options that default to the file's plan header, then to the library's defaults
#: (command line > plan header > defaults).
_FROM_HEADER = (
    "aw_max", "v_max", "a_max", "jerk_max", "k_factor", "v_max_reverse", "a_max_reverse",
    "start_speed", "start_accel", "end_speed", "end_accel",
)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The ``verify`` argument parser."""
    p = Parser(
        prog="verify",
        description="Check a trajectory CSV (t, x, y at least) against comfort and actuator "
        "limits, recomputing everything from the sampled positions and times.",
        formatter_class=_HelpFormatter,
    )
    p.add_argument("trajectory", help="trajectory CSV: header with t,x,y (s, m), optional theta")
    seg = p.add_mutually_exclusive_group()
    seg.add_argument(
        "--waypoints",
        metavar="CSV",
        help="route CSV name,x,y,theta the trajectory passes in order: segments between them "
        "(default: the 'segment' column if present, else one segment)",
    )
    seg.add_argument(
        "--segments",
        metavar="COLUMN",
        help="integer column giving each row's segment",
    )
    p.add_argument(
        "--waypoint-tol",
        type=number,
        default=0.1,
        help="with --waypoints: largest distance at which a waypoint counts as passed, m",
    )
    p.add_argument("--degrees", action="store_true", help="with --waypoints: theta in degrees")
    add_limit_options(p)
    b = p.add_argument_group("boundary states and stops (default: rest to rest, no stop)")
    add_boundary_options(b)
    b.add_argument(
        "--stops",
        metavar="K[,K...]",
        help="interior waypoints (0 = the first) where the motion rests by design "
        "(default: the stop/dwell_s columns of --waypoints, else the file's plan header, else "
        "none)",
    )
    p.add_argument("--rtol", type=number, default=0.02, help="relative tolerance on every bound")
    p.add_argument("--report", metavar="JSON", help="write the verdict and every check here")
    _defaults_from_header(p)
    return p


def _defaults_from_header(p: argparse.ArgumentParser) -> None:
    """Make the limit and boundary options default to the file's plan header: ``None``
    until :func:`_with_header` fills them, the help naming both defaults."""
    from comfort_planner.limits import Limits

    lim = Limits()
    p.add_argument("--v-max-reverse", type=number, help="speed bound on reverse rows, m/s")
    p.add_argument(
        "--a-max-reverse", type=number, help="peak |a_t|, |a_n| bound on reverse rows, m/s²"
    )
    fallback = {
        "aw_max": lim.aw_max, "v_max": lim.v_max, "a_max": lim.a_max,
        "jerk_max": lim.jerk_max, "k_factor": lim.k_factor,
        "v_max_reverse": lim.v_max_reverse, "a_max_reverse": lim.a_max_reverse,
        "start_speed": 0.0, "start_accel": 0.0, "end_speed": 0, "end_accel": 0.0,
    }  # fmt: skip
    for action in p._actions:  # the shared options, added above with plan's defaults
        if action.dest in _FROM_HEADER:
            action.default = None
            action.help = (
                f"{action.help} (default: the file's plan header, else {fallback[action.dest]:g})"
            )


def _with_header(args: argparse.Namespace, header) -> argparse.Namespace:
    """``args`` with every option of :data:`_FROM_HEADER` not given taken from the plan
    ``header`` (a :class:`~comfort_planner.trajectory.csv_io.PlanHeader` or None), else
    from the defaults; the vehicle of the header is kept in ``args.vehicle``."""
    from comfort_planner.limits import Limits

    out = argparse.Namespace(**vars(args))
    base = header.limits if header is not None else Limits()
    for name in ("aw_max", "v_max", "a_max", "jerk_max", "k_factor", "v_max_reverse",
                 "a_max_reverse"):  # fmt: skip
        if getattr(out, name) is None:
            setattr(out, name, getattr(base, name))
    out.vehicle = base.vehicle
    start = header.start if header is not None else None
    if out.start_speed is None:
        out.start_speed = start.v if start is not None else 0.0
    if out.start_accel is None:
        out.start_accel = start.a if start is not None else 0.0
    if out.end_speed is None and out.end_accel is None and header is not None:
        end = header.end
        out.end_speed = "free" if end is None else repr(end.v)
        out.end_accel = 0.0 if end is None else end.a
    if out.end_speed is None:
        out.end_speed = "0"
    if out.end_accel is None:
        out.end_accel = 0.0
    return out


def _limits(args: argparse.Namespace):
    """The :class:`~comfort_planner.limits.Limits` of the (filled) options."""
    from comfort_planner.limits import Limits

    try:
        return Limits(
            aw_max=args.aw_max,
            v_max=args.v_max,
            a_max=args.a_max,
            jerk_max=args.jerk_max,
            k_factor=args.k_factor,
            vehicle=args.vehicle,
            v_max_reverse=args.v_max_reverse,
            a_max_reverse=args.a_max_reverse,
        )
    except ValueError as exc:
        raise UsageError(f"verify: {exc}") from None


def _directions(table):
    """+1/-1 per row: the ``direction`` column, else the sign of a ``v`` column (another
    tool's signed speed), else ``None`` (every row forward); and where it came from."""
    import numpy as np

    if "direction" in table:
        d = table["direction"]
        bad = np.flatnonzero((d != 1.0) & (d != -1.0))
        if bad.size:
            i = int(bad[0])
            raise UsageError(
                f"verify: {table.source}:{int(table.lines[i])}: column direction: "
                f"{float(d[i])!r} is not +1 (forward) or -1 (reverse)"
            )
        return d.astype(int), "the direction column"
    if "v" in table and np.any(table["v"] < 0.0):
        return np.where(table["v"] < 0.0, -1, 1), "the sign of v"
    return None, None


def _header_segments(args, table, seg, route_stops):
    """With the planner's ``segment`` column and no ``--waypoints``/``--segments``: the
    segment names and the rest waypoints of the plan header (when it has as many
    segments as the column)."""
    from comfort_planner.trajectory.csv_io import Segmentation

    header = table.header
    if header is None or args.waypoints or args.segments or "segment" not in table:
        return seg, route_stops
    if len(header.segment_names) != len(seg.names):
        return seg, route_stops
    names = tuple(header.segment_names)
    return Segmentation(seg.index, names, "column segment, names from the plan header"), tuple(
        k for k in header.stop_waypoints if 0 < k < len(names)
    )


def _segmentation(args, table):
    """The segments of ``table`` and the interior stop waypoints the route names."""
    from comfort_planner.trajectory.csv_io import (
        Segmentation,
        segments_from_column,
        segments_from_waypoints,
    )

    if args.waypoints:
        from comfort_planner.timing.stops import stops_from_route
        from waypoints import WaypointError, load_route

        try:
            route = load_route(args.waypoints, degrees=args.degrees)
        except WaypointError as exc:
            raise UsageError(f"verify: {exc}") from None
        seg = segments_from_waypoints(
            table, route.xy, route.segment_names, args.waypoint_tol, route.names
        )
        last = len(route.waypoints) - 1
        stops = tuple(s.waypoint for s in stops_from_route(route) if 0 < s.waypoint < last)
        return Segmentation(seg.index, seg.names, f"waypoints {args.waypoints}"), stops
    if args.segments:
        return segments_from_column(table, args.segments), ()
    if "segment" in table or "segment" in table.text_columns:
        return segments_from_column(table, "segment"), ()
    import numpy as np

    whole = Segmentation(np.zeros(len(table), dtype=int), ("whole trajectory",), "one segment")
    return whole, ()


def _stops(args, seg, from_route: tuple[int, ...]) -> tuple[int, ...]:
    """``--stops`` (or the route's stops): interior waypoint indices of ``seg``."""
    if args.stops is None:
        return from_route
    try:  # the integer grammar of every option: ASCII digits
        stops = tuple(sorted({integer(k) for k in args.stops.split(",")}))
    except argparse.ArgumentTypeError:
        raise UsageError(
            f"verify: --stops must be waypoint numbers like 1,3, got {args.stops!r}"
        ) from None
    bad = [k for k in stops if not 0 < k < len(seg.names)]
    if bad:
        inner = f"1 to {len(seg.names) - 1}" if len(seg.names) > 1 else "none: one segment"
        raise UsageError(
            f"verify: --stops {bad[0]} is not an interior waypoint of the "
            f"{len(seg.names)} segment(s) ({inner})"
        )
    return stops


def _describe(check) -> str:
    """``"a_w of segment BC 0.352 (limit 0.31)"`` for one violated check."""
    name = check.name
    if name.startswith("a_w "):
        name = f"a_w of segment {name[4:]}"
    return f"{name} {check.value:.4g} (limit {check.limit:.4g})"


def _table(result, seg, durations, limits) -> str:
    width = max(8, *(len(n) for n in seg.names))
    rows = [f"{'segment':>{width}} {'time s':>8} {'a_w m/s²':>9} {'bound':>6}  verdict"]
    for name, dur in zip(seg.names, durations, strict=True):
        try:
            c = result.get(f"a_w {name}")
        except KeyError:  # a segment with fewer than two samples is not checked
            rows.append(f"{name:>{width}} {dur:8.2f} {'-':>9} {limits.aw_max:6.3g}  too short")
            continue
        verdict = "ok" if c.ok else "VIOLATED"
        rows.append(f"{name:>{width}} {dur:8.2f} {c.value:9.3f} {c.limit:6.3g}  {verdict}")
    others = [c for c in result.checks if not c.name.startswith("a_w ")]
    cw = max(len(c.name) for c in others)
    rows.append("")
    rows.append(f"{'check':<{cw}} {'value':>10} {'limit':>10}  verdict")
    for c in others:
        verdict = "ok" if c.ok else "VIOLATED"
        rows.append(f"{c.name:<{cw}} {c.value:10.4g} {c.limit:10.4g}  {verdict}")
    return "\n".join(rows)


def run(args) -> int:
    """Run ``verify`` on parsed arguments; returns the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed :func:`build_parser` arguments.
    """
    import numpy as np

    from comfort_planner.trajectory.csv_io import read_trajectory_csv
    from comfort_planner.verification.checks import MOTION_AGAINST, verify_samples

    check_outputs("verify", [("--report", args.report)], [args.trajectory, args.waypoints])
    given = _with_header(args, None)  # the options alone, checked before any reading
    _limits(given)
    boundary_from_args(given, "verify")
    if not (np.isfinite(args.waypoint_tol) and args.waypoint_tol > 0):
        raise UsageError(f"verify: --waypoint-tol must be positive, got {args.waypoint_tol}")
    if not (np.isfinite(args.rtol) and 0 <= args.rtol < 1):
        raise UsageError(f"verify: --rtol must be in [0, 1), got {args.rtol}")
    try:  # one bounded read; the plan header comes with the table
        table = read_trajectory_csv(args.trajectory)
        seg, route_stops = _segmentation(args, table)
    except TrajectoryCSVError as exc:
        raise UsageError(f"verify: {exc}") from None
    filled = _with_header(args, table.header)  # command line > plan header > defaults
    limits = _limits(filled)
    start, end = boundary_from_args(filled, "verify")
    seg, route_stops = _header_segments(args, table, seg, route_stops)
    direction, direction_source = _directions(table)
    if len(table) < 4:
        raise UsageError(
            f"verify: {args.trajectory}: needs at least 4 rows to recompute jerk, "
            f"found {len(table)}"
        )
    t = table["t"]
    if "theta" in table.text_columns:
        raise UsageError(f"verify: {args.trajectory}: column theta holds text, not headings (rad)")
    theta = table["theta"] if "theta" in table else None
    stops = _stops(args, seg, route_stops)
    try:  # samples the checks cannot judge (coordinates, float resolution): exit 2
        result = verify_samples(
            t,
            table["x"],
            table["y"],
            seg.index,
            limits,
            theta=theta,
            direction=direction,
            segment_names=seg.names,
            rtol=args.rtol,
            start=(start.v, start.a),
            end=None if end is None else (end.v, end.a),
            stop_waypoints=stops,
        )
    except (SampleError, SizeError) as exc:
        raise UsageError(f"verify: {args.trajectory}: {exc}") from None
    bounds = np.concatenate([np.flatnonzero(np.diff(seg.index)) + 1, [t.size - 1]])
    starts = np.concatenate([[0], bounds[:-1]])
    durations = t[bounds] - t[starts]

    failures = result.failures()
    print(
        f"verify: {args.trajectory}: {len(table)} samples over {t[-1] - t[0]:.2f} s, "
        f"{len(seg.names)} segment(s) from {seg.source}"
        + ("; judged against its plan header" if table.header is not None else "")
        + (f"; reverse rows from {direction_source}" if direction_source else "")
    )
    if result.stride > 1:
        print(
            f"judged on every {result.stride}th sample (and the last): the coordinates' "
            "resolution cannot carry the derivatives at the file's own step"
        )
    print(_table(result, seg, durations, limits))
    if failures:
        print(f"verdict: LIMITS VIOLATED ({len(failures)} of {len(result.checks)} checks)")
    else:
        print(f"verdict: all {len(result.checks)} checks hold")
    if args.report:
        report = {
            "trajectory": str(args.trajectory),
            "ok": result.ok,
            "limits": limits.as_dict(),
            "rtol": args.rtol,
            "segmentation": seg.source,
            "plan_header": table.header is not None,
            "directions": direction_source or "every row forward",
            "boundary": {
                "start": start.as_dict(),
                "end": None if end is None else end.as_dict(),
                "stop_waypoints": list(stops),
            },
            "segments": [
                {"name": n, "duration_s": float(d)}
                for n, d in zip(seg.names, durations, strict=True)
            ],
            "verification": result.as_dict(),
        }
        text = json.dumps(report, indent=2) + "\n"
        write_outputs("verify", [(args.report, lambda f: f.write_text(text))])
    if failures:
        hint = ""
        if direction is None and any(c.name == MOTION_AGAINST for c in failures):
            hint = (
                "; if the chair reverses there, declare it with a direction column "
                "(+1/-1) or a signed v"
            )
        print(
            f"verify: {args.trajectory}: limits violated: "
            + "; ".join(_describe(c) for c in failures)
            + hint,
            file=sys.stderr,
        )
        return EXIT_LIMITS
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``verify`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).
    """
    return run_main("verify", build_parser, run, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
