"""Atomic output files: a CLI writes all its outputs or none.

Each output is first written to a temporary file in the destination folder, then
moved into place with :func:`os.replace` once *every* output has been produced, so an
error never leaves a half-written file behind.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

__all__ = ["AtomicOutputs"]


class AtomicOutputs:
    """Collect outputs, then publish them together.

    Examples
    --------
    >>> outs = AtomicOutputs()                                  # doctest: +SKIP
    >>> outs.add("traj.csv", lambda f: f.write_text("t\\n0\\n"))  # doctest: +SKIP
    >>> outs.commit()                                           # doctest: +SKIP

    ``add`` calls the writer at once with a temporary :class:`pathlib.Path` in the
    destination's folder; ``commit`` renames every temporary file into place;
    ``discard`` (or leaving the ``with`` block on an exception) removes them.
    """

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path]] = []

    def add(self, destination: str | os.PathLike, writer: Callable[[Path], None]) -> None:
        """Write one output to a temporary file next to ``destination``.

        Parameters
        ----------
        destination : str or os.PathLike
            Where the file goes on :meth:`commit`.
        writer : callable
            Called at once with the temporary :class:`pathlib.Path` to write.

        Raises
        ------
        OSError
            If the destination folder does not exist or is not writable.
        """
        dest = Path(destination)
        if dest.is_dir():
            raise IsADirectoryError(21, "is a directory", str(dest))
        folder = dest.parent if str(dest.parent) else Path(".")
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=folder)
        os.close(fd)
        tmp_path = Path(tmp)
        # mkstemp creates 0600; give the file the mode a plain open() would have.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)
        self._pending.append((tmp_path, dest))
        writer(tmp_path)

    def commit(self) -> None:
        """Move every temporary file to its destination.

        Every destination was checked when it was added (its folder exists and takes a
        new file, it is not a folder), so the renames, all within their own folders,
        do not fail in practice. If one does anyway, the files not yet moved are removed
        and the error is raised.
        """
        try:
            while self._pending:
                tmp, dest = self._pending[0]
                os.replace(tmp, dest)
                self._pending.pop(0)
        finally:
            self.discard()

    def discard(self) -> None:
        """Remove every temporary file written so far."""
        for tmp, _ in self._pending:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        self._pending.clear()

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
