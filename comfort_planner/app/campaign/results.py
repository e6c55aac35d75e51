"""A campaign's results folder: Parquet parts committed as cases finish, merged results.

Rows are committed about once a second as atomic Parquet parts; :func:`read_results`
merges them (deduplicated by ``case_id``), :func:`compact_parts` folds many parts into one.
"""

from __future__ import annotations

import os
import time
import uuid
from pathlib import Path

from comfort_planner.app.campaign.spec import COLUMNS, Spec
from comfort_planner.app.campaign.summary import summary_figure
from comfort_planner.errors import OutputError, SpecError
from comfort_planner.plots.layout import save_figure

__all__ = [
    "read_results",
    "compact_parts",
    "check_writable",
]


def _schema():
    import pyarrow as pa

    types = {"string": pa.string(), "float64": pa.float64(), "int64": pa.int64(),
             "bool": pa.bool_()}  # fmt: skip
    return pa.schema([(name, types[t]) for name, t in COLUMNS])


def _table(rows: list[dict]):
    import pyarrow as pa

    return pa.Table.from_pylist(rows, schema=_schema())


def read_results(out: str | os.PathLike) -> list[dict]:
    """Every committed row in ``out/parts`` (first occurrence of each case id).

    Parameters
    ----------
    out : str or os.PathLike
        The campaign's output folder.
    """
    import pyarrow.parquet as pq

    parts = sorted(Path(out, "parts").glob("part-*.parquet"))
    seen: set[str] = set()
    rows: list[dict] = []
    schema = _schema()
    for p in parts:
        if not p.is_file():  # a FIFO or device named like a part is never opened
            raise SpecError(f"{p}: not a regular file; remove it from {Path(out, 'parts')}")
        try:
            found = pq.read_schema(p)
            if not found.equals(schema, check_metadata=False):
                names = {f.name for f in found}
                missing = [f.name for f in schema if f.name not in names]
                why = (
                    f"its columns lack {', '.join(missing[:3])}"
                    if missing
                    else "its columns differ in name, order or type"
                )
                raise SpecError(
                    f"{p}: not a results part of this campaign ({why}); remove it or "
                    "write the campaign to another folder"
                )
            table = pq.read_table(p, schema=schema)
        except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
            if isinstance(exc, SpecError):
                raise
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else None
            raise SpecError(
                f"{p}: not a readable results part of this campaign "
                f"({reason or type(exc).__name__}); remove it or write the campaign to "
                "another folder"
            ) from None
        for row in table.to_pylist():
            if row["case_id"] not in seen:
                seen.add(row["case_id"])
                rows.append(row)
    return rows


#: More committed parts than this are merged into one at the end of a run.
COMPACT_PARTS = 64


def _run_stamp() -> str:
    """A part-name prefix unique to one run: time, process and a random token (two runs
    of one process within a second must not write the same part names)."""
    return time.strftime("%Y%m%dT%H%M%S") + f"-{os.getpid()}-{uuid.uuid4().hex[:8]}"


def compact_parts(out: str | os.PathLike, rows: list[dict] | None = None) -> None:
    """Merge ``out/parts`` into one part holding every committed row once.

    The merged part is written (atomically) before the old ones are removed; a crash in
    between leaves duplicates that :func:`read_results` drops, never a loss.

    Parameters
    ----------
    out : str or os.PathLike
        The campaign's output folder.
    rows : list of dict, optional
        The committed rows, if already read (:func:`read_results`).
    """
    import pyarrow.parquet as pq

    parts_dir = Path(out, "parts")
    old = sorted(parts_dir.glob("part-*.parquet"))
    rows = read_results(out) if rows is None else rows
    table = _table(rows)
    stamp = _run_stamp()
    dest = parts_dir / f"part-{stamp}-compact.parquet"
    _write(dest, lambda f: pq.write_table(table, f))
    for p in old:
        if p != dest:
            p.unlink()


class _Committer:
    """Rows go to atomically written Parquet parts; a case id is committed once."""

    def __init__(self, out: Path, done: set[str], every_s: float = 1.0, every_n: int = 256):
        self.parts = out / "parts"
        self.done = done
        self.pending: list[dict] = []
        self.every_s, self.every_n = every_s, every_n
        self.last = time.monotonic()
        self.stamp = _run_stamp()
        self.seq = 0
        self.committed = 0

    def add(self, row: dict) -> bool:
        if row["case_id"] in self.done:
            return False  # a rescheduled case that already came back: never twice
        self.done.add(row["case_id"])
        self.pending.append(row)
        if len(self.pending) >= self.every_n or time.monotonic() - self.last >= self.every_s:
            self.flush()
        return True

    def flush(self) -> None:
        if not self.pending:
            return
        import pyarrow.parquet as pq

        table = _table(self.pending)
        self.seq += 1
        dest = self.parts / f"part-{self.stamp}-{self.seq:06d}.parquet"
        _write(dest, lambda f: pq.write_table(table, f))
        self.committed += len(self.pending)
        self.pending = []
        self.last = time.monotonic()


def _write_results(out: Path, rows: list[dict], spec: Spec) -> None:
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    from comfort_planner.io.outputs import AtomicOutputs

    table = _table(rows)
    outputs = [
        (out / "results.parquet", lambda f: pq.write_table(table, f)),
        (out / "results.csv", lambda f: pacsv.write_csv(table, f)),
        (out / "summary.png", lambda f: save_figure(summary_figure(rows), f, "png")),
    ]
    outs = AtomicOutputs()
    try:
        for dest, writer in outputs:
            _named(dest, lambda d=dest, w=writer: outs.add(d, w))
        _named(out, outs.commit)
    finally:
        outs.discard()


def _write(dest: Path, writer) -> None:
    """Write one file atomically; an OS error (a full disk, no permission) names it."""
    from comfort_planner.io.outputs import AtomicOutputs

    outs = AtomicOutputs()
    try:
        _named(dest, lambda: outs.add(dest, writer))
        _named(dest, outs.commit)
    finally:
        outs.discard()


def _named(dest: Path, action) -> None:
    """Run ``action``; an ``OSError`` (pyarrow's "Error writing bytes … [errno 28]" names
    no file; a temporary file's name means nothing to the user) becomes an
    :class:`OutputError` naming ``dest``."""
    try:
        action()
    except OutputError:
        raise
    except OSError as exc:
        reason = exc.strerror or " ".join(str(exc).split()) or type(exc).__name__
        raise OutputError(f"{dest}: {reason}") from None


def check_writable(out: Path) -> None:
    """Refuse, before any case runs, an output folder where no file can be created.

    Creating (and removing) a file in ``out`` and ``out/parts`` is the only test that
    holds for root too, for whom permission bits do not apply but a read-only mount or
    a full disk does.

    Parameters
    ----------
    out : pathlib.Path
        The campaign's output folder (created if missing).

    Raises
    ------
    comfort_planner.errors.OutputError
        Naming the folder and the reason.
    """
    for folder in (out, out / "parts"):
        probe = folder / f".write-test-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            try:
                os.write(fd, b"\0" * 4096)  # a full disk refuses data, not always a name
            finally:
                os.close(fd)
                probe.unlink()
        except OSError as exc:
            raise OutputError(
                f"{folder}: cannot create files there ({exc.strerror or exc})"
            ) from None
