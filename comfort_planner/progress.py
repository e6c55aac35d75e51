"""Progress of long work on stderr: shown on a terminal after about a second, else silent.

Usage::

    with Progress("toppra: tuning", total=None) as progress:
        for ...:
            progress.advance(note="ρ = 2.3")

Nothing is printed when the stream is not a TTY (pipes, files, CI logs) unless
``enabled=True``, nor during the first :data:`DELAY_S` seconds, so quick work stays
quiet. Updates are rate-limited and the line is cleared when the block ends.
"""

from __future__ import annotations

import sys
import time
from typing import IO

__all__ = ["Progress", "DELAY_S", "INTERVAL_S"]

#: Seconds of work before the first progress line appears.
DELAY_S = 1.0
#: Least seconds between two redraws.
INTERVAL_S = 0.2


class Progress:
    """A one-line progress indicator (a context manager).

    Parameters
    ----------
    label : str
        What is being done, e.g. ``"toppra: tuning"``.
    total : int or None
        Number of steps if known (then ``done/total`` is shown), else only the count.
    stream : file-like, optional
        Where to print (default ``sys.stderr``, looked up when the block starts).
    enabled : bool or None
        Force on or off; ``None`` (default) prints only if ``stream`` is a TTY.
    """

    def __init__(
        self,
        label: str,
        total: int | None,
        *,
        stream: IO[str] | None = None,
        enabled: bool | None = None,
    ) -> None:
        self.label = label
        self.total = total
        self._stream = stream
        self._enabled = enabled
        self.done = 0
        self._start = 0.0
        self._last = 0.0
        self._shown = False
        self._width = 0

    def __enter__(self) -> Progress:
        self.stream = sys.stderr if self._stream is None else self._stream
        if self._enabled is None:
            isatty = getattr(self.stream, "isatty", None)
            self.enabled = bool(isatty and isatty())
        else:
            self.enabled = bool(self._enabled)
        self._start = time.monotonic()
        self._last = self._start
        return self

    def advance(self, n: int = 1, note: str = "") -> None:
        """Count ``n`` more steps done; redraw if due (``note`` is shown after the count)."""
        self.done += n
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._start < DELAY_S or (self._shown and now - self._last < INTERVAL_S):
            return
        self._last = now
        count = f"{self.done}/{self.total}" if self.total else f"{self.done}"
        text = f"{self.label}: {count}" + (f" {note}" if note else "")
        text += f" ({now - self._start:.0f} s)"
        pad = max(self._width - len(text), 0)
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()
        self._width = len(text)
        self._shown = True

    def __exit__(self, *exc) -> None:
        if self._shown:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
        self._shown = False
