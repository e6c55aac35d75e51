"""``verify`` is honest on every input (issue 23 item 1).

Neither way fooled: a non-numeric cell is exit 2 naming its row and column (never a
dropped column and a false pass), segment labels the checks do not expect are an error
(library too), the planner's own output passes at every ``--dt`` (rest and heading at
coarse steps), at coordinates up to the planner's 2²³ m (refused beyond), with very
large limits; numerical warnings never reach the user; one line on stderr always.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from _planned import bundled_plan

import comfort_planner as cp
from comfort_planner.cli.verify import main
from comfort_planner.errors import SampleError, SizeError
from comfort_planner.limits import Limits
from comfort_planner.trajectory.csv_io import read_trajectory_csv, write_samples_csv
from comfort_planner.verification import checks
from comfort_planner.verification.checks import verify_samples
from waypoints import bundled

AL = str(bundled("AL.csv"))


@pytest.fixture(scope="module")
def al_traj():
    return bundled_plan("AL.csv")


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _write(path, table: dict, cell=None) -> None:
    """A CSV of ``table``'s columns (repr floats); ``cell = (row, column, text)`` replaces
    one data cell."""
    names = list(table)
    rows = np.column_stack([np.asarray(table[n], dtype=float) for n in names])
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for i, r in enumerate(rows):
            fields = [repr(float(v)) for v in r]
            if cell is not None and cell[0] == i:
                fields[names.index(cell[1])] = cell[2]
            f.write(",".join(fields) + "\n")


def _straight_two_segments(dt=0.01):
    """6 m in 10 s, s = A(t/T − sin(2πt/T)/2π); segment 0 is the first quarter of the
    length (most of the acceleration), segment 1 the rest."""
    t = np.arange(0.0, 10.0 + dt / 2, dt)
    t[-1] = 10.0
    s = 6.0 * (t / 10.0 - np.sin(2 * np.pi * t / 10.0) / (2 * np.pi))
    seg = (s > 1.5).astype(int)
    return {"t": t, "x": s, "y": np.zeros_like(s), "theta": np.zeros_like(s), "segment": seg}


# --------------------------------------------------------------------------- cells


def test_a_non_numeric_segment_cell_is_exit_2_not_a_dropped_check(tmp_path, capsys):
    """Segment 0 breaks the a_w bound, the whole trip does not: with the segment column
    the file fails (exit 5); with one 'x' in that column it used to pass as one segment
    ("all 11 checks hold"); now exit 2 naming the row and the column."""
    table = _straight_two_segments()
    res = verify_samples(table["t"], table["x"], table["y"], table["segment"],
                         Limits(aw_max=100.0))  # fmt: skip
    seg0 = res.get("a_w segment 0").value
    whole = verify_samples(table["t"], table["x"], table["y"], None, Limits(aw_max=100.0))
    bound = 0.5 * (seg0 + whole.get("a_w segment 0").value)
    assert whole.get("a_w segment 0").value < bound / 1.03 < seg0 / 1.03  # a real gap
    good = tmp_path / "good.csv"
    _write(good, table)
    code, _, err = run([good, "--aw-max", bound], capsys)
    assert code == 5 and "a_w of segment segment 0" in err
    tampered = tmp_path / "tampered.csv"
    _write(tampered, table, cell=(500, "segment", "x"))
    code, out, err = run([tampered, "--aw-max", bound], capsys)
    assert code == 2 and out == ""
    assert err == f"verify: {tampered}:502: column segment: 'x' is not a number (the column " \
        "holds numbers in other rows)\n"  # fmt: skip


@pytest.mark.parametrize("column", ["theta", "x", "t"])
def test_a_non_numeric_cell_in_any_column_is_exit_2(column, tmp_path, capsys):
    """θ in degrees fails the heading check; one non-numeric θ cell no longer drops the
    column (a false pass): exit 2, row and column named."""
    table = _straight_two_segments()
    table["theta"] = np.degrees(np.full_like(table["t"], 0.3))
    f = tmp_path / "deg.csv"
    _write(f, table)
    assert run([f], capsys)[0] == 5
    _write(f, table, cell=(7, column, "n/a"))
    code, _, err = run([f], capsys)
    assert code == 2 and f":9: column {column}: 'n/a' is not a number" in err
    assert len(err.splitlines()) == 1


def test_a_text_segment_or_theta_column_is_refused(tmp_path, capsys):
    table = _straight_two_segments()
    names = ",".join(table) + "\n"
    rows = [",".join([repr(float(table[k][i])) for k in ("t", "x", "y", "theta")] + ["AB"])
            for i in range(table["t"].size)]  # fmt: skip
    f = tmp_path / "text.csv"
    f.write_text(names + "\n".join(rows) + "\n")
    code, _, err = run([f], capsys)
    assert code == 2 and "column segment holds text" in err


@pytest.mark.parametrize(
    ("value", "needle"),
    [("1e20", "1e+20 is beyond"), ("1.5", "1.5 is not an integer"), ("-3e9", "beyond")],
)
def test_segment_labels_that_are_not_labels_are_exit_2(value, needle, tmp_path, capsys):
    """1e20 used to pass with a cast warning; now one line, exit 2."""
    table = _straight_two_segments()
    f = tmp_path / "s.csv"
    _write(f, table, cell=(300, "segment", value))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy cast warning either
        code, _, err = run([f], capsys)
    assert code == 2 and needle in err and len(err.splitlines()) == 1


# --------------------------------------------------------------------------- library labels


def test_library_segment_labels_it_does_not_expect_raise():
    """``verify_samples(t, x, y, segment - 100, Limits(aw_max=0.01)).ok`` was True: every
    per-segment a_w check was dropped. Now each unexpected label raises."""
    table = _straight_two_segments()
    t, x, y, seg = table["t"], table["x"], table["y"], table["segment"]
    tight = Limits(aw_max=0.01)
    assert not verify_samples(t, x, y, seg, tight).ok  # the honest verdict
    bad = {
        "negative": (seg - 100, None, "is negative|not a segment"),
        "beyond names": (seg + 1, ["AB", "BC"], "only 2 segment_names"),
        "huge": (seg * 1e20, None, "not a segment"),
        "fraction": (seg + 0.5, None, "not an integer label"),
        "decreasing": (seg[::-1].copy(), None, "must not decrease"),
        "names unreached": (np.zeros_like(seg), ["AB", "BC"], "run from segment 0 to 0"),
        "nan": (np.where(seg == 1, np.nan, 0.0), None, "not an integer label"),
        "shape": (seg[:-1], None, "one label per sample"),
    }
    for name, (labels, names, needle) in bad.items():
        with pytest.raises(SampleError, match=needle):
            verify_samples(t, x, y, labels, tight, segment_names=names)
        assert name
    with pytest.raises(TypeError, match="segment must be an array of integers"):
        verify_samples(t, x, y, ["a"] * t.size, tight)
    with pytest.raises(SampleError, match="stop waypoint 0 is not an interior"):
        verify_samples(t, x, y, seg, tight, stop_waypoints=[0])
    with pytest.raises(TypeError, match="stop_waypoints must be integers"):
        verify_samples(t, x, y, seg, tight, stop_waypoints=[1.0])


# --------------------------------------------------------------------------- sampling


@pytest.mark.parametrize("dt", [0.01, 0.05, 0.1, 0.2, 0.5, 1.0])
def test_the_planners_output_passes_at_every_dt(dt, al_traj, tmp_path, capsys):
    """``plan AL.csv --dt 0.1 && verify`` exited 5 ("speed at start 0.00166; heading
    3.142"), also at 0.2: the heading of a chair at rest came from finite differences
    and rest was judged without the offset a jerk-limited start has over one step."""
    f = tmp_path / "al.csv"
    write_samples_csv(al_traj.sample(dt), f)
    code, out, err = run([f, "--waypoints", AL], capsys)
    assert code == 0, err
    assert err == "" and "verdict: all" in out
    code, out, err = run([f], capsys)  # the segment column instead of the route
    assert code == 0, err


def test_very_large_limits_plan_and_verify(tmp_path, capsys):
    """A jerk bound of 100 m/s³ made the rest-at-start check fail at the 10 ms of
    certification (100 · 0.01² / 6 = 0.00166 m/s): plan exited 3."""
    from comfort_planner.cli.plan import main as plan_main

    out = tmp_path / "t.csv"
    code = plan_main([AL, "--v-max", "1.9", "--a-max", "10", "--jerk-max", "100", "--aw-max",
                      "10", "-o", str(out)])  # fmt: skip
    capsys.readouterr()
    assert code == 0
    code, _, err = run([out, "--v-max", "1.9", "--a-max", "10", "--jerk-max", "100",
                        "--aw-max", "10"], capsys)  # fmt: skip
    assert code == 0, err


def test_coordinates_up_to_the_planners_maximum_and_refused_beyond(al_traj, tmp_path, capsys):
    """A–L shifted by +1e9 m gave a false tangential jerk of 1.13: refused now, as plan
    refuses it (beyond 2²³ m); just inside (8e6 m, where the float spacing is 1.9e-9 m)
    the same trajectory passes."""
    smp = al_traj.sample(0.01)
    for offset, code_wanted in ((8.0e6, 0), (-8.0e6, 0), (1.0e9, 2), (2.0**23 + 1.0, 2)):
        res = None
        try:
            res = verify_samples(smp.t, smp.x + offset, smp.y, smp.segment, al_traj.limits,
                                 theta=smp.theta)  # fmt: skip
        except SizeError as exc:
            assert code_wanted == 2 and "shift the coordinates" in str(exc)
            continue
        assert code_wanted == 0 and res.ok, res.describe()
        base = verify_samples(smp.t, smp.x, smp.y, smp.segment, al_traj.limits)
        jerk = res.get("peak tangential jerk").value  # less its rounding bound there
        assert 0.0 <= base.get("peak tangential jerk").value - jerk < 0.06
    f = tmp_path / "far.csv"
    table = {"t": smp.t, "x": smp.x + 1e9, "y": smp.y, "theta": smp.theta,
             "segment": smp.segment}  # fmt: skip
    _write(f, table)
    code, _, err = run([f], capsys)
    assert code == 2 and "too large" in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("scale", [1e-300, 1e-12, 1e-6])
def test_times_too_fine_for_the_coordinates_are_one_line(scale, al_traj, tmp_path, capsys):
    """t × 1e-300 printed 21 warning lines and reported nan; now one line, exit 2 (the
    derivatives cannot be resolved at that step)."""
    smp = al_traj.sample(0.01)
    f = tmp_path / "tiny.csv"
    _write(f, {"t": smp.t * scale, "x": smp.x, "y": smp.y, "segment": smp.segment})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code, out, err = run([f], capsys)
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert "cannot resolve" in err


def test_a_fine_sampling_is_judged_on_fewer_samples_and_still_catches(al_traj):
    """At 0.1 ms the float rounding of the positions makes a third difference uncertain
    by ~0.3 m/s³: every 2nd sample is judged, and a real violation is still found."""
    smp = al_traj.sample(1e-4)
    res = verify_samples(smp.t, smp.x, smp.y, smp.segment, al_traj.limits, theta=smp.theta)
    assert res.ok and res.stride >= 2
    tight = Limits(jerk_max=0.9)
    bad = verify_samples(smp.t, smp.x, smp.y, smp.segment, tight, theta=smp.theta)
    assert not bad.get("peak tangential jerk").ok


def test_positions_written_with_few_decimals_are_not_a_false_jerk(al_traj):
    """Six decimals leave ±5e-7 m per coordinate: at 10 ms a false jerk of metres per s³.
    The decimal step is found and the record judged on fewer samples."""
    smp = al_traj.sample(0.01)
    x, y = np.round(smp.x, 6), np.round(smp.y, 6)
    res = verify_samples(smp.t, x, y, smp.segment, al_traj.limits, theta=smp.theta)
    assert res.ok, res.describe()
    assert res.stride > 1
    assert checks._decimal_quantum(x) == pytest.approx(1e-6)
    assert checks._decimal_quantum(smp.x) == 0.0  # full precision
    assert checks._decimal_quantum(np.zeros(5)) == 0.0  # a constant is exact


def test_no_numerical_warning_escapes_the_library():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(1e-3, 1e-2, 400))
    hostile = [
        (t, np.zeros_like(t), np.zeros_like(t)),  # never moves
        (t, rng.normal(0, 1e3, t.size), rng.normal(0, 1e3, t.size)),  # noise
        (t * 1e-200, np.cumsum(np.ones_like(t)), np.zeros_like(t)),  # absurd speeds
        (t, np.where(np.arange(t.size) == 50, 1e6, 0.0), np.zeros_like(t)),  # one spike
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for tt, x, y in hostile:
            try:
                res = verify_samples(tt, x, y, None, Limits())
            except SampleError:
                continue
            assert all(isinstance(c.ok, bool) for c in res.checks)


# --------------------------------------------------------------------------- rest


def _start_moving(v0, a0=0.0, dt=0.01, duration=6.0):
    """A straight record that starts with speed v0 (m/s) and acceleration a0 (m/s²),
    then brakes smoothly to rest: the start state is what is judged."""
    t = np.arange(0.0, duration + dt / 2, dt)
    t[-1] = duration
    T = duration
    # s(t) = v0 t + a0 t²/2 (1 - t/T)^3 ... a smooth profile ending at rest is not needed:
    # the end is free below.
    s = v0 * t + 0.5 * a0 * t**2 + 0.02 * t**3 / T
    return t, s, np.zeros_like(s)


@pytest.mark.parametrize("dt", [0.01, 0.2])
def test_rest_at_start_is_judged_with_the_offset_of_one_step(dt):
    """A chair at rest at t0 (v = a = 0) moves at most jerk_max·h²/6 on average over the
    next h seconds. A record starting at 5 mm/s (at 10 ms) or 2 cm/s (at 0.2 s) is not at
    rest: caught (the tolerance times 10 would let both pass); one starting at rest
    passes at either step."""
    lim = Limits()
    v0 = 0.005 if dt == 0.01 else 0.02
    t, x, y = _start_moving(v0, dt=dt)
    moving = verify_samples(t, x, y, None, lim, end=None)
    c = moving.get("speed at start")
    assert not c.ok, c
    tol = 1e-3 + lim.jerk_max * dt**2 / 6.0
    assert c.limit == pytest.approx(tol)
    assert c.value == pytest.approx(v0, rel=0.05)
    t, x, y = _start_moving(0.0, dt=dt)
    assert verify_samples(t, x, y, None, lim, end=None).get("speed at start").ok
    # Declared moving at v0: then it holds, and rest fails.
    t, x, y = _start_moving(v0, dt=dt)
    assert verify_samples(t, x, y, None, lim, start=(v0, 0.0), end=None).get("speed at start").ok


def test_an_acceleration_at_a_declared_rest_start_is_caught():
    lim = Limits()
    t, x, y = _start_moving(0.0, a0=0.06)
    res = verify_samples(t, x, y, None, lim, end=None)
    assert res.get("speed at start").ok  # 0.06 · 0.01 / 2: too small to see in v
    c = res.get("|a_t| at start")
    assert not c.ok and c.value == pytest.approx(0.06, rel=0.1)
    assert c.limit == pytest.approx(2e-2 + lim.jerk_max * 0.01)
    ok = verify_samples(t, x, y, None, lim, start=(0.0, 0.06), end=None)
    assert ok.get("|a_t| at start").ok


def test_rest_at_the_end_with_a_short_last_step(al_traj):
    """The final instant may be a fraction of a step after the last regular sample: the
    end state is judged over a span of at least half a step (no rounding blow-up)."""
    d = al_traj.duration
    smp = al_traj.at(np.concatenate([np.arange(0.0, d - 0.02, 0.01), [d - 5e-7, d]]))
    assert smp.t[-1] - smp.t[-2] < 1e-6
    res = verify_samples(smp.t, smp.x, smp.y, smp.segment, al_traj.limits, theta=smp.theta)
    assert res.ok, res.describe()


# --------------------------------------------------------------------------- heading


def test_heading_is_judged_chord_by_chord():
    table = _straight_two_segments(dt=0.1)
    t, x, y, seg = table["t"], table["x"], table["y"], table["segment"]
    lim = Limits(aw_max=100.0)
    # A straight along +x: theta 0 holds, 0.005 rad off holds, 0.05 off fails; π (the
    # chair turned round) moves against its heading: that check fails.
    for off, ok in ((0.0, True), (0.005, True), (0.05, False)):
        res = verify_samples(t, x, y, seg, lim, theta=np.full_like(t, off))
        assert res.get("heading vs travel direction").ok is ok, off
    res = verify_samples(t, x, y, seg, lim, theta=np.full_like(t, math.pi))
    assert not res.get("motion against the declared direction").ok and not res.ok
    # At rest (no chord) any heading is the file's own: not judged.
    rest = np.zeros_like(t)
    res = verify_samples(t, rest, rest, None, lim, theta=np.full_like(t, 2.0))
    assert res.get("heading vs travel direction").ok


def test_a_chord_must_lie_between_the_headings_of_its_samples():
    """On a circle every chord's direction is the mean of its two end headings; a θ
    column shifted by half the step's turn and more falls outside."""
    r, w = 3.0, 0.3
    t = np.arange(0.0, 10.0, 0.2)
    th = w * t
    x, y = r * np.sin(th), r * (1 - np.cos(th))
    lim = Limits(aw_max=100.0)
    ok = verify_samples(t, x, y, None, lim, theta=th, start=(r * w, 0.0), end=None)
    assert ok.get("heading vs travel direction").ok
    step = w * 0.2
    late = verify_samples(t, x, y, None, lim, theta=th - 0.5 * step - 0.02,
                          start=(r * w, 0.0), end=None)  # fmt: skip
    assert not late.get("heading vs travel direction").ok


# --------------------------------------------------------------------------- a_w windows


def test_segment_aw_counts_each_piece_once_and_the_boundary_pieces_at_most():
    """Hand-built pieces (a² per second, trapezoid): segment 0 owns pieces 0, 1, segment 1
    pieces 3, 4, segment 2 pieces 6, 7, 8; pieces 2 and 5 straddle a boundary and count
    wholly (at their smaller end value) or not at all, whichever gives the smaller a_w."""
    t = np.arange(10.0)
    seg = np.array([0, 0, 0, 1, 1, 1, 2, 2, 2, 2])
    sq = np.array([2.0, 1.0, 5.0, 9.0, 4.0, 6.0, 6.0, 0.0, 0.0, 0.0])
    piece = 0.5 * (sq[1:] + sq[:-1])  # 1.5, 3, 7, 6.5, 5, 6, 3, 0, 0
    low = np.minimum(sq[1:], sq[:-1])  # 1, 1, 5, 4, 4, 6, 0, 0, 0
    got = dict(checks._segment_aw(t, seg, piece, low, 1.0))
    # segment 0: own pieces 0, 1: 4.5 / 2; with piece 2 (low 5): 9.5 / 3 -> 2.25.
    assert got[0] == pytest.approx(1.5)
    # segment 1: own pieces 3, 4: 11.5 / 2; with piece 2 (low 5): 16.5 / 3; with piece 5
    # (low 6): 17.5 / 3; both: 22.5 / 4 -> the smallest is 16.5 / 3 = 5.5.
    assert got[1] == pytest.approx(math.sqrt(5.5))
    # segment 2: own pieces 6, 7, 8: 3 / 3; with piece 5 (low 6): 9 / 4 -> 1.
    assert got[2] == pytest.approx(1.0)
    # One sample in a segment: only the boundary pieces give it a window.
    seg1 = np.array([0, 0, 0, 0, 0, 1, 2, 2, 2, 2])
    got1 = dict(checks._segment_aw(t, seg1, piece, low, 1.0))
    assert got1[1] == pytest.approx(math.sqrt(min(low[4], low[5])))
    # NaN in one segment stays there.
    bad = piece.copy()
    bad[0] = np.nan
    got2 = dict(checks._segment_aw(t, seg, bad, low, 1.0))
    assert math.isnan(got2[0]) and got2[1] == pytest.approx(got[1])


def test_a_segment_boundary_between_samples_never_makes_a_false_violation(al_traj):
    """At a coarse step the boundary lies between two samples of different segments:
    the a_w judged is the smallest the samples allow (it was 0.3199 > 0.31 at 0.5 s)."""
    smp = al_traj.sample(0.5)
    res = verify_samples(smp.t, smp.x, smp.y, smp.segment, al_traj.limits,
                         segment_names=al_traj.path.segment_names)  # fmt: skip
    assert all(c.ok for c in res.checks if c.name.startswith("a_w ")), res.describe()
    fine = cp.verify(al_traj)
    for c in fine.checks:
        if c.name.startswith("a_w "):
            assert c.value == pytest.approx(al_traj.limits.aw_max, rel=0.02)


def test_a_trajectory_read_from_its_csv_gives_the_same_verdict(al_traj, tmp_path):
    f = tmp_path / "al.csv"
    write_samples_csv(al_traj.sample(0.01), f)
    table = read_trajectory_csv(f)
    a = verify_samples(table["t"], table["x"], table["y"], table["segment"], al_traj.limits,
                       theta=table["theta"], segment_names=al_traj.path.segment_names)  # fmt: skip
    b = cp.verify(al_traj)
    assert [(c.name, c.ok) for c in a.checks] == [(c.name, c.ok) for c in b.checks]
    # the file's positions are written to 1e-12 m (CSV_DECIMALS): the figures agree to
    # that rounding's effect at 10 ms
    for ca, cb in zip(a.checks, b.checks, strict=True):
        assert ca.value == pytest.approx(cb.value, rel=1e-6, abs=1e-6), ca.name
