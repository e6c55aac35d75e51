"""Trajectory CSV files: write a planned trajectory, read any trajectory table.

The planner writes the columns of :data:`~comfort_planner.trajectory.trajectory.CSV_COLUMNS`
(``t,s,x,y,theta,kappa,v,omega,a_t,a_n,jerk,segment,direction``; SI units, radians),
each rounded to the resolution it has (:data:`CSV_DECIMALS`) and written in the shortest
form that reads back as that value:

* ``t`` on the sampling grid (:func:`~comfort_planner.trajectory.trajectory.grid_times`):
  ``0.35``, not ``0.35000000000000003``;
* ``s, x, y`` (m), ``theta`` (rad) and ``kappa`` (1/m) to 1e-12 — the path is evaluated
  to ~1e-13 m, and finite differences of the positions must reproduce the trajectory's
  jerk: a rounding of δ moves a third difference by up to 8δ/dt³, 8e-6 m/s³ at the
  default 10 ms and 0.8 % of a 1 m/s³ bound at 1 ms;
* ``v``, ``omega``, ``a_t``, ``a_n``, ``jerk`` to 1e-9 (m/s, rad/s, m/s², m/s³): the
  optimiser converges to 1e-8, so further digits say nothing about the plan
  (``0.996000006``, not ``0.9960000057887439``);
* ``segment`` and ``direction`` as integers (:data:`INTEGER_COLUMNS`): the waypoint
  segment, and +1 forward / -1 reverse. ``v``, ``a_t``, ``a_n`` and ``jerk`` are the
  chair's own, signed: negative speed in reverse
  (:class:`~comfort_planner.trajectory.trajectory.TrajectorySamples`).

Above the table, :func:`write_trajectory_csv` writes the plan itself as ``#`` lines, one
``# key: JSON`` per item (:func:`plan_header`): the version, the method, the limits
(reverse limits and vehicle included), the boundary states, the segment names and
directions, the waypoints where the motion rests by design, every rest and dwell. So the
file carries what it must be verified against: ``comfort-planner verify out.csv`` reads
it (:attr:`TrajectoryTable.header`, a :class:`PlanHeader`) and needs no options. Other
tools' ``#`` comments are still ignored: only a file whose first line is
``# comfort-planner-trajectory: N`` has a plan header.

So ``comfort-planner verify`` on the file reaches the verdict :func:`comfort_planner.verify`
reaches on the trajectory, with the same figures to ~1e-6.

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
from comfort_planner.limits import Limits, Wheelchair
from comfort_planner.trajectory.states import PathState
from comfort_planner.trajectory.trajectory import (
    CSV_COLUMNS,
    Trajectory,
    TrajectorySamples,
    stop_waypoints,
)

__all__ = [
    "CSV_DECIMALS",
    "INTEGER_COLUMNS",
    "HEADER_MAGIC",
    "HEADER_VERSION",
    "PlanHeader",
    "plan_header",
    "parse_plan_header",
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

#: Decimals each float column of the planner's CSV is rounded to (``None``: on the
#: sampling grid already, written as is). See the module notes for why.
CSV_DECIMALS: Mapping[str, int | None] = MappingProxyType(
    {"t": None, "s": 12, "x": 12, "y": 12, "theta": 12, "kappa": 12}
    | dict.fromkeys(("v", "omega", "a_t", "a_n", "jerk"), 9)
)
#: The integer columns of the planner's CSV (every other column is in CSV_DECIMALS).
INTEGER_COLUMNS = ("segment", "direction")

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
    header : PlanHeader or None
        The plan the planner wrote above the table (``None`` for another tool's file).
    text_columns : tuple of str
        Columns left out because every cell holds text, not numbers.
    """

    source: str
    columns: Mapping[str, np.ndarray]
    lines: np.ndarray
    header: PlanHeader | None = None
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


def write_samples_csv(
    samples: TrajectorySamples, path: str | os.PathLike, header: Sequence[str] = ()
) -> None:
    """Write sampled trajectory ``samples`` with the columns of ``CSV_COLUMNS``.

    Each float column is rounded to its :data:`CSV_DECIMALS` and written in the shortest
    form that reads back as the rounded value; :data:`INTEGER_COLUMNS` as integers.

    Parameters
    ----------
    samples : TrajectorySamples
        The samples (SI units, radians).
    path : str or os.PathLike
        Destination file; overwritten.
    header : sequence of str
        Lines written first, each as ``# <line>`` (e.g. :func:`plan_header`).
    """
    floats = [c for c in CSV_COLUMNS if c not in INTEGER_COLUMNS]
    cols = []
    for c in floats:
        values = np.asarray(samples.column(c), dtype=float)
        decimals = CSV_DECIMALS[c]
        cols.append(values if decimals is None else np.round(values, decimals) + 0.0)
    table = np.column_stack(cols)
    ints = np.column_stack([np.asarray(samples.column(c), dtype=int) for c in INTEGER_COLUMNS])
    names = floats + list(INTEGER_COLUMNS)
    order = [names.index(c) for c in CSV_COLUMNS]
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        for line in header:
            f.write(f"# {' '.join(str(line).split())}\n")
        f.write(",".join(CSV_COLUMNS) + "\n")
        for row, irow in zip(table.tolist(), ints.tolist(), strict=True):
            cells = [repr(v) for v in row] + [str(int(v)) for v in irow]
            f.write(",".join(cells[j] for j in order) + "\n")


def write_trajectory_csv(traj: Trajectory, path: str | os.PathLike, dt: float = 0.01) -> None:
    """Write ``traj`` sampled every ``dt`` seconds (and at its final instant) as CSV,
    with its plan (:func:`plan_header`) as ``#`` lines above the table.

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
    write_samples_csv(traj.sample(dt), path, plan_header(traj))


#: First line of a planner trajectory CSV, ``# comfort-planner-trajectory: <version>``.
HEADER_MAGIC = "comfort-planner-trajectory"
#: Version of the plan header this module writes (and the newest it reads).
HEADER_VERSION = 1


@dataclass(frozen=True)
class PlanHeader:
    """The plan a trajectory CSV was sampled from, as written above its table.

    Attributes
    ----------
    version : int
        Header version (:data:`HEADER_VERSION`).
    method : str
        The timing method.
    limits : Limits
        The limits it was planned under (reverse limits and vehicle included).
    start : PathState
        Speed along the path (m/s) and acceleration (m/s²) at the start.
    end : PathState or None
        The same at the end; ``None``: a free end.
    segment_names : tuple of str
        One name per segment (the ``segment`` column's 0, 1, …).
    directions : tuple of int
        +1/-1 per segment.
    stop_waypoints : tuple of int
        Interior waypoints (segment k starts at waypoint k) where the motion rests by
        design: requested stops, curvature jumps at waypoints, cusps.
    stops_s : tuple of float
        Arc length (m) of every interior rest (curvature jumps inside a segment too).
    cusps_s : tuple of float
        Arc length (m) of every cusp.
    dwell : tuple of (float, float)
        ``(s m, dwell s)`` of every dwell.
    """

    version: int
    method: str
    limits: Limits
    start: PathState
    end: PathState | None
    segment_names: tuple[str, ...] = ()
    directions: tuple[int, ...] = ()
    stop_waypoints: tuple[int, ...] = ()
    stops_s: tuple[float, ...] = ()
    cusps_s: tuple[float, ...] = ()
    dwell: tuple[tuple[float, float], ...] = ()


def plan_header(traj: Trajectory) -> list[str]:
    """The ``key: JSON`` lines :func:`write_trajectory_csv` writes above the table.

    In this order: ``comfort-planner-trajectory`` (the version), ``method``,
    ``limits`` (every :class:`~comfort_planner.limits.Limits` field, the vehicle as
    ``track_m``, ``wheel_radius_m``, ``top_speed_mps``), ``start``, ``end`` (``{"v", "a"}``;
    ``null`` for a free end), ``segment_names``, ``directions``, ``stop_waypoints``,
    ``stops_s``, ``cusps_s``, ``dwell`` (``[{"s", "dwell_s"}]``). Values are strict JSON,
    floats in their shortest exact form. See :class:`PlanHeader` for the meanings.

    Parameters
    ----------
    traj : Trajectory
        The trajectory (its path, limits, boundary states, stops and ``info``).
    """
    import json

    from comfort_planner.paths.geometry import cusps, path_directions

    lim = traj.limits
    limits = {
        "aw_max": lim.aw_max,
        "v_max": lim.v_max,
        "a_max": lim.a_max,
        "jerk_max": lim.jerk_max,
        "k_factor": lim.k_factor,
        "v_max_reverse": lim.v_max_reverse,
        "a_max_reverse": lim.a_max_reverse,
        "track_m": lim.vehicle.track_m,
        "wheel_radius_m": lim.vehicle.wheel_radius_m,
        "top_speed_mps": lim.vehicle.top_speed_mps,
    }
    end = traj.end
    fields = [
        (HEADER_MAGIC, HEADER_VERSION),
        ("method", str(traj.method)),
        ("limits", {k: float(v) for k, v in limits.items()}),
        ("start", {"v": float(traj.start.v), "a": float(traj.start.a)}),
        ("end", None if end is None else {"v": float(end.v), "a": float(end.a)}),
        ("segment_names", [str(n) for n in traj.path.segment_names]),
        ("directions", list(path_directions(traj.path))),
        ("stop_waypoints", list(stop_waypoints(traj))),
        ("stops_s", [float(v) for v in traj.stops]),
        ("cusps_s", [float(v) for v in cusps(traj.path)]),
        (
            "dwell",
            [
                {"s": float(d["s"]), "dwell_s": float(d["dwell_s"])}
                for d in traj.info.get("dwell", [])
            ],
        ),
    ]
    return [f"{k}: {json.dumps(v, allow_nan=False, ensure_ascii=False)}" for k, v in fields]


def parse_plan_header(text: str, source: str | os.PathLike = "<text>") -> PlanHeader | None:
    """The plan header at the top of a trajectory CSV's text, or ``None``.

    Only a text whose first line is ``# comfort-planner-trajectory: N`` has one (another
    tool's ``#`` comments are ignored, as before); it runs over the ``#`` lines that
    follow, up to the column header. Unknown keys are ignored (a newer writer may add
    some).

    Parameters
    ----------
    text : str
        The file's text (BOM removed).
    source : str or os.PathLike
        The file, for messages.

    Raises
    ------
    TrajectoryCSVError
        Naming the file and line: a header line that is not ``key: JSON``, a value of the
        wrong type or out of range, a missing ``limits``, ``start`` or ``end``, or a
        version newer than :data:`HEADER_VERSION`.
    """
    import json

    raw: dict = {}
    where: dict = {}
    for number, line in enumerate(text.splitlines(), start=1):
        body = line.strip()
        if not body.startswith("#"):
            break
        key, sep, value = body[1:].strip().partition(":")
        key = key.strip()
        if number == 1 and key != HEADER_MAGIC:
            return None
        if not sep:
            raise TrajectoryCSVError(
                source, f"plan header line is not 'key: JSON': {body!r:.60}", number
            )
        try:
            raw[key] = json.loads(value)
        except ValueError:
            raise TrajectoryCSVError(
                source, f"plan header {key!r}: the value is not JSON", number
            ) from None
        where[key] = number
    if not raw:
        return None
    try:
        return _header_from(raw)
    except _HeaderError as exc:
        line = where.get(exc.key)
        raise TrajectoryCSVError(source, f"plan header {exc.key!r}: {exc}", line) from None


class _HeaderError(ValueError):
    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


def _header_from(raw: dict) -> PlanHeader:
    """A :class:`PlanHeader` from the parsed JSON values (types checked)."""
    import numbers

    def number(key, v):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise _HeaderError(key, f"expected a finite number, got {v!r:.40}")
        return float(v)

    def listed(key, conv):
        v = raw.get(key, [])
        if not isinstance(v, list):
            raise _HeaderError(key, f"expected a list, got {type(v).__name__}")
        return tuple(conv(key, item) for item in v)

    def integer(key, v):
        if isinstance(v, bool) or not isinstance(v, int):
            raise _HeaderError(key, f"expected integers, got {v!r:.40}")
        return int(v)

    def state(key, v):
        if not (isinstance(v, dict) and set(v) >= {"v", "a"}):
            raise _HeaderError(key, 'expected {"v": m/s, "a": m/s²}')
        try:
            return PathState(number(key, v["v"]), number(key, v["a"]))
        except ValueError as exc:
            raise _HeaderError(key, str(exc)) from None

    version = raw.get(HEADER_MAGIC)
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise _HeaderError(HEADER_MAGIC, f"expected a version number, got {version!r:.40}")
    if version > HEADER_VERSION:
        raise _HeaderError(
            HEADER_MAGIC,
            f"version {version} is newer than this reader's ({HEADER_VERSION}); update "
            "comfort-planner",
        )
    for key in ("limits", "start", "end"):
        if key not in raw:
            raise _HeaderError(key, "missing from the plan header")
    lim = raw["limits"]
    if not isinstance(lim, dict):
        raise _HeaderError("limits", "expected an object of limits")
    fields = {k: number("limits", lim[k]) for k in lim if isinstance(k, str)}
    try:
        vehicle = Wheelchair(
            **{
                k: fields.pop(k)
                for k in ("track_m", "wheel_radius_m", "top_speed_mps")
                if k in fields
            }
        )
        known = {
            "aw_max", "v_max", "a_max", "jerk_max", "k_factor", "v_max_reverse", "a_max_reverse",
        }  # fmt: skip
        limits = Limits(vehicle=vehicle, **{k: v for k, v in fields.items() if k in known})
    except ValueError as exc:
        raise _HeaderError("limits", str(exc)) from None
    method = raw.get("method", "")
    if not isinstance(method, str):
        raise _HeaderError("method", "expected a name")
    names = raw.get("segment_names", [])
    if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
        raise _HeaderError("segment_names", "expected a list of names")
    dirs = listed("directions", integer)
    if any(d not in (1, -1) for d in dirs) or (names and len(dirs) not in (0, len(names))):
        raise _HeaderError("directions", "expected one +1 or -1 per segment")
    dwell_raw = raw.get("dwell", [])
    if not (isinstance(dwell_raw, list) and all(isinstance(d, dict) for d in dwell_raw)):
        raise _HeaderError("dwell", 'expected a list of {"s": m, "dwell_s": s}')
    dwell = tuple(
        (number("dwell", d.get("s")), number("dwell", d.get("dwell_s"))) for d in dwell_raw
    )
    return PlanHeader(
        version=int(version),
        method=method,
        limits=limits,
        start=state("start", raw["start"]),
        end=None if raw["end"] is None else state("end", raw["end"]),
        segment_names=tuple(names),
        directions=dirs,
        stop_waypoints=listed("stop_waypoints", integer),
        stops_s=listed("stops_s", number),
        cusps_s=listed("cusps_s", number),
        dwell=dwell,
    )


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
        Every column of numbers, as floats (text columns listed in ``text_columns``,
        not kept), and the plan header if the planner wrote one
        (:func:`parse_plan_header`).

    Raises
    ------
    TrajectoryCSVError
        One line naming the file and row: missing file or column, a cell that is not a
        finite number in a required column or in a column that holds numbers elsewhere
        (the column is named), a wrong field count, fewer than two or more than
        ``max_rows`` rows, times that do not increase, a malformed plan header.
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
    header = parse_plan_header(text, p)  # the text already read: no second open
    return TrajectoryTable(
        source=str(p),
        columns=MappingProxyType(columns),
        lines=lines,
        header=header,
        text_columns=text_columns,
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
