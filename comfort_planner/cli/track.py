"""``track``: verify a trajectory CSV in closed loop with the simulated wheelchair.

    track traj.csv --init-error=-1,-1,0 -o track.csv --report track.json --plot track.png

    track traj.csv --navigation markers --markers path1_markers.csv --trials 3 --seed 0

The CSV needs at least ``t,x,y,theta,v,omega`` (the planner's own format
``t,s,x,y,theta,kappa,v,omega,a_t,a_n,jerk,segment`` works as is), in SI units and
radians (``--degrees`` for angles in degrees). Its columns are checked against each
other (heading against the direction of motion, v against ds/dt, ω against dθ/dt); a
mismatch exits 2 naming the likely unit mistake (degrees, km/h, milliseconds). Only
regular files up to 32 MiB are read; a run longer than
:data:`smc.simulation.MAX_STEPS` controller steps exits 2 with the figure. A
Table-2-style line is printed; with ``--trials N`` (one vectorised batch seeded S) a
table with Table 3's columns per trial and their average, plus the true pose errors,
and the JSON report becomes
``{"trajectory": …, "trials": [report_i, …], "average": {…}}``. ``--navigation
markers`` fuses magnetic-marker detections in an EKF (:mod:`smc.ekf`); the markers come
from ``--markers FILE`` or ``<trajectory>_markers.csv`` next to the trajectory. The
simulated chair has typical odometry errors unless ``--odometry-errors ideal``.
The run is judged against documented, configurable thresholds
(:class:`smc.verdict.TrackThresholds`): settling within ``--settle-max``, the controller's
error after settling within ``--error-max``, the tracked a_w of every waypoint segment
(eq. 15 with ``--k-factor`` of the chair's true 5 ms accelerations over the segment's
planned window; the windows come from the CSV's ``segment`` column, else the whole
trajectory is one window) within ``--aw-max`` — no tolerance unless ``--aw-tolerance``
gives one —, and the true footprint within ``--true-clearance`` of the reference
(default a doorway's 0.0675 m). A per-segment table (planned beside tracked, eq. 15 and
Wd) is printed; the JSON ``verdict`` lists every check with its value and limit, and
``segments`` the per-segment figures. ``--command-shaping`` chooses what the wheel
loops receive (default the reference at the 5 ms inner rate plus the held correction).
With markers the EKF's integrity monitor (``--integrity on|off``, :mod:`smc.integrity`)
reports the navigation as ok / degraded / lost: lost fails the run (the verdict's
"navigation not lost" check), degraded passes and is said on stderr; the JSON
``verdict.navigation`` carries the state. ``--fault KIND:ARGS`` (repeatable,
:func:`smc.faults.parse_fault`) injects a fault the filter is not told of;
``--trial-variation plausible`` draws per trial what a real trial does not control
(:mod:`smc.variation`).
Exit codes: 0 the run holds its thresholds; 2 bad input (one line on stderr naming the
file and row, nothing written); 5 the run does not settle or exceeds a threshold (the
outputs are written, the reason is printed on stderr). Outputs are written all together,
atomically.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from comfort_planner.cli.common import (
    Parser,
    UsageError,
    check_outputs,
    cli_terms,
    integer,
    number,
    run_main,
    write_outputs,
)
from comfort_planner.errors import EXIT_INPUT, EXIT_LIMITS, FigureFormatError
from comfort_planner.io.inputs import parse_number

__all__ = [
    "main",
    "build_parser",
    "add_tracking_options",
    "tracking_options",
    "run_tracking",
    "first_run",
    "tracking_report",
    "tracking_text",
]

EXIT_OK = 0  # bad input: EXIT_INPUT (2), from comfort_planner.cli.common


def _triple(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(parse_number(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected xe,ye,theta_e (m, m, rad), got {text!r}"
        ) from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"expected three finite numbers xe,ye,theta_e, got {text!r}"
        )
    return values  # type: ignore[return-value]


def _pair(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        values = tuple(parse_number(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected R,L in per cent, got {text!r}") from None
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected two finite numbers R,L, got {text!r}")
    return values  # type: ignore[return-value]


def _plant(args: argparse.Namespace, prog: str):
    """The simulated chair from ``--odometry-errors`` and its overrides."""
    import dataclasses

    from smc.plant import EncoderParameters, OdometryErrors, PlantParameters

    ideal = args.odometry_errors == "ideal"
    errors = OdometryErrors() if ideal else OdometryErrors.typical()
    plant = PlantParameters(errors=errors) if ideal else PlantParameters.realistic(errors)
    try:
        if args.wheel_radius_error is not None:
            r, left = args.wheel_radius_error
            errors = dataclasses.replace(
                errors, wheel_radius_right=r / 100.0, wheel_radius_left=left / 100.0
            )
        if args.track_error is not None:
            errors = dataclasses.replace(errors, track_width=args.track_error / 100.0)
        body = plant.body
        if args.floor_roughness is not None:
            body = dataclasses.replace(body, rolling_resistance_std=args.floor_roughness)
        encoder = plant.encoder
        if args.encoder_counts is not None:
            if not 1 <= args.encoder_counts <= 10**9:
                raise ValueError(
                    f"--encoder-counts must be from 1 to 1e9, got {args.encoder_counts}"
                )
            encoder = EncoderParameters(counts_per_wheel_rev=args.encoder_counts)
        return dataclasses.replace(plant, errors=errors, body=body, encoder=encoder)
    except ValueError as exc:
        raise UsageError(f"{prog}: {exc}") from None


class _AppendFault(argparse.Action):
    """``append`` that also works when ``plan`` marks the default as not given."""

    def __call__(self, parser, namespace, values, option_string=None):
        cur = getattr(namespace, self.dest, None)
        setattr(namespace, self.dest, [*(cur if isinstance(cur, list) else []), values])


def add_tracking_options(p: argparse.ArgumentParser) -> None:
    """The closed-loop options shared by ``track`` and ``plan --track``.

    Parameters
    ----------
    p : argparse.ArgumentParser or argument group
        Where to add them.
    """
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
    p.add_argument("--seed", type=integer, default=0, help="random seed (0)")
    p.add_argument(
        "--extra-time",
        type=number,
        default=0.0,
        help="keep simulating this long after the trajectory ends, s (0)",
    )
    p.add_argument(
        "--navigation",
        choices=("odometry", "markers"),
        default="odometry",
        help="pose estimation: odometry only (Table 2, default) or the EKF fusing odometry "
        "with magnetic markers (Table 3)",
    )
    p.add_argument(
        "--markers",
        metavar="FILE",
        help="marker CSV name,x,y (m) for --navigation markers; default "
        "<route>_markers.csv next to the route (or trajectory) file",
    )
    p.add_argument(
        "--trials",
        type=integer,
        default=1,
        metavar="N",
        help="N trials as one vectorised batch seeded by --seed (the paper made 3); print "
        "a Table-3 row per trial and the average (1)",
    )
    p.add_argument(
        "--odometry-errors",
        choices=("typical", "ideal"),
        default="typical",
        help="simulated chair: typical wheel-radius/track mismatch, slip and a rough floor "
        "(default) or an ideal one (encoder quantisation only)",
    )
    p.add_argument(
        "--latency",
        type=integer,
        default=1,
        metavar="N",
        help="controller periods between reading the encoders and the drives applying the "
        "command (1; 0 = the paper's idealisation)",
    )
    p.add_argument(
        "--yaw-rate-max",
        type=number,
        default=1.0,
        metavar="W",
        help="comfort limit on the SM-TT recovery yaw rate, rad/s (1; the reference's own "
        "yaw rate always passes)",
    )
    p.add_argument(
        "--settle-max",
        type=number,
        default=15.0,
        metavar="S",
        help="verdict: the run must settle (|(xe, ye)| < 5 cm to the end) within S s (15)",
    )
    p.add_argument(
        "--error-max",
        type=number,
        default=None,
        metavar="M",
        help="verdict: max |xe|, |ye| after settling, m (0.065; 0.15 with --navigation "
        "markers, whose fixes move the estimate)",
    )
    p.add_argument(
        "--aw-tolerance",
        type=number,
        default=0.0,
        metavar="F",
        help="verdict: the tracked a_w of a segment may exceed the a_w bound by this "
        "fraction (0: none; the verdict says so when one is given)",
    )
    p.add_argument(
        "--true-clearance",
        default="doorway",
        metavar="doorway|corridor|none|M",
        help="verdict: largest sideways excursion of the true footprint beyond the "
        "reference footprint after settling: doorway (ADA 404.2.3, 815 mm clear: 0.0675 m "
        "for the 0.68 m chair, default), corridor (ADA 403.5.1, 915 mm: 0.1175 m), none "
        "(not checked) or metres",
    )
    p.add_argument(
        "--command-shaping",
        choices=("reference-5ms", "held"),
        default="reference-5ms",
        help="what the wheel loops receive: the reference at the 5 ms inner rate plus the "
        "held 50 ms sliding-mode correction (reference-5ms, default; drives with an "
        "interpolated set-point mode) or the 50 ms command held (held)",
    )
    p.add_argument(
        "--wheel-radius-error",
        type=_pair,
        default=None,
        metavar="R,L",
        help="true wheel radii differ from the nominal by R and L per cent, right and left "
        "(default from --odometry-errors: 0.3,0.1 typical); write --wheel-radius-error=2,0",
    )
    p.add_argument(
        "--track-error",
        type=number,
        default=None,
        metavar="P",
        help="true track width differs from the nominal by P per cent (1 typical)",
    )
    p.add_argument(
        "--encoder-counts",
        type=integer,
        default=None,
        metavar="N",
        help="encoder counts per wheel revolution (64000: 500 lines x 4 x 32:1 gear)",
    )
    p.add_argument(
        "--floor-roughness",
        type=number,
        default=None,
        metavar="S",
        help="relative random variation of the rolling resistance per 5 ms step, seen by "
        "the encoders (0.5; 0 with --odometry-errors ideal)",
    )
    p.add_argument(
        "--ekf-calibrate",
        nargs="?",
        const="on",
        choices=("on", "off"),
        default=None,
        help="with --navigation markers: estimate the wheel-radius and track errors online "
        "as augmented EKF states (on, the default) or use the 3-state filter (off)",
    )
    p.add_argument(
        "--gyro",
        action="store_true",
        default=None,
        help="with --navigation markers: the chair carries a yaw-rate gyro (MEMS, "
        "0.015 deg/s/sqrt(Hz), bias 0.05 deg/s, scale 1 %%) and the EKF takes the heading "
        "from it, its bias and scale as two more states (immune to wheel slip and radius "
        "errors; needs --ekf-calibrate on, the default)",
    )
    p.add_argument(
        "--false-rate",
        type=number,
        default=None,
        metavar="PER_M",
        help="false marker detections (magnetic distortions) per metre travelled (0.05)",
    )
    p.add_argument(
        "--integrity",
        choices=("on", "off"),
        default=None,
        help="with --navigation markers: the navigation-integrity monitor (smc.integrity: "
        "gyro re-estimate, marker exclusion, ok/degraded/lost in the report and verdict; "
        "on, the default) or the filter without it (off)",
    )
    p.add_argument(
        "--fault",
        action=_AppendFault,
        default=None,
        metavar="KIND:ARGS",
        help="inject a fault the filter is not told of (repeatable; smc.faults): "
        "gyro-bias-step:T,RATE (RATE rad/s, or 0.5deg for deg/s), gyro-scale-step:T,DS, "
        "displaced-marker:M4,DX,DY (m), missing-marker:M4, track-width:F, radius:R,L, "
        "radius-step:T,R,L, slip-bursts:RATE,LOSS,DURATION; T s from the start, "
        "relative errors as fractions (gyro and marker faults need --navigation markers, "
        "gyro faults --gyro)",
    )
    p.add_argument(
        "--trial-variation",
        choices=("none", "plausible"),
        default="none",
        help="per-trial random start placement (2 cm, 1 deg), tyre radii (0.1 %%), "
        "command jitter (5 ms) and castor orientation (smc.variation): none (default) or "
        "plausible",
    )
    p.add_argument(
        "--miss-rate",
        type=number,
        default=None,
        metavar="P",
        help="probability that the ruler misses a marker under it (0.02)",
    )


def tracking_options(args: argparse.Namespace, prog: str = "track", route_path=None, limits=None):
    """:class:`~smc.track.TrackOptions` from parsed :func:`add_tracking_options` flags.

    The tracked a_w uses the eq.-15 factor and is judged against the a_w bound of
    ``limits`` (a :class:`comfort_planner.limits.Limits`; ``plan`` passes its own) or,
    without it, ``args.k_factor`` and ``args.aw_max`` (both CLIs define them; 1.4 and
    0.31 if absent).

    ``route_path`` is the route (``plan``) or trajectory (``track``) file: with
    ``--navigation markers`` and no ``--markers``, the markers are read from
    ``<route>_markers.csv`` next to it. The number of trials is ``args.trials``
    (:func:`run_tracking`).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    prog : str
        Program name for error messages.
    route_path : str or os.PathLike, optional
        The route or trajectory file (for the default markers).
    limits : comfort_planner.limits.Limits, optional
        Its ``k_factor``, ``aw_max`` (m/s²) and ``a_max`` (m/s²) replace those of ``args``.
    """
    import dataclasses

    from smc.controller import ReachingLaw, SMTTGains
    from smc.msr import MagneticRuler
    from smc.navigation import NavigationMode, with_navigation
    from smc.simulation import CommandShaping
    from smc.track import ControllerKind, TrackOptions
    from smc.verdict import TrackThresholds
    from waypoints import WaypointError, load_markers, markers_path_for

    if not (math.isfinite(args.extra_time) and args.extra_time >= 0.0):
        raise UsageError(
            f"{prog}: --extra-time must be a non-negative number, got {args.extra_time}"
        )
    if args.trials < 1:
        raise UsageError(f"{prog}: --trials must be at least 1, got {args.trials}")
    if not 0 <= args.latency <= 100:
        raise UsageError(f"{prog}: --latency must be an integer from 0 to 100, got {args.latency}")
    if args.seed < 0:
        raise UsageError(f"{prog}: --seed must be a non-negative integer, got {args.seed}")
    mode = NavigationMode(args.navigation)
    if mode is not NavigationMode.MARKERS:
        for flag, value in (("--markers", args.markers), ("--false-rate", args.false_rate),
                            ("--miss-rate", args.miss_rate),
                            ("--ekf-calibrate", args.ekf_calibrate),
                            ("--gyro", args.gyro),
                            ("--integrity", getattr(args, "integrity", None))):  # fmt: skip
            if value is not None:
                raise UsageError(f"{prog}: {flag} needs --navigation markers")
    plant = _plant(args, prog)
    if getattr(args, "trial_variation", "none") == "plausible":
        from smc.variation import TrialVariation

        plant = dataclasses.replace(plant, variation=TrialVariation.plausible())
    if limits is not None:
        k_factor, aw_max, a_max = limits.k_factor, limits.aw_max, limits.a_max
    else:
        k_factor, aw_max = getattr(args, "k_factor", 1.4), getattr(args, "aw_max", 0.31)
        a_max = getattr(args, "a_max", 1.0)
    for flag, value in (("--k-factor", k_factor), ("--aw-max", aw_max), ("--a-max", a_max),
                        ("--yaw-rate-max", args.yaw_rate_max)):  # fmt: skip
        if not (math.isfinite(value) and value > 0.0):
            raise UsageError(f"{prog}: {flag} must be a positive number, got {value}")
    try:
        thresholds = TrackThresholds(
            settle_time_s=args.settle_max,
            error_after_settling_m=0.065 if args.error_max is None else args.error_max,
            aw_max=aw_max,
            aw_tolerance=args.aw_tolerance,
            true_clearance_m=_clearance(args.true_clearance, prog),
        )
    except ValueError as exc:
        raise UsageError(f"{prog}: {exc}") from None
    options = TrackOptions(
        controller=ControllerKind(args.controller),
        reaching=ReachingLaw(args.reaching),
        init_error=args.init_error,
        seed=args.seed,
        extra_time=args.extra_time,
        latency=args.latency,
        plant=plant,
        k_factor=k_factor,
        a_max=a_max,
        thresholds=thresholds,
        smtt_gains=SMTTGains(accel_limit=a_max, yaw_rate_limit=args.yaw_rate_max),
        shaping=CommandShaping(args.command_shaping),
    )
    if mode is NavigationMode.ODOMETRY:
        return _with_cli_faults(options, args, prog)
    ruler = MagneticRuler()
    try:
        if args.false_rate is not None:
            ruler = dataclasses.replace(ruler, false_rate=args.false_rate)
        if args.miss_rate is not None:
            ruler = dataclasses.replace(ruler, miss_rate=args.miss_rate)
    except ValueError as exc:
        raise UsageError(f"{prog}: {exc}") from None
    if args.markers is not None:
        path = Path(args.markers)
    elif route_path is not None:
        path = markers_path_for(route_path)
    else:
        raise UsageError(f"{prog}: --navigation markers needs --markers FILE")
    if not path.is_file():
        raise UsageError(
            f"{prog}: --navigation markers: no marker file {path} (give --markers FILE)"
        )
    try:
        markers = load_markers(path)
    except WaypointError as exc:
        raise UsageError(f"{prog}: {exc}") from None
    from smc.ekf_parameters import EKFParameters
    from smc.gyro import YawGyro

    params = EKFParameters(calibrate=args.ekf_calibrate != "off")
    if getattr(args, "integrity", None) == "off":
        params = dataclasses.replace(params, integrity=None)
    if args.gyro and not params.calibrate:
        raise UsageError(f"{prog}: --gyro needs the calibrating EKF (not --ekf-calibrate off)")
    gyro = YawGyro() if args.gyro else None
    options = with_navigation(options, mode, markers, ruler=ruler, params=params, gyro=gyro)
    if args.error_max is not None:  # given explicitly: it holds with markers too
        options = dataclasses.replace(options, thresholds=thresholds)
    return _with_cli_faults(options, args, prog)


def _with_cli_faults(options, args: argparse.Namespace, prog: str):
    """``options`` with the ``--fault`` values injected (:func:`smc.faults.with_faults`)."""
    from smc.faults import parse_fault, with_faults

    specs = getattr(args, "fault", None)
    if not specs:
        return options
    try:
        return with_faults(options, [parse_fault(t) for t in specs])
    except ValueError as exc:
        raise UsageError(f"{prog}: --fault: {exc}") from None


def _clearance(text: str, prog: str) -> float | None:
    """``--true-clearance``: doorway, corridor, none or metres."""
    from smc.verdict import CORRIDOR_CLEARANCE_M, DOORWAY_CLEARANCE_M

    named = {"doorway": DOORWAY_CLEARANCE_M, "corridor": CORRIDOR_CLEARANCE_M, "none": None}
    key = str(text).strip().lower()
    if key in named:
        return named[key]
    try:
        value = parse_number(key)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value > 0.0):
        raise UsageError(
            f"{prog}: --true-clearance must be doorway, corridor, none or a positive "
            f"distance in metres, got {text!r}"
        )
    return value


def run_tracking(reference, options, trials: int = 1):
    """One :class:`~smc.track.TrackResult` (``trials == 1``) or a
    :class:`~smc.navigation.TrialsResult` with seeds ``options.seed + i``.

    Parameters
    ----------
    reference : smc.reference.Reference
        The trajectory to track.
    options : smc.track.TrackOptions
        Tracker and simulation options.
    trials : int
        Number of trials (seeds ``options.seed + i``).
    """
    from smc.navigation import run_trials
    from smc.track import track_trajectory

    if trials == 1:
        return track_trajectory(reference, options)
    return run_trials(reference, options, trials)


def first_run(result):
    """The :class:`~smc.track.TrackResult` of a run, or of the first trial.

    Parameters
    ----------
    result : TrackResult or TrialsResult
        One run or a set of trials.
    """
    from smc.navigation import TrialsResult

    return result.results[0] if isinstance(result, TrialsResult) else result


def tracking_report(result) -> dict:
    """Plain-JSON report: ``TrackResult.report()`` for one run, ``{"trials": [...],
    "average": {...}}`` for trials.

    Parameters
    ----------
    result : TrackResult or TrialsResult
        One run or a set of trials.
    """
    return result.report()


def tracking_text(result) -> str:
    """What the CLIs print: the Table-2 line (plus a navigation line with markers) for one
    run, the Table-3 table for trials.

    Parameters
    ----------
    result : TrackResult or TrialsResult
        One run or a set of trials.
    """
    from smc.navigation import TrialsResult
    from smc.track import segment_table, table2_line

    if isinstance(result, TrialsResult):
        mode = result.mode.value
        return result.table(f"{len(result.results)} trials, {mode} navigation")
    text = table2_line(result) + "\n" + segment_table(result) + "\n" + _checks_line(result)
    nav = result.navigation_summary()
    if nav["mode"] == "markers":
        d = nav["detections"]
        est = result.estimation
        text += (
            f"\nnavigation markers: {d['accepted']} detections accepted, {d['rejected']} "
            f"rejected ({d['false_rejected']} of {d['false_rejected'] + d['false_accepted']} "
            f"false markers rejected), {d['missed_by_ruler']} missed by the ruler; "
            f"max |true - estimated position| {est.max_position:.3f} m"
        )
        nav_status = result.navigation_status()
        if nav_status.monitored:
            text += f"\nnavigation integrity: {nav_status.flag or 'ok'}"
    return text


def _checks_line(result) -> str:
    """One line: every verdict check with its value and limit."""

    def fmt(c) -> str:
        value = "-" if c.value is None else f"{c.value:.4g}"
        limit = "-" if c.limit is None else f"{c.limit:.4g}"
        return f"{c.name} {value} / {limit} {c.unit} {'ok' if c.ok else 'FAILED'}"

    verdict = result.verdict()
    note = next((c.note for c in verdict.checks if "tolerance" in c.note), "")
    tol = "; " + note.split("; ")[-1] if "tolerance" in note else ""
    return "checks (value / limit): " + "; ".join(fmt(c) for c in verdict.checks) + tol


def build_parser() -> argparse.ArgumentParser:
    """The ``track`` argument parser."""
    p = Parser(
        prog="track",
        description="Track a trajectory CSV with the simulated wheelchair and report "
        "the paper's Table-2 figures.",
    )
    p.add_argument("trajectory", help="CSV with at least t,x,y,theta,v,omega (SI units)")
    add_tracking_options(p)
    p.add_argument(
        "--degrees",
        action="store_true",
        help="the angle columns are in degrees: theta (deg), omega (deg/s), omega_dot (deg/s²)",
    )
    p.add_argument(
        "--k-factor",
        type=number,
        default=1.4,
        help="eq. 15 factor on x and y of the tracked a_w (1.4 as in the paper; give the plan's)",
    )
    p.add_argument(
        "--aw-max",
        type=number,
        default=0.31,
        help="verdict: bound on the tracked a_w, m/s² (0.31, the planner's default)",
    )
    p.add_argument(
        "--a-max",
        type=number,
        default=1.0,
        help="comfort limit on the SM-TT recovery: |dv_c/dt| and |v_c ω_c|, m/s² (1.0, "
        "the planner's default)",
    )
    p.add_argument("-o", "--output", help="write the tracking time series CSV here")
    p.add_argument("--report", help="write the JSON report here")
    p.add_argument("--plot", help="write a PNG with errors and velocities (Figs. 9, 11, 12)")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``track`` on parsed arguments; returns the exit code."""
    from smc.reference import read_trajectory_csv
    from smc.track import write_track_csv

    fmt = None
    if args.plot:  # the extension decides the format; others refused before any work
        from comfort_planner.io.formats import figure_format

        try:
            fmt = figure_format(args.plot)
        except FigureFormatError as exc:
            raise UsageError(f"track: {exc}") from None
    check_outputs(  # no output on an input, on another output, on a device
        "track",
        [("-o", args.output), ("--report", args.report), ("--plot", args.plot)],
        [args.trajectory, getattr(args, "markers", None)],
    )
    options = tracking_options(args, route_path=args.trajectory)
    reference = read_trajectory_csv(args.trajectory, degrees=args.degrees)
    from comfort_planner.io.progress import Progress

    with Progress("track", total=1, tick=True) as progress:  # a line only if it takes > 1 s
        runs = f"{args.trials} trials as one batch" if args.trials > 1 else "one run"
        progress.advance(0, f"simulating {runs}")
        outcome = run_tracking(reference, options, args.trials)
        progress.advance(1, "done")
    result = first_run(outcome)
    outputs = []
    if args.output:
        outputs.append((args.output, lambda p: write_track_csv(result, p)))
    if args.report:
        report = {"trajectory": str(args.trajectory), **tracking_report(outcome)}
        outputs.append(
            (
                args.report,
                lambda p: Path(p).write_text(json.dumps(report, indent=2) + "\n", "utf-8"),
            )
        )
    if args.plot:
        from smc.plots import plot_tracking

        outputs.append((args.plot, lambda p: plot_tracking(result, p, format=fmt)))
    write_outputs("track", outputs)
    print(tracking_text(outcome))
    verdict = outcome.verdict()
    if not verdict.clean:  # a degraded navigation is said, not passed over (exit 0)
        print(f"track: {args.trajectory}: {verdict.describe()}", file=sys.stderr)
    return EXIT_OK if verdict.ok else EXIT_LIMITS


def main(argv: list[str] | None = None) -> int:
    """Console entry point of ``track``; returns the exit code.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).
    """
    try:
        return run_main("track", build_parser, run, argv)
    except ValueError as exc:
        # Imported here, not at the top: smc.reference pulls in scipy.interpolate, which
        # `track --help` does not need.
        from smc.reference import TrajectoryFileError

        if isinstance(exc, TrajectoryFileError):
            print(cli_terms(f"track: {exc}"), file=sys.stderr)
            return EXIT_INPUT
        line = str(exc).splitlines()[0] if str(exc) else "invalid input"
        print(cli_terms(f"track: {line}"), file=sys.stderr)
        return EXIT_INPUT
    except OSError as exc:
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"track: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_INPUT


if __name__ == "__main__":
    sys.exit(main())
