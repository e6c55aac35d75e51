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

from .io import AtomicOutputs

__all__ = [
    "EXIT_INPUT",
    "EXIT_LIMITS",
    "EXIT_INTERRUPTED",
    "UsageError",
    "Parser",
    "run_main",
    "write_outputs",
]

#: Exit code of a bad command line or input file.
EXIT_INPUT = 2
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


def run_main(
    prog: str,
    build_parser: Callable[[], argparse.ArgumentParser],
    run: Callable[[argparse.Namespace], int],
    argv: list[str] | None,
) -> int:
    """Parse ``argv`` with ``build_parser()``, call ``run`` and return its exit code.

    A :class:`UsageError` is printed (one line, stderr) and gives :data:`EXIT_INPUT`;
    ``KeyboardInterrupt`` prints ``"<prog>: interrupted"`` and gives
    :data:`EXIT_INTERRUPTED`. Any other exception propagates to the caller.
    """
    try:
        args = build_parser().parse_args(argv)
        return run(args)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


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
            except OSError as exc:
                raise UsageError(f"{prog}: cannot write {dest}: {exc.strerror or exc}") from None
        try:
            outs.commit()
        except OSError as exc:
            where = exc.filename or "output"
            raise UsageError(f"{prog}: cannot write {where}: {exc.strerror or exc}") from None
    except BaseException:
        outs.discard()
        raise
