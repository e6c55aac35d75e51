"""Seeded hostile inputs for the fuzz tests and the benchmarks (issue 23 item 5).

Routes: :func:`waypoints.generate.hostile_family_csv` (nine families). Trajectory CSVs
for ``verify``: :func:`hostile_trajectory_csv` damages a good trajectory table in one of
the ways of :data:`CSV_FAMILIES`, each with the verdict an honest ``verify`` must reach
(``EXPECT``: an exit code, or ``None`` where the family's damage may or may not break a
limit).
"""

from __future__ import annotations

import numpy as np

#: Family -> what is done to the table. The expected exit code is in :data:`EXPECT`.
CSV_FAMILIES: dict[str, str] = {
    "intact": "the planner's own table, written with repr floats",
    "text cell": "one cell of a numeric column replaced by text",
    "empty cell": "one cell emptied",
    "nan cell": "one cell 'nan' or 'inf'",
    "segment label": "one segment label 1e20, -1, 2.5 or 1e300",
    "segment order": "a row inside one segment's run labelled as the segment before",
    "time order": "two rows swapped (time goes back)",
    "time tiny": "times × 1e-300 (nothing can be resolved)",
    "time scaled": "times × 0.5 (twice as fast: speeds, accelerations and jerks exceeded)",
    "offset ok": "positions shifted by up to ±8e6 m (within 2^23 m)",
    "offset far": "positions shifted by ±1e9 m (beyond 2^23 m)",
    "decimals": "positions rounded to 4–6 decimals",
    "degrees": "theta in degrees",
    "reversed heading": "theta + π",
    "segment faster": "one segment's motion compressed in time: its a_w exceeded",
    "field count": "one row with a field missing",
    "comments": "comment and blank lines, CRLF, a BOM",
    "columns shuffled": "the columns in another order, a text column added",
}

#: Family -> exit code an honest verify gives (None: depends on the draw).
EXPECT: dict[str, int | None] = {
    "intact": 0,
    "text cell": 2,
    "empty cell": 2,
    "nan cell": 2,
    "segment label": 2,
    "segment order": 2,
    "time order": 2,
    "time tiny": 2,
    "time scaled": 5,
    "offset ok": 0,
    "offset far": 2,
    "decimals": 0,
    "degrees": 5,
    "reversed heading": 5,
    "segment faster": 5,
    "field count": 2,
    "comments": 0,
    "columns shuffled": 0,
}


def _fmt(v: float) -> str:
    return repr(float(v))


def hostile_trajectory_csv(table: dict[str, np.ndarray], family: str, seed: int) -> str:
    """The CSV text of ``table`` (columns ``t, x, y, theta, segment`` at least) damaged
    as ``family`` says.

    Parameters
    ----------
    table : dict of str to numpy.ndarray
        A trajectory that passes ``verify`` (SI units, radians).
    family : str
        A key of :data:`CSV_FAMILIES`.
    seed : int
        Seed of the draw (which row, which column, which value).
    """
    if family not in CSV_FAMILIES:
        raise ValueError(f"unknown family {family!r}")
    rng = np.random.default_rng(seed)
    cols = {k: np.array(v, dtype=float) for k, v in table.items()}
    n = cols["t"].size
    names = list(cols)
    cell: tuple[int, str, str] | None = None
    drop_field: int | None = None
    if family in ("text cell", "empty cell", "nan cell"):
        col = str(rng.choice(names))
        text = {"text cell": str(rng.choice(["x", "n/a", "1,5", "0x10", "1_0"])),
                "empty cell": "",
                "nan cell": str(rng.choice(["nan", "inf", "-inf"]))}[family]  # fmt: skip
        cell = (int(rng.integers(0, n)), col, text)
    elif family == "segment label":
        label = str(rng.choice(["1e20", "-1", "2.5", "1e300"]))
        cell = (int(rng.integers(0, n)), "segment", label)
    elif family == "segment order":
        seg = cols["segment"].copy()
        a = int(rng.integers(0, int(seg.max())))
        rows = np.flatnonzero(seg == a + 1)
        seg[rows[len(rows) // 2]] = a  # segment a comes back inside segment a + 1
        cols["segment"] = seg
    elif family == "time order":
        i = int(rng.integers(1, n - 1))
        cols["t"][[i, i + 1]] = cols["t"][[i + 1, i]]
    elif family == "time tiny":
        cols["t"] = cols["t"] * 1e-300
    elif family == "time scaled":
        cols["t"] = cols["t"] * 0.5
    elif family == "offset ok":
        cols["x"] = cols["x"] + rng.uniform(-8e6, 8e6)
        cols["y"] = cols["y"] + rng.uniform(-8e6, 8e6)
    elif family == "offset far":
        cols[str(rng.choice(["x", "y"]))] += float(rng.choice([-1e9, 1e9]))
    elif family == "decimals":
        k = int(rng.integers(4, 7))
        cols["x"], cols["y"] = np.round(cols["x"], k), np.round(cols["y"], k)
    elif family == "degrees":
        cols["theta"] = np.degrees(cols["theta"])
    elif family == "reversed heading":
        cols["theta"] = cols["theta"] + np.pi
    elif family == "segment faster":
        seg = cols["segment"]
        k = int(rng.integers(0, int(seg.max()) + 1))
        rows = np.flatnonzero(seg == k)
        t = cols["t"].copy()
        dt = np.diff(t)
        dt[rows[:-1]] *= 0.5  # the segment's own steps twice as fast: a_w × 4 there
        cols["t"] = np.concatenate([[t[0]], t[0] + np.cumsum(dt)])
    elif family == "field count":
        drop_field = int(rng.integers(0, n))
    lines = [",".join(names)]
    for i in range(n):
        fields = [_fmt(cols[c][i]) for c in names]
        fields[names.index("segment")] = str(int(cols["segment"][i]))
        if cell is not None and cell[0] == i:
            fields[names.index(cell[1])] = cell[2]
        if drop_field == i:
            fields = fields[:-1]
        lines.append(",".join(fields))
    if family == "comments":
        lines.insert(1, "# written by another tool")
        lines.insert(int(rng.integers(2, n)), "")
        return "\ufeff" + "\r\n".join(lines) + "\r\n"
    if family == "columns shuffled":
        order = rng.permutation(len(names))
        rows = [line.split(",") for line in lines]
        rows = [[r[j] for j in order] + ["label" if i == 0 else f"p{i}"]
                for i, r in enumerate(rows)]  # fmt: skip
        return "\n".join(",".join(r) for r in rows) + "\n"
    return "\n".join(lines) + "\n"
