"""Files in and out that cannot hurt: bounded non-blocking input, all-or-nothing output.

Input (:func:`read_input_text`)
    A file is opened with ``O_NONBLOCK``, checked with ``fstat`` and read only if it is a
    regular file of at most ``max_bytes`` (default
    :data:`comfort_planner.io.sizing.MAX_INPUT_BYTES`, 8 MiB). A FIFO, a device
    (``/dev/zero``), a socket or a folder is refused at once: nothing ever blocks or
    reads without end.

Numbers (:func:`parse_number`, :func:`finite_number`)
    One grammar for files and command-line options: an ASCII decimal literal
    ``[+-]digits[.digits][e[+-]digits]`` — no ``_`` separators, no digits of other
    scripts, no ``nan``/``inf``/hex — whose value is finite. A library argument that must
    be a number is checked by :func:`finite_number` (a real, finite, in its range).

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

import math
import os
import re
import stat

from comfort_planner.errors import InputError

__all__ = [
    "read_input_text",
    "parse_number",
    "finite_number",
    "NUMBER_PATTERN",
]

#: The one number grammar (ASCII only, no ``_``).
NUMBER_PATTERN = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)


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
        Largest accepted size, bytes (default :data:`comfort_planner.io.sizing.MAX_INPUT_BYTES`).
    what : str
        What the file is (``"waypoint file"``), for messages.

    Returns
    -------
    str

    Raises
    ------
    InputError
        ``"<path>: cannot read <what>: <reason>"`` if it does not exist, is not a regular
        file (FIFO, device, socket, folder), is larger than ``max_bytes``, is not UTF-8, or
        its path contains a NUL character.
    """
    from comfort_planner.io.sizing import MAX_INPUT_BYTES

    limit = MAX_INPUT_BYTES if max_bytes is None else int(max_bytes)
    name = os.fspath(path)

    def fail(reason: str) -> InputError:
        return InputError(f"{name}: cannot read {what}: {reason}")

    if "\0" in name:  # os.open's ValueError "embedded null byte" is not an input error
        raise fail("the path contains a NUL character")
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


def finite_number(name: str, v, *, low: float = -math.inf, high: float = math.inf) -> float:
    """``v`` as a float, if it is a real number (not a bool), finite and in
    [``low``, ``high``].

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    v : object
        The value given.
    low, high : float
        The closed range allowed.

    Raises
    ------
    ValueError
        One line: ``"rate must be a finite number, got nan"``, ``"loss must be in [0,
        0.99], got 1.5"``.
    """
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v!r}")
    if not low <= v <= high:
        raise ValueError(f"{name} must be in [{low:g}, {high:g}], got {v!r}")
    return float(v)


def _short(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- outputs
