"""What the ``plan`` and ``track`` console scripts share: one-line usage errors, outputs.

Both report a bad command line or input as one line on stderr (``"<prog>: <message>"``)
and exit 2, and an interrupt as ``"<prog>: interrupted"`` with exit 130. Both write
their output files with :func:`write_outputs`: all of them or none.

The library's messages name its own parameters (``ds=0.5``, ``degrees=True``, …), never
a command-line option; every line a front end prints passes :func:`cli_terms`, which
names the option that sets each parameter instead (:data:`LIBRARY_TERMS`).
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable, Iterable
from pathlib import Path

from comfort_planner.errors import EXIT_INPUT, EXIT_INTERRUPTED, OutputError
from comfort_planner.io.inputs import parse_number
from comfort_planner.io.outputs import AtomicOutputs
from comfort_planner.io.outputs import check_outputs as _check_outputs

__all__ = [
    "LIBRARY_TERMS",
    "cli_terms",
    "UsageError",
    "Parser",
    "run_main",
    "write_outputs",
    "number",
    "integer",
    "check_outputs",
    "add_limit_options",
    "limits_from_args",
]


#: How library messages name a parameter, and the command-line option that sets it.
LIBRARY_TERMS: tuple[tuple[str, str], ...] = (
    ("(NavigationMode.MARKERS)", "(--navigation markers)"),
    ("(with_navigation(..., gyro=YawGyro()))", "(--gyro)"),
    ("(CasadiTiming(ds=...))", "(--ds)"),
    ("ds=", "--ds "),
    ("dt=", "--dt "),
    ("v_max=", "--v-max "),
    ("degrees=True", "--degrees"),
)
_TERMS = [(re.compile(r"(?<![\w.-])" + re.escape(lib)), cli) for lib, cli in LIBRARY_TERMS]


def cli_terms(message: str) -> str:
    """``message`` with every library parameter of :data:`LIBRARY_TERMS` replaced by the
    command-line option that sets it (``"use ds=5 or more"`` → ``"use --ds 5 or more"``).

    Parameters
    ----------
    message : str
        A library error or warning message.
    """
    for pattern, option in _TERMS:
        message = pattern.sub(option, message)
    return message


class UsageError(Exception):
    """Bad command line or input file: ``str`` is the one line printed, exit 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser that raises :class:`UsageError` instead of printing usage."""

    def error(self, message: str):  # one line, not usage + message + SystemExit
        """Raise :class:`UsageError` ``"<prog>: <message>"`` instead of printing usage.

        Parameters
        ----------
        message : str
            argparse's description of what is wrong.
        """
        raise UsageError(f"{self.prog}: {message}")


def number(text: str) -> float:
    """``argparse`` ``type=`` for a number option: the grammar of the input files.

    ASCII decimal only (``1.5``, ``-2e-3``): no ``_``, no other scripts' digits, no
    ``nan``/``inf``, finite (see :func:`comfort_planner.io.inputs.parse_number`).

    Parameters
    ----------
    text : str
        The option's value as typed.
    """
    try:
        return parse_number(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def integer(text: str) -> int:
    """``argparse`` ``type=`` for an integer option: ASCII digits with an optional sign.

    Parameters
    ----------
    text : str
        The option's value as typed.
    """
    s = text.strip()
    if not (s[:1] in "+-" and s[1:].isascii() and s[1:].isdigit() or s.isascii() and s.isdigit()):
        raise argparse.ArgumentTypeError(f"not an integer: {text[:40]!r}")
    if len(s) > 18:
        raise argparse.ArgumentTypeError(f"integer {text[:40]!r} is too large")
    return int(s)


def check_outputs(prog: str, outputs, inputs=()) -> None:
    """Refuse unsafe outputs before any work (see :func:`comfort_planner.io.outputs.check_outputs`).

    Parameters
    ----------
    prog : str
        Program name for the message.
    outputs : iterable of (option, path or None)
        The output options, e.g. ``[("-o", args.output), ("--report", args.report)]``.
    inputs : iterable of path or None
        The input files.

    Raises
    ------
    UsageError
        ``"<prog>: <option> <path>: <reason>"``.
    """
    try:
        _check_outputs(
            [(o, p) for o, p in outputs if p is not None], [p for p in inputs if p is not None]
        )
    except OutputError as exc:
        raise UsageError(f"{prog}: cannot write {exc}") from None


def run_main(
    prog: str,
    build_parser: Callable[[], argparse.ArgumentParser],
    run: Callable[[argparse.Namespace], int],
    argv: list[str] | None,
) -> int:
    """Parse ``argv`` with ``build_parser()``, call ``run`` and return its exit code.

    A :class:`UsageError` is printed (one line, stderr) and gives :data:`EXIT_INPUT`;
    ``KeyboardInterrupt`` — Ctrl-C, and SIGTERM or SIGHUP, which are turned into one while
    ``run`` runs so that it cleans up the same way — prints ``"<prog>: interrupted"`` and
    gives :data:`EXIT_INTERRUPTED`. Any other exception propagates to the caller.

    Parameters
    ----------
    prog : str
        Program name, the prefix of every message.
    build_parser : callable
        Builds the program's argument parser.
    run : callable
        Runs the parsed arguments and returns the exit code.
    argv : list of str or None
        Command-line arguments (``None``: ``sys.argv[1:]``).
    """
    import warnings

    from comfort_planner.io.outputs import signals_interrupt

    def one_line(message, category, filename, lineno, file=None, line=None):
        text = cli_terms(" ".join(str(message).split()))
        print(f"{prog}: warning: {text}", file=sys.stderr)

    try:
        with signals_interrupt(), warnings.catch_warnings():
            warnings.showwarning = one_line  # a warning is one line too, no source echo
            args = build_parser().parse_args(argv)
            return run(args)
    except UsageError as exc:
        print(cli_terms(str(exc)), file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def write_outputs(prog: str, outputs: Iterable[tuple[str, Callable[[Path], None]]]) -> None:
    """Write every ``(destination, writer)`` pair, all together or not at all.

    Each writer is called with a temporary path next to its destination
    (:class:`~comfort_planner.io.outputs.AtomicOutputs`); the files are moved into place only
    after every writer has succeeded.

    Parameters
    ----------
    prog : str
        Program name for the message.
    outputs : iterable of (str, callable)
        Each destination path with the function that writes it to a given path.

    Raises
    ------
    UsageError
        ``"<prog>: cannot write <destination>: <reason>"`` if a destination cannot be
        written (missing folder, a folder in its place, no permission). Nothing is left
        behind.
    """
    outs = AtomicOutputs()
    try:
        for dest, writer in outputs:
            try:
                outs.add(dest, writer)
            except OutputError as exc:
                raise UsageError(f"{prog}: cannot write {exc}") from None
            except OSError as exc:
                raise UsageError(f"{prog}: cannot write {dest}: {exc.strerror or exc}") from None
        try:
            outs.commit()
        except OutputError as exc:
            raise UsageError(f"{prog}: cannot write {exc}") from None
        except OSError as exc:
            where = exc.filename or "output"
            raise UsageError(f"{prog}: cannot write {where}: {exc.strerror or exc}") from None
    except BaseException:
        outs.discard()
        raise


def add_limit_options(p: argparse.ArgumentParser) -> None:
    """The comfort and actuator limit options that ``plan`` and ``verify`` share.

    ``--aw-max``, ``--v-max``, ``--a-max``, ``--jerk-max`` and ``--k-factor``, with the
    defaults of :class:`comfort_planner.limits.Limits`, read with :func:`number`.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The parser (or argument group) to extend.
    """
    p.add_argument("--aw-max", type=number, default=0.31, help="per-segment a_w bound, m/s²")
    p.add_argument("--v-max", type=number, default=1.5, help="speed bound, m/s")
    p.add_argument("--a-max", type=number, default=1.0, help="peak |a_t|, |a_n| bound, m/s²")
    p.add_argument(
        "--jerk-max", type=number, default=1.0, help="tangential/lateral jerk bound, m/s³"
    )
    p.add_argument(
        "--k-factor",
        type=number,
        default=1.4,
        help="eq. 15 factor on x and y (the paper's 1.4; ISO comfort uses 1.0)",
    )


def add_boundary_options(p) -> None:
    """The boundary-state options that ``plan`` and ``verify`` share.

    ``--start-speed`` (m/s), ``--start-accel`` (m/s²), ``--end-speed`` (m/s or
    ``free``) and ``--end-accel`` (m/s²); the defaults are rest to rest.

    Parameters
    ----------
    p : argparse.ArgumentParser or argument group
        Where to add them.
    """
    p.add_argument("--start-speed", type=number, default=0.0, help="speed at the start, m/s")
    p.add_argument(
        "--start-accel", type=number, default=0.0, help="tangential acceleration at the start, m/s²"
    )
    p.add_argument(
        "--end-speed",
        default="0",
        help="speed at the end, m/s, or 'free' (a planning horizon that stops short)",
    )
    p.add_argument("--end-accel", type=number, default=0.0, help="acceleration at the end, m/s²")


def boundary_from_args(args: argparse.Namespace, prog: str):
    """The start and end :class:`~comfort_planner.trajectory.states.PathState` of
    :func:`add_boundary_options` flags (end ``None`` for ``--end-speed free``).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    prog : str
        Command name for the error line.

    Raises
    ------
    UsageError
        ``"<prog>: <reason>"``: a negative speed, a non-number, ``--end-accel`` with a
        free end.
    """
    from comfort_planner.trajectory.states import PathState

    try:
        start = PathState(args.start_speed, args.start_accel)
        if args.end_speed.strip().lower() == "free":
            if args.end_accel != 0.0:
                raise ValueError("--end-accel needs a numeric --end-speed (not 'free')")
            return start, None
        try:
            v_end = parse_number(args.end_speed)
        except ValueError:
            raise ValueError(
                f"--end-speed must be a number of m/s or 'free', got {args.end_speed!r}"
            ) from None
        return start, PathState(v_end, args.end_accel)
    except ValueError as exc:
        raise UsageError(f"{prog}: {exc}") from None


def limits_from_args(args: argparse.Namespace, prog: str):
    """The :class:`~comfort_planner.limits.Limits` of :func:`add_limit_options` flags.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    prog : str
        Command name for the error line.

    Raises
    ------
    UsageError
        ``"<prog>: <reason>"`` for a limit outside its documented range.
    """
    from comfort_planner.limits import Limits

    try:
        return Limits(
            aw_max=args.aw_max,
            v_max=args.v_max,
            a_max=args.a_max,
            jerk_max=args.jerk_max,
            k_factor=args.k_factor,
        )
    except ValueError as exc:
        raise UsageError(f"{prog}: {exc}") from None
