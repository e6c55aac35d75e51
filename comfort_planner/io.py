"""Files in and out that cannot hurt: bounded non-blocking input, all-or-nothing output.

Input (:func:`read_input_text`)
    A file is opened with ``O_NONBLOCK``, checked with ``fstat`` and read only if it is a
    regular file of at most ``max_bytes`` (default
    :data:`comfort_planner.sizing.MAX_INPUT_BYTES`, 8 MiB). A FIFO, a device
    (``/dev/zero``), a socket or a folder is refused at once: nothing ever blocks or
    reads without end.

Numbers (:func:`parse_number`)
    One grammar for files and command-line options: an ASCII decimal literal
    ``[+-]digits[.digits][e[+-]digits]`` — no ``_`` separators, no digits of other
    scripts, no ``nan``/``inf``/hex — whose value is finite.

Output (:class:`AtomicOutputs`, :func:`check_outputs`)
    * Each output is written to a temporary file in its destination's folder and moved
      into place with :func:`os.replace` only after *every* output has been produced.
      The renames are the only step that touches the destinations; if one fails, the
      destinations already replaced are restored from hard-link backups taken just
      before (all-or-nothing). The residual window: a crash (SIGKILL, power loss)
      *between* two renames leaves the first output new and the second old, with the
      backups ``.<name>.*.bak`` left next to them.
    * SIGTERM (and SIGHUP) are turned into :class:`KeyboardInterrupt` while outputs are
      pending, so temporary files are removed exactly as on Ctrl-C.
    * Only regular files are replaced. A destination that exists and is not a regular
      file (a device such as ``/dev/null``, a FIFO, a socket, a folder) is refused.
    * A symbolic link is written *through*: the link stays and its target (which must
      be, or become, a regular file) is replaced. A hard-linked destination is replaced
      by a new file (the other names keep the old content), like every atomic writer.
    * An existing destination keeps its permission bits; a new one gets ``0666 & ~umask``
      like :func:`open`. A destination that exists but is not writable by the user, or
      has no write bit at all (mode 0444, even for root), is refused, although its
      folder would allow the rename.
    * :func:`check_outputs` refuses, before any work, an output that names an input
      file or another output (same file after resolving links, or the same inode).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import stat
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

__all__ = [
    "InputError",
    "OutputError",
    "AtomicOutputs",
    "atomic_outputs",
    "read_input_text",
    "parse_number",
    "NUMBER_PATTERN",
    "check_outputs",
]

#: The one number grammar (ASCII only, no ``_``).
NUMBER_PATTERN = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)


class InputError(ValueError):
    """An input file cannot be read; ``str`` is one line naming the file and the reason."""


class OutputError(OSError):
    """An output cannot be written safely; ``str`` is one line naming the file and why."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else "cannot write output"


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def read_input_text(
    path: str | os.PathLike, max_bytes: int | None = None, what: str = "file"
) -> str:
    """Read a small UTF-8 text file (BOM removed) without ever blocking or reading without end.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    max_bytes : int, optional
        Largest accepted size, bytes (default :data:`comfort_planner.sizing.MAX_INPUT_BYTES`).
    what : str
        What the file is (``"waypoint file"``), for messages.

    Returns
    -------
    str

    Raises
    ------
    InputError
        ``"<path>: cannot read <what>: <reason>"`` if it does not exist, is not a regular
        file (FIFO, device, socket, folder), is larger than ``max_bytes`` or is not UTF-8.
    """
    from .sizing import MAX_INPUT_BYTES

    limit = MAX_INPUT_BYTES if max_bytes is None else int(max_bytes)
    name = os.fspath(path)

    def fail(reason: str) -> InputError:
        return InputError(f"{name}: cannot read {what}: {reason}")

    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(name, flags | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise fail(exc.strerror or str(exc)) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise fail(f"it is {_kind(st.st_mode)}, not a regular file")
        if st.st_size > limit:
            raise fail(f"{st.st_size} bytes, more than the maximum {limit}")
        chunks, total = [], 0
        while True:
            try:
                chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            except BlockingIOError:  # pragma: no cover - regular files do not block
                raise fail("reading would block") from None
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise fail(f"more than the maximum {limit} bytes")
    except OSError as exc:
        raise fail(exc.strerror or str(exc)) from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise fail(
            f"not UTF-8 text: invalid byte 0x{data[exc.start]:02x} at offset {exc.start}"
        ) from None


def parse_number(text: str) -> float:
    """Parse one number of the shared grammar (see the module docstring).

    Parameters
    ----------
    text : str
        The number as text; surrounding whitespace is ignored.

    Raises
    ------
    ValueError
        One line: ``"not a number: '1_5'"``, ``"'1e400' overflows"``, ``"non-finite value 'nan'"``.
    """
    s = text.strip() if isinstance(text, str) else text
    if not isinstance(s, str):
        raise ValueError(f"not a number: {text!r}")
    if NUMBER_PATTERN.fullmatch(s):
        value = float(s)
        if math.isfinite(value):
            return value
        raise ValueError(f"{_short(s)!r} overflows to {value}")
    if s.lower().lstrip("+-") in {"nan", "inf", "infinity"}:
        raise ValueError(f"non-finite value {_short(s)!r} (NaN/inf not allowed)")
    raise ValueError(f"not a number: {_short(s)!r} (plain ASCII decimal, e.g. 1.5 or 2e-3)")


def _short(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- outputs


def _identity(path: Path) -> tuple[str, tuple[int, int] | None]:
    """Resolved path and (device, inode) if it exists."""
    resolved = os.path.realpath(path)
    try:
        st = os.stat(resolved)
        return resolved, (st.st_dev, st.st_ino)
    except OSError:
        return resolved, None


def check_outputs(
    outputs: Iterable[tuple[str, str | os.PathLike]],
    inputs: Iterable[str | os.PathLike] = (),
) -> None:
    """Refuse unsafe output paths before any work starts.

    Parameters
    ----------
    outputs : iterable of (option, path)
        Each output with the option that names it (``("-o", "traj.csv")``).
    inputs : iterable of path
        Every input file of the run (waypoints, obstacles, markers, trajectory).

    Raises
    ------
    OutputError
        One line: an output is an input, two outputs are one file, an existing
        destination is not a regular file (device, FIFO, socket, folder) or is not
        writable, or its folder does not exist or is not writable.
    """
    seen: dict[object, str] = {}
    ins = {}
    for p in inputs:
        if p is None:
            continue
        resolved, ident = _identity(Path(p))
        ins[resolved] = os.fspath(p)
        if ident is not None:
            ins[ident] = os.fspath(p)
    for option, p in outputs:
        if p is None:
            continue
        name = os.fspath(p)
        resolved, ident = _identity(Path(p))
        for key in (resolved, ident):
            if key is None:
                continue
            if key in ins:
                raise OutputError(
                    f"{option} {name}: is the input file {ins[key]}; refusing to overwrite it"
                )
            if key in seen:
                raise OutputError(
                    f"{option} {name}: the same file as {seen[key]}; give each output its own file"
                )
        for key in (resolved, ident):
            if key is not None:
                seen[key] = f"{option} {name}"
        _check_destination(Path(name), option)


def _check_destination(dest: Path, option: str = "output") -> Path:
    """The real file to replace (links followed), after the safety checks."""
    real = Path(os.path.realpath(dest))
    try:
        st = os.stat(real)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(f"{option} {dest}: {exc.strerror or exc}") from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(
                f"{option} {dest}: it is {_kind(st.st_mode)}; outputs only replace regular files"
            )
        # Mode bits too: root may write anything, but a 0444 file says "do not change me".
        if not (st.st_mode & 0o222) or not os.access(real, os.W_OK):
            raise OutputError(f"{option} {dest}: the file is read-only; refusing to replace it")
    folder = real.parent
    if not folder.is_dir():
        raise OutputError(f"{option} {dest}: no such folder {folder}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {dest}: the folder {folder} is not writable")
    return real


def _temp_name(real: Path, suffix: str) -> tuple[int, str]:
    """A new file next to ``real``; the prefix is shortened so that long names still fit."""
    stem = real.name
    try:
        room = os.pathconf(real.parent, "PC_NAME_MAX")
    except (OSError, ValueError):
        room = 255
    keep = max(1, room - 1 - 1 - 8 - len(suffix) - 2)  # "." + name + "." + random + suffix
    return tempfile.mkstemp(prefix=f".{stem[:keep]}.", suffix=suffix, dir=real.parent)


class signals_interrupt:  # noqa: N801 - used as a context manager, like contextlib's
    """While active, SIGTERM and SIGHUP raise KeyboardInterrupt (so cleanup runs).

    A signal the process ignores (``nohup`` ignores SIGHUP) stays ignored. Outside the
    main thread signals cannot be handled there; nothing is changed. On exit the
    previous handlers are restored, so uses nest.
    """

    def __init__(self) -> None:
        self._old: dict[int, object] = {}

    def __enter__(self) -> signals_interrupt:
        def handler(signum, frame):
            raise KeyboardInterrupt(f"signal {signum}")

        for sig in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None)):
            if sig is None:
                continue
            try:
                if signal.getsignal(sig) is signal.SIG_IGN:
                    continue
                self._old[sig] = signal.signal(sig, handler)
            except (ValueError, OSError):  # not the main thread: leave it
                pass
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            with contextlib.suppress(ValueError, OSError):
                signal.signal(sig, old)
        self._old.clear()


class AtomicOutputs:
    """Collect outputs, then publish them together (see the module docstring).

    Examples
    --------
    >>> outs = AtomicOutputs()                                  # doctest: +SKIP
    >>> outs.add("traj.csv", lambda f: f.write_text("t\\n0\\n"))  # doctest: +SKIP
    >>> outs.commit()                                           # doctest: +SKIP

    ``add`` calls the writer at once with a temporary :class:`pathlib.Path` in the
    destination's folder; ``commit`` renames every temporary file into place;
    ``discard`` (or leaving the ``with`` block on an exception) removes them. While
    outputs are pending, SIGTERM/SIGHUP raise ``KeyboardInterrupt`` in the main thread.
    """

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path, Path]] = []  # (tmp, real destination, as given)
        self._signals = signals_interrupt()

    def add(self, destination: str | os.PathLike, writer: Callable[[Path], None]) -> None:
        """Write one output to a temporary file next to ``destination`` (links followed).

        Parameters
        ----------
        destination : str or os.PathLike
            Where the file goes on :meth:`commit`.
        writer : callable
            Called at once with the temporary :class:`pathlib.Path` to write.

        Raises
        ------
        OSError
            :class:`OutputError` if the destination is unsafe (see
            :func:`check_outputs`), or the OS error of creating the temporary file.
        """
        dest = Path(destination)
        if not self._pending:
            self._signals.__enter__()
        real = _check_destination(dest)
        if any(real == r for _, r, _ in self._pending):
            raise OutputError(f"{dest}: the same file as another output")
        fd, tmp = _temp_name(real, ".tmp")
        os.close(fd)
        tmp_path = Path(tmp)
        self._pending.append((tmp_path, real, dest))
        try:
            mode = stat.S_IMODE(os.stat(real).st_mode)  # keep an existing file's mode
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp_path, mode)
        writer(tmp_path)

    def commit(self) -> None:
        """Move every temporary file to its destination, all or none.

        Before the renames every existing destination is hard-linked to a backup; if a
        rename fails, the destinations already replaced are restored from their backups
        and the error is raised. The backups are removed afterwards.

        Raises
        ------
        OSError
            The failed rename's error (with its ``filename``); no destination changed.
        """
        backups: list[tuple[Path, Path | None]] = []
        done: list[tuple[Path, Path | None]] = []
        try:
            for _tmp, real, _ in self._pending:
                _check_destination(real)  # unchanged since add()? (e.g. became a FIFO)
                if real.exists():
                    fd, bak = _temp_name(real, ".bak")
                    os.close(fd)
                    os.unlink(bak)
                    os.link(real, bak)
                    backups.append((real, Path(bak)))
                else:
                    backups.append((real, None))
            for (tmp, real, _), backup in zip(self._pending, backups, strict=True):
                os.replace(tmp, real)
                done.append(backup)
        except BaseException:
            for real, bak in reversed(done):
                with contextlib.suppress(OSError):
                    if bak is None:
                        real.unlink()
                    else:
                        os.replace(bak, real)
            raise
        finally:
            for _, bak in backups:
                if bak is not None:
                    with contextlib.suppress(FileNotFoundError):
                        bak.unlink()
            self.discard()

    def discard(self) -> None:
        """Remove every temporary file written so far."""
        for tmp, _, _ in self._pending:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        self._pending.clear()
        self._signals.__exit__()

    def __enter__(self) -> AtomicOutputs:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


@contextlib.contextmanager
def atomic_outputs() -> Iterator[AtomicOutputs]:
    """Context manager form of :class:`AtomicOutputs`."""
    outs = AtomicOutputs()
    with outs:
        yield outs
