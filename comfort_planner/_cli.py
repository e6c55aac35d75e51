"""What the ``plan`` and ``track`` console scripts share: one-line usage errors, outputs.

Both report a bad command line or input as one line on stderr (``"<prog>: <message>"``)
and exit 2, and an interrupt as ``"<prog>: interrupted"`` with exit 130. Both write
their output files with :func:`write_outputs`: all of them or none.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterable
from pathlib import Path

from .io import AtomicOutputs, OutputError, parse_number
from .io import check_outputs as _check_outputs

__all__ = [
    "EXIT_OK",
    "EXIT_INPUT",
    "EXIT_PLANNER",
    "EXIT_COLLISION",
    "EXIT_LIMITS",
    "EXIT_INTERRUPTED",
    "UsageError",
    "Parser",
    "run_main",
    "write_outputs",
    "number",
    "integer",
    "check_outputs",
]

#: Exit code of success.
EXIT_OK = 0
#: Exit code of a bad command line or input file.
EXIT_INPUT = 2
#: Exit code of a planner or solver that failed.
EXIT_PLANNER = 3
#: Exit code of a planned or driven footprint that touches an obstacle.
EXIT_COLLISION = 4
#: Exit code of a result outside its limits (a baseline that violates, verification
#: failed, a tracked run that does not settle or exceeds its documented thresholds).
EXIT_LIMITS = 5
#: Exit code after Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    """Bad command line or input file: ``str`` is the one line printed, exit 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser that raises :class:`UsageError` instead of printing usage."""

    def error(self, message: str):  # one line, not usage + message + SystemExit
        raise UsageError(f"{self.prog}: {message}")


def number(text: str) -> float:
    """``argparse`` ``type=`` for a number option: the grammar of the input files.

    ASCII decimal only (``1.5``, ``-2e-3``): no ``_``, no other scripts' digits, no
    ``nan``/``inf``, finite (see :func:`comfort_planner.io.parse_number`).
    """
    try:
        return parse_number(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def integer(text: str) -> int:
    """``argparse`` ``type=`` for an integer option: ASCII digits with an optional sign."""
    s = text.strip()
    if not (s[:1] in "+-" and s[1:].isascii() and s[1:].isdigit() or s.isascii() and s.isdigit()):
        raise argparse.ArgumentTypeError(f"not an integer: {text[:40]!r}")
    if len(s) > 18:
        raise argparse.ArgumentTypeError(f"integer {text[:40]!r} is too large")
    return int(s)


def check_outputs(prog: str, outputs, inputs=()) -> None:
    """Refuse unsafe outputs before any work (see :func:`comfort_planner.io.check_outputs`).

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


def _terminate(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def run_main(
    prog: str,
    build_parser: Callable[[], argparse.ArgumentParser],
    run: Callable[[argparse.Namespace], int],
    argv: list[str] | None,
) -> int:
    """Parse ``argv`` with ``build_parser()``, call ``run`` and return its exit code.

    A :class:`UsageError` is printed (one line, stderr) and gives :data:`EXIT_INPUT`;
    ``KeyboardInterrupt`` — Ctrl-C, and SIGTERM, which is turned into one while ``run``
    runs so that it cleans up the same way — prints ``"<prog>: interrupted"`` and gives
    :data:`EXIT_INTERRUPTED`. Any other exception propagates to the caller.
    """
    import signal

    old = None
    try:
        old = signal.signal(signal.SIGTERM, _terminate)
    except (ValueError, OSError, AttributeError):  # not the main thread
        old = None
    import warnings

    def one_line(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        print(f"{prog}: warning: {text}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line  # a warning is one line too, no source echo
            args = build_parser().parse_args(argv)
            return run(args)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def write_outputs(prog: str, outputs: Iterable[tuple[str, Callable[[Path], None]]]) -> None:
    """Write every ``(destination, writer)`` pair, all together or not at all.

    Each writer is called with a temporary path next to its destination
    (:class:`~comfort_planner.io.AtomicOutputs`); the files are moved into place only
    after every writer has succeeded.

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
