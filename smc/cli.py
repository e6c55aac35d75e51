"""``track``: verify a trajectory CSV in closed loop with the simulated wheelchair.

    track traj.csv --init-error=-1,-1,0 -o track.csv --report track.json --plot track.png

The CSV needs at least ``t,x,y,theta,v,omega`` (the planner's own format
``t,s,x,y,theta,kappa,v,omega,a_t,a_n,jerk,segment`` works as is). A Table-2-style line
is printed. Exit codes: 0 success; 2 bad input (one line on stderr naming the file and
row). Outputs are written only on success, all together, atomically.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

__all__ = ["main", "build_parser", "add_tracking_options", "tracking_options"]

EXIT_OK, EXIT_INPUT = 0, 2


class UsageError(Exception):
    """Bad command line: one line, exit 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line instead of usage + message
        raise UsageError(f"{self.prog}: {message}")


def _triple(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected xe,ye,theta_e (m, m, rad), got {text!r}"
        ) from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"expected three finite numbers xe,ye,theta_e, got {text!r}"
        )
    return values  # type: ignore[return-value]


def add_tracking_options(p: argparse.ArgumentParser) -> None:
    """The closed-loop options shared by ``track`` and ``plan --track``."""
    p.add_argument(
        "--init-error",
        type=_triple,
        default=(0.0, 0.0, 0.0),
        metavar="XE,YE,TH",
        help="initial error in the desired frame, m,m,rad; write --init-error=-1,-1,0",
    )
    p.add_argument(
        "--controller",
        choices=("smtt", "smtt-paper", "kanayama"),
        default="smtt",
        help="smtt: sliding mode with the corrected surface (default); smtt-paper: as "
        "printed (diverges for ye < 0); kanayama: Kanayama et al. 1990",
    )
    p.add_argument(
        "--reaching",
        choices=("constant", "proportional", "power"),
        default="proportional",
        help="reaching law, eq. 8 / 9 / 10 (default proportional, eq. 9)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument(
        "--extra-time",
        type=float,
        default=0.0,
        help="keep simulating this long after the trajectory ends, s (0)",
    )


def tracking_options(args: argparse.Namespace, prog: str = "track"):
    """:class:`~smc.track.TrackOptions` from parsed :func:`add_tracking_options` flags."""
    from .controller import ReachingLaw
    from .track import ControllerKind, TrackOptions

    if not (math.isfinite(args.extra_time) and args.extra_time >= 0.0):
        raise UsageError(
            f"{prog}: --extra-time must be a non-negative number, got {args.extra_time}"
        )
    return TrackOptions(
        controller=ControllerKind(args.controller),
        reaching=ReachingLaw(args.reaching),
        init_error=args.init_error,
        seed=args.seed,
        extra_time=args.extra_time,
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``track`` argument parser."""
    p = _Parser(
        prog="track",
        description="Track a trajectory CSV with the simulated wheelchair and report "
        "the paper's Table-2 figures.",
    )
    p.add_argument("trajectory", help="CSV with at least t,x,y,theta,v,omega (SI units)")
    add_tracking_options(p)
    p.add_argument("-o", "--output", help="write the tracking time series CSV here")
    p.add_argument("--report", help="write the JSON report here")
    p.add_argument("--plot", help="write a PNG with errors and velocities (Figs. 9, 11, 12)")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``track`` on parsed arguments; returns the exit code."""
    from comfort_planner.io import AtomicOutputs

    from .reference import read_trajectory_csv
    from .track import table2_line, track_trajectory, write_track_csv

    options = tracking_options(args)
    reference = read_trajectory_csv(args.trajectory)
    result = track_trajectory(reference, options)
    outs = AtomicOutputs()

    def add(dest: str, writer) -> None:
        try:
            outs.add(dest, writer)
        except OSError as exc:
            raise UsageError(f"track: cannot write {dest}: {exc.strerror or exc}") from None

    try:
        if args.output:
            add(args.output, lambda p: write_track_csv(result, p))
        if args.report:
            report = {"trajectory": str(args.trajectory), **result.report()}
            add(
                args.report,
                lambda p: Path(p).write_text(json.dumps(report, indent=2) + "\n", "utf-8"),
            )
        if args.plot:
            from .plots import plot_tracking

            add(args.plot, lambda p: plot_tracking(result.simulation, p))
    except BaseException:
        outs.discard()
        raise
    outs.commit()
    print(table2_line(result))
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Console entry point of ``track``; returns the exit code."""
    from .reference import TrajectoryFileError

    try:
        args = build_parser().parse_args(argv)
        return run(args)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_INPUT
    except TrajectoryFileError as exc:
        print(f"track: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as exc:
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"track: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_INPUT
    except ValueError as exc:
        print(
            f"track: {str(exc).splitlines()[0] if str(exc) else 'invalid input'}", file=sys.stderr
        )
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("track: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
