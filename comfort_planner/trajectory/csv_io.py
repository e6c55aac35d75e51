"""Trajectory CSV files: write a planned trajectory, read any trajectory table.

The planner writes the columns of :data:`~comfort_planner.trajectory.trajectory.CSV_COLUMNS`
(``t,s,x,y,theta,kappa,v,omega,a_t,a_n,jerk,segment``; SI units, radians). Floats are
written in their shortest round-trip form (Python's ``repr``), so reading the file back
gives the sampled values bit for bit and finite differences of the file reproduce the
trajectory's derivatives.

:func:`read_trajectory_csv` reads any such table — the planner's or another tool's —
as long as it has the columns asked for (``t, x, y`` by default). A UTF-8 BOM, CRLF
line ends, blank lines and ``#`` comment lines are accepted; column order is free. A
column is numbers or text: one whose every cell is text (labels from another tool) is
left out and listed in :attr:`TrajectoryTable.text_columns`; a cell that is not a number
in a column that has numbers is refused with its row and column, never dropped with its
column (a ``segment`` or ``theta`` column silently dropped would let a tampered file
pass).
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from comfort_planner.errors import InputError, TrajectoryCSVError
from comfort_planner.trajectory.trajectory import CSV_COLUMNS, Trajectory, TrajectorySamples

__all__ = [
    "TrajectoryTable",
    "Segmentation",
    "segments_from_column",
    "segments_from_waypoints",
    "format_float",
    "MAX_ROWS",
    "MAX_SEGMENT_LABEL",
    "read_trajectory_csv",
    "write_samples_csv",
    "write_trajectory_csv",
]

#: Columns a trajectory table needs at least: time (s) and position (m).
MINIMAL_COLUMNS = ("t", "x", "y")


@dataclass(frozen=True, eq=False)
class TrajectoryTable:
    """The numeric columns of a trajectory CSV (read-only arrays of equal length).

    Parameters
    ----------
    source : str
        The file the table was read from.
    columns : Mapping[str, numpy.ndarray]
        Column name to values, in file order. Units are those of the file; the
        planner's are SI (s, m, rad, m/s, rad/s, m/s², m/s³).
    lines : numpy.ndarray of int
        1-based file line of every row, for messages.
    text_columns : tuple of str
        Columns left out because every cell holds text, not numbers.
    """

    source: str
    columns: Mapping[str, np.ndarray]
    lines: np.ndarray
    text_columns: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.lines.size)

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def names(self) -> tuple[str, ...]:
        """Column names in file order."""
        return tuple(self.columns)


def format_float(value: float) -> str:
    """Shortest text that reads back as exactly ``value`` (Python's ``repr`` of a float).

    Parameters
    ----------
    value : float
        Any finite float (numpy scalars included).

    Returns
    -------
    str
        E.g. ``"0.7"`` rather than ``"0.69999999999999996"``.
    """
    return repr(float(value))


def write_samples_csv(samples: TrajectorySamples, path: str | os.PathLike) -> None:
    """Write sampled trajectory ``samples`` with the columns of ``CSV_COLUMNS``.

    Parameters
    ----------
    samples : TrajectorySamples
        The samples (SI units, radians).
    path : str or os.PathLike
        Destination file; overwritten.
    """
    cols = [np.asarray(samples.column(c), dtype=float) for c in CSV_COLUMNS[:-1]]
    table = np.column_stack(cols)
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(",".join(CSV_COLUMNS) + "\n")
        for row, seg in zip(table.tolist(), samples.segment.tolist(), strict=True):
            f.write(",".join(map(repr, row)) + f",{int(seg)}\n")


def write_trajectory_csv(traj: Trajectory, path: str | os.PathLike, dt: float = 0.01) -> None:
    """Write ``traj`` sampled every ``dt`` seconds (and at its final instant) as CSV.

    Parameters
    ----------
    traj : Trajectory
        The trajectory.
    path : str or os.PathLike
        Destination file; overwritten.
    dt : float
        Sample period, s.

    Raises
    ------
    ValueError
        If ``dt`` is not positive.
    """
    write_samples_csv(traj.sample(dt), path)


#: Largest |segment label| of a trajectory table's segment column (labels are integers).
MAX_SEGMENT_LABEL = 2**31 - 1

#: Most data rows :func:`read_trajectory_csv` reads by default (2.8 h at 100 Hz); the
#: table is sized before it is read, so no file can exhaust the memory.
MAX_ROWS = 1_000_000
#: Largest trajectory CSV read, bytes (regular files only, never a FIFO or device).
MAX_TRAJECTORY_BYTES = 64 * 1024 * 1024


def read_trajectory_csv(
    path: str | os.PathLike,
    required: Sequence[str] = MINIMAL_COLUMNS,
    max_rows: int = MAX_ROWS,
) -> TrajectoryTable:
    """Read a trajectory CSV into a :class:`TrajectoryTable`.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file: a header line, then one row per sample.
    required : sequence of str
        Columns that must be present and hold finite numbers in every row (default
        ``t, x, y``). ``t`` (s), if required, must increase strictly.
    max_rows : int
        Refuse files with more data rows than this (read as a stream, refused as soon
        as the count is passed).

    Returns
    -------
    TrajectoryTable
        Every column of numbers, as floats (text columns listed, not kept).

    Raises
    ------
    TrajectoryCSVError
        One line naming the file and row: missing file or column, a cell that is not a
        finite number in a required column or in a column that holds numbers elsewhere
        (the column is named), a wrong field count, fewer than two or more than
        ``max_rows`` rows, times that do not increase.
    """
    import io

    from comfort_planner.io.inputs import read_input_text

    p = Path(path)
    if not p.exists():
        raise TrajectoryCSVError(p, "no such file")
    if p.is_dir():
        raise TrajectoryCSVError(p, "is a directory, not a CSV file")
    try:  # a regular file of bounded size (a FIFO or /dev/zero is refused, never read)
        text = read_input_text(p, MAX_TRAJECTORY_BYTES, "trajectory CSV")
    except InputError as exc:
        msg, prefix = str(exc), f"{os.fspath(p)}: "
        raise TrajectoryCSVError(p, msg[len(prefix) :] if msg.startswith(prefix) else msg) from None
    try:
        columns, lines, text_columns = _parse(
            p, csv.reader(io.StringIO(text, newline="")), tuple(required), max_rows
        )
    except csv.Error as exc:
        raise TrajectoryCSVError(p, f"malformed CSV: {exc}") from None
    if "t" in required:
        t = columns["t"]
        bad = np.flatnonzero(~(np.diff(t) > 0.0))
        if bad.size:
            i = int(bad[0]) + 1
            msg = f"time {float(t[i])!r} does not increase (previous {float(t[i - 1])!r})"
            raise TrajectoryCSVError(p, msg, int(lines[i]))
    return TrajectoryTable(
        source=str(p), columns=MappingProxyType(columns), lines=lines, text_columns=text_columns
    )


def _parse(p: Path, reader, required: tuple[str, ...], max_rows: int):
    """Stream the rows: floats per column, the file line of every row, the text columns.

    A required column must hold a number in every cell (refused at the first that does
    not); any other column must be all numbers or all text (refused at its first
    non-number once a number is seen, or at its first number after text).
    """
    from comfort_planner.io.inputs import parse_number

    header: list[str] | None = None
    values: list[list[float]] = []
    lines: list[int] = []
    for number, row in enumerate(reader, start=1):
        if not row or not any(c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        if header is None:
            header = [h.strip() for h in row]
            missing = [c for c in required if c not in header]
            if missing:
                raise TrajectoryCSVError(
                    p, f"missing column(s) {', '.join(missing)} in the header", number
                )
            dup = sorted({n for n in header if header.count(n) > 1})
            if dup:
                raise TrajectoryCSVError(p, f"duplicate column(s) {', '.join(dup)}", number)
            empty = [i + 1 for i, n in enumerate(header) if not n]
            if empty:
                raise TrajectoryCSVError(p, f"header field {empty[0]} has no name", number)
            values = [[] for _ in header]
            strict = [n in required for n in header]
            text_at: list[tuple[int, str] | None] = [None] * len(header)  # first text cell
            numbers = [0] * len(header)
            continue
        if len(row) != len(header):
            raise TrajectoryCSVError(p, f"expected {len(header)} fields, found {len(row)}", number)
        if len(lines) >= max_rows:
            raise TrajectoryCSVError(p, f"more than {max_rows} data rows", number)
        lines.append(number)
        for j, cell in enumerate(row):
            text = cell.strip()
            try:  # the one number grammar of files and options (ASCII decimal, finite)
                value = parse_number(text)
            except ValueError:
                if strict[j] or numbers[j]:
                    raise _not_a_number(p, header[j], text, number, strict[j]) from None
                if text_at[j] is None:
                    text_at[j] = (number, text)
                values[j].append(math.nan)
                continue
            if text_at[j] is not None:  # a number in a column that began as text
                line, first = text_at[j]
                raise _not_a_number(p, header[j], first, line, False)
            numbers[j] += 1
            values[j].append(value)
    if header is None:
        raise TrajectoryCSVError(p, f"empty file, expected a header with {','.join(required)}")
    if len(lines) < 2:
        raise TrajectoryCSVError(p, f"needs at least 2 data rows, found {len(lines)}")
    columns: dict[str, np.ndarray] = {}
    texts = []
    for name, col, text in zip(header, values, text_at, strict=True):
        if text is not None:
            texts.append(name)
            continue
        arr = np.asarray(col, dtype=float)
        arr.setflags(write=False)
        columns[name] = arr
    line_arr = np.asarray(lines, dtype=int)
    line_arr.setflags(write=False)
    return columns, line_arr, tuple(texts)


def _not_a_number(p: Path, column: str, text: str, line: int, required: bool):
    what = "is not finite" if _non_finite(text) else "is not a number"
    shown = text if len(text) <= 40 else text[:37] + "..."
    where = "" if required else " (the column holds numbers in other rows)"
    return TrajectoryCSVError(p, f"column {column}: {shown!r} {what}{where}", line)


@dataclass(frozen=True, eq=False)
class Segmentation:
    """Which waypoint segment every row of a trajectory table belongs to.

    Parameters
    ----------
    index : numpy.ndarray of int
        0-based segment of every row, non-decreasing (read-only).
    names : tuple of str
        One name per segment.
    source : str
        How it was found (e.g. ``"column segment"``, ``"waypoints W.csv"``).
    """

    index: np.ndarray
    names: tuple[str, ...]
    source: str


def _readonly_int(a) -> np.ndarray:
    a = np.asarray(a, dtype=int)
    a.setflags(write=False)
    return a


def segments_from_column(table: TrajectoryTable, column: str = "segment") -> Segmentation:
    """Segments given by an integer column of ``table`` (the planner writes ``segment``).

    Each distinct value must be an integer of at most :data:`MAX_SEGMENT_LABEL` in
    magnitude and form one contiguous run of rows; the runs are numbered in order and
    named ``"segment <value>"``.

    Parameters
    ----------
    table : TrajectoryTable
        The trajectory.
    column : str
        Name of the column holding the segment of every row.

    Returns
    -------
    Segmentation

    Raises
    ------
    TrajectoryCSVError
        If the column is missing, holds a value that is not an integer label (or is
        beyond ±:data:`MAX_SEGMENT_LABEL`), or a segment's rows are not contiguous.
    """
    if column in table.text_columns:
        raise TrajectoryCSVError(
            table.source, f"column {column} holds text, not integer segment labels"
        )
    if column not in table:
        raise TrajectoryCSVError(table.source, f"no column {column!r} for the segments")
    values = table[column]
    bad = np.flatnonzero(
        ~np.isfinite(values) | (values != np.round(values)) | (np.abs(values) > MAX_SEGMENT_LABEL)
    )
    if bad.size:
        value = float(values[bad[0]])
        why = (
            f"is beyond ±{MAX_SEGMENT_LABEL}"
            if value == round(value)
            else "is not an integer segment label"
        )
        raise TrajectoryCSVError(
            table.source, f"column {column}: {value!r} {why}", int(table.lines[bad[0]])
        )
    v = values.astype(np.int64)
    starts = np.concatenate([[0], np.flatnonzero(np.diff(v) != 0) + 1])
    run_values = v[starts]
    seen: set[int] = set()
    for i, val in zip(starts, run_values, strict=True):
        if int(val) in seen:
            raise TrajectoryCSVError(
                table.source,
                f"column {column}: segment {int(val)} comes back after another one",
                int(table.lines[i]),
            )
        seen.add(int(val))
    index = np.repeat(np.arange(starts.size), np.diff(np.append(starts, v.size)))
    names = tuple(f"segment {int(val)}" for val in run_values)
    return Segmentation(_readonly_int(index), names, f"column {column}")


def segments_from_waypoints(
    table: TrajectoryTable,
    xy: np.ndarray,
    names: Sequence[str],
    tol_m: float = 0.1,
    waypoint_names: Sequence[str] | None = None,
) -> Segmentation:
    """Segments between the waypoints the trajectory passes, in order.

    The trajectory must start within ``tol_m`` of the first waypoint, end within
    ``tol_m`` of the last, and pass every interior waypoint within ``tol_m``, in order,
    the distance taken to the chords joining consecutive rows (at a coarse step no row
    need come close); the first row at or after the point of the chord closest to
    waypoint k (on the first approach after waypoint k - 1) starts segment k.

    Parameters
    ----------
    table : TrajectoryTable
        The trajectory (columns ``x``, ``y`` in m; ``t`` in s for messages).
    xy : numpy.ndarray
        Waypoint positions, shape ``(n, 2)``, m.
    names : sequence of str
        The ``n - 1`` segment names (e.g. ``Route.segment_names``).
    tol_m : float
        Largest distance at which a waypoint counts as passed, m.
    waypoint_names : sequence of str, optional
        The ``n`` waypoint names, for messages (default ``"1"``, ``"2"``, ...).

    Returns
    -------
    Segmentation

    Raises
    ------
    TrajectoryCSVError
        Naming the first waypoint not passed within ``tol_m`` and the closest approach.
    ValueError
        If ``names`` does not have ``n - 1`` entries.
    """
    xy = np.asarray(xy, dtype=float)
    x, y = table["x"], table["y"]
    t = table["t"] if "t" in table else np.arange(len(table), dtype=float)
    if len(names) != len(xy) - 1:
        raise ValueError(f"{len(names)} segment names for {len(xy)} waypoints")
    labels = (
        list(waypoint_names) if waypoint_names is not None else [str(i + 1) for i in range(len(xy))]
    )

    def check(k: int, rows: slice, role: str) -> np.ndarray:
        d = np.hypot(x[rows] - xy[k, 0], y[rows] - xy[k, 1])
        if not np.any(d <= tol_m):
            i = int(np.argmin(d))
            first = rows.start or 0
            raise TrajectoryCSVError(
                table.source,
                f"the trajectory {role} waypoint {labels[k]} ({xy[k, 0]:g}, {xy[k, 1]:g}) m "
                f"within {tol_m:g} m (closest {d[i]:.3g} m at t = {t[first + i]:.6g} s)",
            )
        return d

    n = len(x)
    check(0, slice(0, 1), "does not start at")
    check(len(xy) - 1, slice(n - 1, n), "does not end at")
    # Interior waypoints are passed by the motion between samples: the distance is taken
    # to each chord joining two samples (at a coarse step no sample need come close).
    x0, y0, dx, dy = x[:-1], y[:-1], np.diff(x), np.diff(y)
    length2 = dx * dx + dy * dy
    starts = [0]
    for k in range(1, len(xy) - 1):
        lo = starts[-1]
        w = ((xy[k, 0] - x0[lo:]) * dx[lo:] + (xy[k, 1] - y0[lo:]) * dy[lo:]) / np.where(
            length2[lo:] > 0.0, length2[lo:], 1.0
        )
        w = np.clip(w, 0.0, 1.0)
        d = np.hypot(x0[lo:] + w * dx[lo:] - xy[k, 0], y0[lo:] + w * dy[lo:] - xy[k, 1])
        near = np.flatnonzero(d <= tol_m)
        if not near.size:
            i = int(np.argmin(d))
            raise TrajectoryCSVError(
                table.source,
                f"the trajectory does not pass waypoint {labels[k]} ({xy[k, 0]:g}, "
                f"{xy[k, 1]:g}) m within {tol_m:g} m (closest {d[i]:.3g} m at t = "
                f"{t[lo + i] + w[i] * (t[lo + i + 1] - t[lo + i]):.6g} s)",
            )
        first = int(near[0])
        last = first
        while last + 1 < d.size and d[last + 1] <= tol_m:
            last += 1
        j = first + int(np.argmin(d[first : last + 1]))  # the chord closest to it
        # The segment starts at the first sample at or after the closest point.
        start = max(lo + j + (1 if w[j] > 0.0 else 0), lo + 1)
        if start >= n - 1:  # every segment needs rows of its own, the last one too
            raise TrajectoryCSVError(
                table.source,
                f"the trajectory reaches waypoint {labels[k]} only at its end (within "
                f"{tol_m:g} m), leaving no rows for the segments after it",
            )
        starts.append(start)
    index = np.zeros(n, dtype=int)
    for k, st in enumerate(starts[1:], start=1):
        index[st:] = k
    return Segmentation(_readonly_int(index), tuple(names), "waypoints")


def _non_finite(text: str) -> bool:
    """``text`` reads as a float (Python's grammar) but not a finite one (nan, inf)."""
    try:
        return not math.isfinite(float(text))
    except ValueError:
        return False
