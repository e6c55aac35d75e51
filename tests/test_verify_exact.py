"""The verification's exact promises (issue 23 item 4, mutation testing).

Every message, check name, limit, segment and time the verification reports is compared
whole here, on hand-built inputs whose answer is known without running the checks: the
refusal of each bad argument (naming it), the boundary values of each comparison, the
windows the end states are judged over, how a check picks its worst sample and where it
places it. No planner runs here except one cached plan (``_planned.py``) for
:func:`~comfort_planner.verification.checks.verify`'s own arguments.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from _planned import poses_plan

from comfort_planner.errors import PlanningError, SampleError, SizeError
from comfort_planner.io.sizing import MAX_SAMPLES, MAX_WAYPOINTS
from comfort_planner.limits import Limits
from comfort_planner.trajectory.states import PathState
from comfort_planner.trajectory.trajectory import Trajectory
from comfort_planner.verification import checks
from comfort_planner.verification.checks import Check, certify, verify, verify_samples

T4 = np.array([0.0, 1.0, 2.0, 3.0])
ACCEPTED = "a 1-D array of real numbers (numpy array, list or tuple)"


# --------------------------------------------------------------------------- arrays


class _Sized:
    """Claims ``size`` samples without holding them."""

    def __init__(self, size):
        self.size = size


@pytest.mark.parametrize(
    ("value", "error", "message"),
    [
        (None, TypeError, f"x must be {ACCEPTED}, got NoneType"),
        ("1,2", TypeError, f"x must be {ACCEPTED}, got str"),
        (b"12", TypeError, f"x must be {ACCEPTED}, got bytes"),
        ({"a": 1}, TypeError, f"x must be {ACCEPTED}, got dict"),
        (5, TypeError, f"x must be {ACCEPTED}, got int"),
        ([[1.0, 2.0], [3.0]], TypeError, f"x must be {ACCEPTED} (not ragged)"),
        ([1j, 2.0], TypeError, "x must be real numbers, got complex values (complex128)"),
        (["a", "b"], TypeError, f"x must be {ACCEPTED}, got values of dtype <U1"),
        ([True, False], TypeError, f"x must be {ACCEPTED}, got values of dtype bool"),
        (np.zeros((2, 2)), SampleError, "x must be one-dimensional, got shape (2, 2)"),
        ([0.0, 1.0, math.nan], SampleError, "x[2] is not finite (nan)"),
        ([0.0, -math.inf, 1.0], SampleError, "x[1] is not finite (-inf)"),
        (_Sized(MAX_SAMPLES + 1), SampleError,
         f"x has {MAX_SAMPLES + 1} samples, more than the maximum {MAX_SAMPLES}"),
        (_Sized(MAX_SAMPLES), TypeError, f"x must be {ACCEPTED}, got values of dtype object"),
    ],
)  # fmt: skip
def test_real_array_names_the_array_and_what_is_wrong(value, error, message):
    with pytest.raises(error) as err:
        checks._real_array("x", value)
    assert str(err.value) == message and type(err.value) is error


def test_real_array_converts_and_counts():
    out = checks._real_array("y", [1, 2, 3], 3)
    assert out.dtype == np.float64 and out.tolist() == [1.0, 2.0, 3.0]
    assert checks._real_array("y", np.arange(3, dtype=np.uint8)).dtype == np.float64
    assert checks._real_array("y", (0.5, 1.5)).size == 2
    with pytest.raises(SampleError) as err:
        checks._real_array("y", [1.0, 2.0], 3)
    assert str(err.value) == "y has 2 samples, t has 3"


def test_verify_samples_names_each_bad_array():
    lim = Limits()
    for kw, name in (({"theta": [0.0] * 3}, "theta"), ({"direction": [1] * 5}, "direction")):
        with pytest.raises(SampleError) as err:
            verify_samples(T4, T4, T4 * 0, None, lim, **kw)
        assert str(err.value) == f"{name} has {3 if name == 'theta' else 5} samples, t has 4"
    with pytest.raises(SampleError) as err:
        verify_samples(T4, T4[:3], T4, None, lim)
    assert str(err.value) == "x has 3 samples, t has 4"
    with pytest.raises(SampleError) as err:
        verify_samples(T4, T4, T4[:3], None, lim)
    assert str(err.value) == "y has 3 samples, t has 4"
    with pytest.raises(TypeError) as err:
        verify_samples("t", T4, T4, None, lim)
    assert str(err.value) == f"t must be {ACCEPTED}, got str"
    with pytest.raises(SampleError) as err:
        verify_samples(T4[:3], T4[:3], T4[:3], None, lim)
    assert str(err.value) == "needs at least 4 samples to recompute jerk, got 3"
    for t, i, at, after in (([0.0, 1.0, 1.0, 2.0], 2, "1.0", "1.0"),
                            ([0.0, 1.0, 2.0, 1.5], 3, "1.5", "2.0"),
                            ([1.0, 0.0, 2.0, 3.0], 1, "0.0", "1.0")):  # fmt: skip
        np_ = r"(np\.float64\()?"  # (the numpy repr of a scalar, before the fix)
        with pytest.raises(SampleError, match=rf"t must increase strictly: t\[{i}\] = {np_}"
                           rf"{at}\)? after {np_}{after}"):  # fmt: skip
            verify_samples(t, T4, T4, None, lim)


def test_messages_show_plain_numbers_not_numpy_reprs():
    """numpy 2 writes a scalar's repr as ``np.float64(1.0)``: the messages show 1.0."""
    with pytest.raises(SampleError) as err:
        verify_samples([0.0, 1.0, 1.0, 2.0], T4, T4, None, Limits())
    assert str(err.value) == "t must increase strictly: t[2] = 1.0 after 1.0"
    with pytest.raises(SampleError) as err:
        verify_samples(np.array([0.0, 1.0, 2.0, 1.5]), T4, T4, None, Limits())
    assert str(err.value) == "t must increase strictly: t[3] = 1.5 after 2.0"
    with pytest.raises(ValueError) as err:
        checks._pair("start", np.array([math.nan, 0.0]))
    assert str(err.value) == "start speed must be finite, got nan"
    with pytest.raises(ValueError) as err:
        checks._pair("start", np.array([-0.5, 0.0]))
    assert str(err.value) == "start speed must be >= 0 (forward only), got -0.5"


def test_verify_samples_refuses_bad_limits_rtol_and_names():
    with pytest.raises(TypeError) as err:
        verify_samples(T4, T4, T4, None, {"v_max": 1.0})
    assert str(err.value) == (
        "limits must be a comfort_planner.Limits, got dict (build one with Limits(**d))"
    )
    with pytest.raises(TypeError) as err:
        verify_samples(T4, T4, T4, None, None)
    assert str(err.value) == "limits must be a comfort_planner.Limits, got NoneType"
    for bad, kind in ((True, "bool"), ("0.1", "str"), (None, "NoneType")):
        with pytest.raises(TypeError) as err:
            verify_samples(T4, T4, T4, None, Limits(), rtol=bad)
        assert str(err.value) == f"rtol must be a real number, got {kind}"
    for bad in (1.0, -1e-9, math.nan, math.inf):
        with pytest.raises(ValueError) as err:
            verify_samples(T4, T4, T4, None, Limits(), rtol=bad)
        assert str(err.value) == f"rtol must be in [0, 1), got {bad!r}"
    with pytest.raises(TypeError) as err:
        verify_samples(T4, T4, T4, None, Limits(), segment_names="AB")
    assert str(err.value) == "segment_names must be a sequence of names, not one str"
    # names are made strings; rtol 0 and 1 - 1e-9 are accepted
    res = verify_samples(T4, T4 * 0, T4 * 0, None, Limits(), segment_names=(7,), rtol=0.0)
    assert res.get("a_w 7").segment == "7"
    verify_samples(T4, T4 * 0, T4 * 0, None, Limits(), rtol=1 - 1e-9)
    with pytest.raises(SizeError) as err:
        verify_samples(T4, T4 + 2.0**24, T4 * 0, None, Limits())
    assert str(err.value).startswith("x coordinate 1.67772e+07 m is too large")
    with pytest.raises(SizeError) as err:
        verify_samples(T4, T4 * 0, T4 - 2.0**24, None, Limits())
    assert str(err.value).startswith("y coordinate 1.67772e+07 m is too large")


# --------------------------------------------------------------------------- labels


@pytest.mark.parametrize(
    ("segment", "names", "error", "message"),
    [
        ("0011", None, TypeError, "segment must be an array of integers, got str"),
        (b"0011", None, TypeError, "segment must be an array of integers, got bytes"),
        ({0: 0}, None, TypeError, "segment must be an array of integers, got dict"),
        ([[0, 0], [1]], None, TypeError, "segment must be an array of integers (not ragged)"),
        (["a"] * 4, None, TypeError, "segment must be an array of integers, got values of "
                                     "dtype <U1"),
        ([True] * 4, None, TypeError, "segment must be an array of integers, got values of "
                                      "dtype bool"),
        ([0, 0, 1], None, SampleError, "segment must have one label per sample (4), got shape "
                                       "(3,)"),
        (np.zeros((4, 1)), None, SampleError, "segment must have one label per sample (4), "
                                              "got shape (4, 1)"),
        ([0.0, 0.0, 0.5, 1.0], None, SampleError, "segment[2] = 0.5 is not an integer label"),
        ([0.0, math.nan, 1.0, 1.0], None, SampleError, "segment[1] = nan is not an integer "
                                                       "label"),
        ([0.0, 0.0, 1.0, math.inf], None, SampleError, "segment[3] = inf is not an integer "
                                                       "label"),
        ([0, -1, 0, 0], None, SampleError, "segment[1] = -1 is not a segment: labels are "
                                           "0-based segment indices"),
        ([0.0, 0.0, -2.0, 0.0], None, SampleError, "segment[2] = -2.0 is not a segment: labels "
                                                   "are 0-based segment indices"),
        ([0, 0, 1, 2], ["A", "B"], SampleError, "segment[3] = 2 is not a segment: only 2 "
                                                "segment_names were given (labels 0 to 1)"),
        ([0, 0, 1, MAX_WAYPOINTS - 1], None, SampleError,
         f"segment[3] = {MAX_WAYPOINTS - 1} is not a segment: more than the maximum "
         f"{MAX_WAYPOINTS - 1} segments"),
        ([0, 1, 1, 0], None, SampleError, "segment[3] = 0 after 1: labels must not decrease "
                                          "(each segment is one run of samples, in order)"),
        ([0, 2, 1, 1], None, SampleError, "segment[2] = 1 after 2: labels must not decrease "
                                          "(each segment is one run of samples, in order)"),
        ([0, 0, 0, 0], ["A", "B"], SampleError, "the samples run from segment 0 to 0, but 2 "
                                                "segment_names were given (0 to 1)"),
        ([1, 1, 1, 1], ["A", "B"], SampleError, "the samples run from segment 1 to 1, but 2 "
                                                "segment_names were given (0 to 1)"),
    ],
)  # fmt: skip
def test_segment_labels_name_the_first_bad_label(segment, names, error, message):
    with pytest.raises(error) as err:
        checks._segment_labels(segment, 4, names)
    assert str(err.value) == message and type(err.value) is error


def test_segment_labels_accepted():
    none = checks._segment_labels(None, 4, None)
    assert none.dtype == np.int64 and none.tolist() == [0, 0, 0, 0]
    labels = checks._segment_labels([0.0, 0.0, 1.0, 1.0], 4, ["A", "B"])
    assert labels.dtype == np.int64 and labels.tolist() == [0, 0, 1, 1]
    top = checks._segment_labels(np.array([0, 1, 2, MAX_WAYPOINTS - 2], np.uint16), 4, None)
    assert top.tolist() == [0, 1, 2, MAX_WAYPOINTS - 2]  # the largest label accepted
    # a label skipped (a segment shorter than the sampling) is accepted
    assert checks._segment_labels([0, 0, 2, 2], 4, ["A", "B", "C"]).tolist() == [0, 0, 2, 2]


# --------------------------------------------------------------------------- states


@pytest.mark.parametrize(
    ("value", "error", "message"),
    [
        (5, TypeError, "end must be a (speed m/s, acceleration m/s²) pair or a PathState, got "
                       "int"),
        ((1.0, 2.0, 3.0), TypeError, "end must be a (speed m/s, acceleration m/s²) pair or a "
                                     "PathState, got tuple"),
        (SimpleNamespace(v=1.0), TypeError, "end must be a (speed m/s, acceleration m/s²) pair "
                                            "or a PathState, got SimpleNamespace"),
        ((True, 0.0), TypeError, "end speed must be a real number, got bool"),
        (("1", 0.0), TypeError, "end speed must be a real number, got str"),
        ((0.0, None), TypeError, "end acceleration must be a real number, got NoneType"),
        ((0.0, False), TypeError, "end acceleration must be a real number, got bool"),
        ((math.nan, 0.0), ValueError, "end speed must be finite, got nan"),
        ((0.0, math.inf), ValueError, "end acceleration must be finite, got inf"),
        ((-0.1, 0.0), ValueError, "end speed must be >= 0 (forward only), got -0.1"),
    ],
)  # fmt: skip
def test_boundary_states_name_the_bad_part(value, error, message):
    with pytest.raises(error) as err:
        checks._pair("end", value)
    assert str(err.value) == message and type(err.value) is error


def test_boundary_states_accepted():
    assert checks._pair("start", (0, -2)) == (0.0, -2.0)
    v, a = checks._pair("start", (1, 2))
    assert type(v) is float and type(a) is float
    assert checks._pair("start", PathState(0.5, 0.25)) == (0.5, 0.25)
    assert checks._pair("start", SimpleNamespace(v=0.3, a=-0.1)) == (0.3, -0.1)
    assert checks._pair("start", np.array([0.2, 0.1])) == (0.2, 0.1)
    with pytest.raises(ValueError, match="start speed must be >= 0"):
        verify_samples(T4, T4, T4, None, Limits(), start=(-1.0, 0.0))
    with pytest.raises(TypeError, match="end must be a"):
        verify_samples(T4, T4, T4, None, Limits(), end=3.0)


def test_stop_waypoints_are_interior_integers():
    t = np.arange(8.0)
    seg = [0, 0, 0, 1, 1, 2, 2, 2]
    for bad, kind in ((True, "bool True"), (1.0, "float 1.0"), ("1", "str '1'")):
        with pytest.raises(TypeError) as err:
            verify_samples(t, t, t * 0, seg, Limits(), stop_waypoints=[bad])
        assert str(err.value) == f"stop_waypoints must be integers, got {kind}"
    for bad in (0, 3, -1):
        with pytest.raises(SampleError) as err:
            verify_samples(t, t, t * 0, seg, Limits(), stop_waypoints=[bad])
        assert str(err.value) == (
            f"stop waypoint {bad} is not an interior waypoint of the 3 segment(s) (1 to 2)"
        )
    with pytest.raises(SampleError) as err:  # the segment count comes from the names
        verify_samples(t, t, t * 0, [0, 0, 1, 1, 2, 2, 3, 3], Limits(),
                       segment_names=list("ABCD"), stop_waypoints=[4])  # fmt: skip
    assert "of the 4 segment(s) (1 to 3)" in str(err.value)
    x = np.pi / 7 * t
    for ok in (1, 2, np.int64(2)):
        res = verify_samples(t, x, t * 0, seg, Limits(), stop_waypoints=[ok])
        assert res.get("speed at stops").segment == f"segment {int(ok)}"


# --------------------------------------------------------------------------- end windows


def test_end_windows_on_a_regular_step():
    t = 0.125 * np.arange(10)
    assert checks._end_windows(t, 0.125) == ((0, 1, 2), (9, 8, 7))


def test_end_windows_skip_a_short_first_or_last_step():
    t = np.concatenate([[0.0, 1e-4], 0.125 * np.arange(1, 9)])
    assert checks._end_windows(t, 0.125) == ((0, 2, 3), (9, 8, 7))
    t = np.append(0.125 * np.arange(9), 1.0 + 1e-4)
    assert checks._end_windows(t, 0.125) == ((0, 1, 2), (9, 7, 6))


def test_end_windows_at_least_half_the_step_apart_exactly():
    """Neighbours exactly half a step away count (``side`` of the search)."""
    t = 0.125 * np.arange(8)  # step 1.0: half a step is 4 samples
    assert checks._end_windows(t, 1.0) == ((0, 4, 7), (7, 3, 0))
    t = 0.125 * np.arange(12)
    assert checks._end_windows(t, 1.0) == ((0, 4, 8), (11, 7, 3))


def test_end_windows_of_a_record_shorter_than_the_step():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert checks._end_windows(t, 100.0) == ((0, 1, 2), (3, 2, 1))
    t = np.arange(6.0)
    assert checks._end_windows(t, 100.0) == ((0, 1, 2), (5, 4, 3))
    assert checks._end_windows(t, 7.0) == ((0, 4, 5), (5, 1, 0))


# --------------------------------------------------------------------------- the book


def _book(rtol=0.0):
    return checks._Book(np.array([0.0, 1.5, 2.5]), np.array([0, 0, 1]), ["A", "B"], rtol)


def test_book_places_a_sample_by_its_segment_and_time():
    b = _book()
    assert b.place(None) == (None, None)
    assert b.place(0) == ("A", 0.0) and b.place(2) == ("B", 2.5)
    assert b.place(np.int64(1)) == ("A", 1.5) and type(b.place(1)[1]) is float


def test_book_judges_the_peak_with_its_tolerances():
    b = _book(rtol=0.5)
    b.add("peak", [1.0, 3.0, 2.0], 2)  # limit·(1 + rtol) = 3: held, exactly
    b.add("over", [1.0, 3.0, 2.0], 1.9)  # 2.85 + 1e-6
    b.add("noisy", [1.0, 3.0, 2.5], 1.0, noise=[0.0, 2.5, 0.0])  # 0.5 left at sample 1
    b.add("atol", [1.0, 3.0, 2.9], 1.0, atol=[0.0, 2.0, 0.0])  # 2.9 - 0 beats 3.0 - 2.0
    b.add("slack", [1.0, 3.0, 1.2], 1.0, atol=[0.0, 2.0, 0.0])  # 3 - 2 < 1.2: sample 2
    b.add("where", [5.0, 1.0], 10.0, where=[2, 0])
    b.add("negative", [-1.0, -3.0, -2.0], 1.0)  # nothing above zero: 0 at the first
    b.add("scalar", 0.25, 0.5, where=None)
    b.add("scalar there", np.float64(4.0), 1.0, atol=1.0, noise=1.5, where=1)
    assert b.checks == [
        Check("peak", 3.0, 2.0, True, "A", 1.5),
        Check("over", 3.0, 1.9, False, "A", 1.5),
        Check("noisy", 2.5, 1.0, False, "B", 2.5),
        Check("atol", 2.9, 1.0, False, "B", 2.5),
        Check("slack", 1.2, 1.0, True, "B", 2.5),
        Check("where", 5.0, 10.0, True, "B", 2.5),
        Check("negative", 0.0, 1.0, True, "A", 0.0),
        Check("scalar", 0.25, 0.5, True, None, None),
        Check("scalar there", 2.5, 1.0, True, "A", 1.5),
    ]
    assert all(type(c.ok) is bool and type(c.value) is float and type(c.limit) is float
               for c in b.checks)  # fmt: skip


def test_book_default_absolute_tolerance_is_1e_6():
    b = _book()
    b.add("in", [1.0 + 0.9e-6], 1.0, where=[0])
    b.add("out", [1.0 + 1.1e-6], 1.0, where=[0])
    b.add("none", [1.0 + 1e-9], 1.0, atol=0.0, where=[0])
    assert [c.ok for c in b.checks] == [True, False, False]
    assert b.checks[1] == Check("out", 1.0 + 1.1e-6, 1.0, False, "A", 0.0)


# --------------------------------------------------------------------------- verify's own


@pytest.fixture(scope="module")
def short():
    return poses_plan(((0.0, 0.0), (3.0, 0.0)), (0.0, 0.0))


def test_verify_names_what_it_accepts(short):
    accepted = ("verify: trajectory must be a Trajectory, a TrajectorySamples or an (n, 3|4) "
                "numpy array of t, x, y [, theta]; got ")  # fmt: skip
    hint = (" (a file name? read the CSV with comfort_planner.trajectory.csv_io."
            "read_trajectory_csv, or run `comfort-planner verify FILE`)")  # fmt: skip
    for value, tail in (("plan.csv", "str" + hint), (b"plan.csv", "bytes" + hint),
                        (Path("plan.csv"), "PosixPath" + hint), (3, "int"),
                        ([[0.0, 0.0, 0.0]], "list")):  # fmt: skip
        with pytest.raises(TypeError) as err:
            verify(value)
        assert str(err.value) == accepted + tail
    for shape in ((5, 2), (5, 5), (5,), (2, 3, 4)):
        with pytest.raises(TypeError) as err:
            verify(np.zeros(shape))
        assert str(err.value) == (
            "verify: an array must have shape (n, 3) or (n, 4) with columns t, x, y "
            f"[, theta]; got shape {shape}"
        )
    for bad, kind in (("0.1", "str"), (True, "bool"), (None, "NoneType")):
        with pytest.raises(TypeError) as err:
            verify(short, dt=bad)
        assert str(err.value) == f"dt must be a real number of seconds, got {kind}"
    for bad in (0.0, -0.01, math.inf, math.nan):
        with pytest.raises(ValueError) as err:
            verify(short, dt=bad)
        assert str(err.value) == f"dt must be a positive, finite number of seconds, got {bad!r}"
    with pytest.raises(ValueError) as err:
        verify(short, dt=short.duration * 1.01)
    assert str(err.value) == (
        f"dt = {short.duration * 1.01:g} s is longer than the {short.duration:.6g} s "
        "trajectory; sample it more often"
    )
    with pytest.raises(TypeError) as err:
        verify(short, limits={"v_max": 1.0})
    assert str(err.value) == "limits must be a comfort_planner.Limits or None, got dict"
    for bad, kind in (("0.02", "str"), (False, "bool")):
        with pytest.raises(TypeError) as err:
            verify(short, rtol=bad)
        assert str(err.value) == f"rtol must be a real number, got {kind}"


def test_verify_a_step_as_long_as_the_trip_is_four_samples(short):
    res = verify(short, dt=short.duration)  # at most its duration: accepted
    assert res.ok and res.get("speed at start").time == 0.0
    assert res.get("speed at end").time == pytest.approx(short.duration)


class _Unhashable(Trajectory):
    __hash__ = None  # type: ignore[assignment]


def test_verify_an_unhashable_trajectory_is_judged_without_memo(short):
    fields = {f.name: getattr(short, f.name) for f in dataclasses.fields(Trajectory)}
    other = _Unhashable(**fields)
    res = verify(other)
    assert res.ok and [c.name for c in res.checks] == [c.name for c in verify(short).checks]
    assert verify(other) is not res  # computed anew each time


def test_verify_arrays_and_samples_with_their_limits(short):
    smp = short.sample(0.01)
    tight = Limits(v_max=0.1)
    by_samples = verify(smp, limits=tight, rtol=0.0)
    assert not by_samples.ok and by_samples.get("peak speed").limit == 0.1
    assert verify(smp).get("peak speed").limit == Limits().v_max
    # rtol reaches the samples: a peak 1 % over passes at 2 %, fails at 0.5 %
    v = by_samples.get("peak speed").value
    near = Limits(v_max=v / 1.01)
    assert verify(smp, limits=near, rtol=0.02).get("peak speed").ok
    assert not verify(smp, limits=near, rtol=0.005).get("peak speed").ok
    arr3 = np.column_stack([smp.t, smp.x, smp.y])
    arr4 = np.column_stack([smp.t, smp.x, smp.y, smp.theta + 0.5])
    assert verify(arr3, limits=near, rtol=0.02).get("peak speed").ok
    assert not verify(arr3, limits=near, rtol=0.005).get("peak speed").ok
    assert verify(arr3, limits=tight).get("peak speed").limit == 0.1
    assert verify(arr3).get("peak speed").limit == Limits().v_max
    assert "heading vs travel direction" not in [c.name for c in verify(arr3).checks]
    assert verify(arr4[:, :3]).ok  # no theta column: the heading is not judged
    assert not verify(arr4).get("heading vs travel direction").ok  # theta column judged
    assert not verify(smp._replace(theta=smp.theta + 0.5) if hasattr(smp, "_replace") else
                      dataclasses.replace(smp, theta=smp.theta + 0.5)).ok  # fmt: skip
    assert verify(short, limits=tight).get("peak speed").limit == 0.1
    assert verify(short, rtol=0.0).ok


def test_certify_raises_naming_what_failed(short):
    assert certify(short) is verify(short)
    tight = dataclasses.replace(short, limits=Limits(v_max=0.1))
    with pytest.raises(PlanningError) as err:
        certify(tight, 0.01, 0.02)
    res = verify(tight, 0.01, 0.02)
    assert str(err.value) == (
        f"{short.method}: the trajectory fails the independent verification: {res.describe()}"
    )
    assert err.value.status == "limits"
    v = verify(short).get("peak speed").value
    near = dataclasses.replace(short, limits=Limits(v_max=v / 1.01))
    assert certify(near, 0.01, 0.02).ok  # certify's rtol is the one given
    with pytest.raises(PlanningError):
        certify(near, 0.01, 0.005)
    with pytest.raises(PlanningError):
        certify(near, rtol=0.0)
    coarse = certify(short, 0.05)
    assert coarse.get("speed at end").time == pytest.approx(short.duration)


# --------------------------------------------------------------------------- every check
#
# A model of the checks written from their documented rules, one sample at a time, on
# the kinematics and rounding bounds the verification recomputes (``_unresolved``: the
# finite differences and their bounds, not under test here). The model and
# ``verify_samples`` must agree on every check: name, order, value, limit, verdict,
# segment and time. The records sit 10⁶ m from the origin, so the rounding bounds are
# large enough to matter in every value.

LIM = Limits(aw_max=0.35, v_max=1.3, a_max=0.9, jerk_max=0.8, k_factor=1.2,
             v_max_reverse=0.45, a_max_reverse=0.4)  # fmt: skip
FAR = 1.0e6


def _peak(name, values, noise, limit, rtol, place, atol=1e-6, where=None):
    best = None
    for i, (v, e) in enumerate(zip(values, noise, strict=True)):
        if best is None or v - e - atol > best[0]:
            best = (v - e - atol, i)
    i = best[1]
    value = max(float(values[i] - noise[i]), 0.0)
    j = i if where is None else int(where[i])
    return Check(name, value, float(limit), value <= limit * (1 + rtol) + atol, *place(j))


def _model(t, x, y, seg, names, limits, *, theta=None, d=None, rtol=0.02, start=(0.0, 0.0),
           end=(0.0, 0.0), stops=()):  # fmt: skip
    t, x, y, seg = (np.asarray(a) for a in (t, x, y, seg))
    n = t.size
    d = np.ones(n, int) if d is None else np.asarray(d)
    _, kin, err, rx, ry = checks._unresolved(t, x, y, limits, True)

    def place(i):
        return (names[int(seg[i])], float(t[i])) if i is not None else (None, None)

    out = []
    rev = d < 0
    fwd_lim, back = limits, limits.for_direction(-1)
    for label, lim, mask in (("", fwd_lim, ~rev), ("reverse ", back, rev)):
        if label and not rev.any():
            continue
        for fig, arr, e, bound in (("speed", kin.v, err.v, lim.v_max),
                                   ("|a_t|", np.abs(kin.a_t), err.a_t, lim.a_max),
                                   ("|a_n|", np.abs(kin.a_n), err.a_n, lim.a_max)):  # fmt: skip
            out.append(_peak(f"peak {label}{fig}", np.where(mask, arr, 0.0), e, bound, rtol,
                             place))  # fmt: skip
    out.append(_peak("peak tangential jerk", np.abs(kin.jerk_t), err.jerk_t, limits.jerk_max,
                     rtol, place))  # fmt: skip
    out.append(_peak("peak lateral jerk", np.abs(kin.jerk_n), err.jerk_n, limits.jerk_max, rtol,
                     place))  # fmt: skip
    veh = limits.vehicle
    wheel = [max(abs(v + 0.5 * veh.track_m * w), abs(v - 0.5 * veh.track_m * w))
             / veh.wheel_radius_m for v, w in zip(kin.v, kin.omega, strict=True)]  # fmt: skip
    w_err = (err.v + 0.5 * veh.track_m * err.omega) / veh.wheel_radius_m
    out.append(_peak("peak wheel speed", wheel, w_err, veh.wheel_speed_max, rtol, place))
    chord = [math.hypot(rx[i + 1] - rx[i], ry[i + 1] - ry[i]) for i in range(n - 1)]
    first, last = checks._end_windows(t, float(np.median(np.diff(t))))
    for (lv, la), idx, state in ((("speed at start", "|a_t| at start"), first, start),
                                 (("speed at end", "|a_t| at end"), last, end)):  # fmt: skip
        if state is None:
            continue
        i0, i1, i2 = idx
        lo1, hi1 = sorted((i0, i1))
        lo2, hi2 = sorted((i1, i2))
        d1, e1 = sum(chord[lo1:hi1]), float(np.sum(err.chord[lo1:hi1]))
        d2, e2 = sum(chord[lo2:hi2]), float(np.sum(err.chord[lo2:hi2]))
        h1, h2, w = abs(t[i1] - t[i0]), abs(t[i2] - t[i1]), abs(t[i2] - t[i0])
        sign = 1.0 if i1 > i0 else -1.0
        v_tol = 1e-3 + limits.jerk_max * h1**2 / 6.0
        dev = abs(d1 / h1 - (state[0] + sign * state[1] * h1 / 2.0))
        out.append(_peak(lv, [dev], [e1 / h1], v_tol, rtol, place, 0.0, [i0]))
        acc = sign * 2.0 * (d2 / h2 - d1 / h1) / w
        a_tol = 2e-2 + limits.jerk_max * (h1 + w) / 3.0
        out.append(_peak(la, [abs(acc - state[1])], [2.0 * (e2 / h2 + e1 / h1) / w], a_tol,
                         rtol, place, 0.0, [i0]))  # fmt: skip
    if theta is not None:
        th = np.unwrap(theta)
        against, offset, where, noise = [], [], [], []
        for i in range(n - 1):
            h = t[i + 1] - t[i]
            if not (chord[i] > 1e3 * err.chord[i] and chord[i] > 1e-3 * h) or d[i] != d[i + 1]:
                continue
            mid = 0.5 * (th[i] + th[i + 1])
            along = d[i] * (
                (rx[i + 1] - rx[i]) * math.cos(mid) + (ry[i + 1] - ry[i]) * math.sin(mid)
            )
            against.append(max(-along, 0.0) / h)
            noise.append(err.chord[i] / h)
            off = 0.0
            if along > 0.0:
                c = math.atan2(d[i] * (ry[i + 1] - ry[i]), d[i] * (rx[i + 1] - rx[i]))
                c = (c - th[i] + math.pi) % (2 * math.pi) - math.pi
                turn = th[i + 1] - th[i]
                off = max(min(turn, 0.0) - c, c - max(turn, 0.0), 0.0)
            offset.append(off)
            where.append(i)
        if not where:
            against, offset, where, noise = [0.0], [0.0], [0], [0.0]
        out.append(_peak(checks.MOTION_AGAINST, against, noise, 0.0, rtol, place, 1e-3, where))
        out.append(_peak(checks.HEADING, offset, [0.0] * len(where), checks.HEADING_TOL, rtol,
                         place, 0.0, where))  # fmt: skip
    sq = kin.a_t**2 + kin.a_n**2
    for s in sorted(set(seg.tolist())):
        own = [i for i in range(n) if seg[i] == s]
        f, g = own[0], own[-1]
        e_in = sum(0.5 * (sq[i] + sq[i + 1]) * (t[i + 1] - t[i]) for i in range(f, g))
        sides = (
            [(min(sq[f - 1], sq[f]) * (t[f] - t[f - 1]), t[f] - t[f - 1])] if f > 0 else []
        ) + ([(min(sq[g], sq[g + 1]) * (t[g + 1] - t[g]), t[g + 1] - t[g])] if g < n - 1 else [])
        means = []
        for take in range(1 << len(sides)):
            e, dur = e_in, t[g] - t[f]
            for b, (es, ds) in enumerate(sides):
                if take >> b & 1:
                    e, dur = e + es, dur + ds
            if dur > 0:
                means.append(e / dur)
        value = limits.k_factor * math.sqrt(max(min(means), 0.0)) if means else 0.0
        out.append(Check(f"a_w {names[s]}", value, limits.aw_max,
                         value <= limits.aw_max * (1 + rtol) + 1e-6, names[s]))  # fmt: skip
    cross = [i for i in range(n - 1) if seg[i + 1] != seg[i]]
    at_stop = [i for i in cross if int(seg[i + 1]) in stops]
    if at_stop:
        h_max = max(t[i + 1] - t[i] for i in at_stop)
        tol = 1e-3 + limits.jerk_max * h_max**2 / 6.0
        out.append(_peak("speed at stops", [chord[i] / (t[i + 1] - t[i]) for i in at_stop],
                         [err.chord[i] / (t[i + 1] - t[i]) for i in at_stop], tol, rtol, place,
                         0.0, [i + 1 for i in at_stop]))  # fmt: skip
    moving = [i for i in cross if i not in at_stop]
    if moving:
        v_min, i = min(((chord[i] + err.chord[i]) / (t[i + 1] - t[i]), i) for i in moving)
        out.append(Check(checks.MIN_INTERIOR_SPEED, v_min, 1e-3, v_min >= 1e-3, *place(i + 1)))
    return out


def _agree(res, expected):
    assert [c.name for c in res.checks] == [c.name for c in expected]
    for got, want in zip(res.checks, expected, strict=True):
        assert (got.name, got.limit, got.ok, got.segment, got.time) == (
            want.name, want.limit, bool(want.ok), want.segment, want.time), got  # fmt: skip
        assert got.value == pytest.approx(want.value, rel=1e-12, abs=1e-13), got
        assert type(got.ok) is bool


def _profile(t, length, duration):
    return length * (t / duration - np.sin(2 * np.pi * t / duration) / (2 * np.pi))


def test_every_check_of_a_straight_run_in_two_segments():
    t = np.arange(0.0, 10.0 + 1e-9, 0.125)
    s = _profile(t, 6.0, 10.0)
    seg = (s > 1.5).astype(int)
    x, y = FAR + 0.6 * s, FAR - 0.8 * s  # heading atan2(-0.8, 0.6)
    th = np.full_like(t, math.atan2(-0.8, 0.6))
    names = ["AB", "BC"]
    res = verify_samples(t, x, y, seg, LIM, theta=th, segment_names=names)
    _agree(res, _model(t, x, y, seg, names, LIM, theta=th))
    assert res.get("peak speed").value == pytest.approx(1.2, rel=1e-3)  # 2A/T at T/2
    assert (res.get("peak speed").segment, res.get("peak speed").time) == ("BC", 5.0)
    assert res.get("peak |a_t|").time in (2.5, 7.5) and res.get("peak |a_t|").limit == 0.9
    assert res.ok


def test_every_check_of_a_circle_each_way_with_a_free_end():
    t = np.arange(0.0, 8.0 + 1e-9, 0.1)
    s = _profile(t, 5.0, 8.0)
    for turn in (1.0, -1.0):
        r = 2.0
        x = FAR + r * np.sin(s / r)
        y = FAR + turn * r * (1 - np.cos(s / r))
        th = turn * s / r
        seg = np.minimum((s / 5.0 * 3).astype(int), 2)
        names = ["A", "B", "C"]
        half = t <= 4.0
        for rtol in (0.0, 0.3):
            res = verify_samples(t[half], x[half], y[half], seg[half], LIM, theta=th[half],
                                 segment_names=names[:2] if seg[half][-1] == 1 else names,
                                 rtol=rtol, end=None)  # fmt: skip
            want = _model(t[half], x[half], y[half], seg[half],
                          names[:2] if seg[half][-1] == 1 else names, LIM, theta=th[half],
                          rtol=rtol, end=None)  # fmt: skip
            _agree(res, want)
        wheel = res.get("peak wheel speed")
        v = res.get("peak speed").value
        assert wheel.value == pytest.approx(v * (1 + 0.307 / r) / 0.175, rel=1e-3)


def test_every_check_of_a_run_that_reverses():
    """Forward 2.7 m along a gentle curve to a cusp, then 2 m back: the reverse samples
    against the reverse limits, the heading with its sign."""
    t = np.arange(0.0, 12.0 + 1e-9, 0.125)
    fwd = t <= 6.0
    s = np.where(fwd, _profile(t, 2.7, 6.0), 2.7 - _profile(t - 6.0, 2.0, 6.0))
    x, y = FAR + s, FAR + 0.02 * s**2  # a gentle curve: lateral acceleration both ways
    d = np.where(fwd, 1, -1)
    d[t == 6.0] = 1
    th = np.arctan(0.04 * s)
    seg = np.where(fwd, 0, 1)
    names = ["out", "back"]
    lim = dataclasses.replace(LIM, v_max_reverse=0.3, a_max_reverse=0.2)
    res = verify_samples(t, x, y, seg, lim, theta=th, direction=d, segment_names=names,
                         stop_waypoints=[1])  # fmt: skip
    _agree(res, _model(t, x, y, seg, names, lim, theta=th, d=d, stops={1}))
    rv = res.get("peak reverse speed")
    assert rv.limit == 0.3 and rv.segment == "back" and rv.time == 9.0
    assert rv.value == pytest.approx(2 * 2.0 / 6.0, rel=1e-2) and not rv.ok  # 0.667 > 0.3
    assert res.get("peak speed").value == pytest.approx(0.9, rel=1e-2)  # forward samples only
    assert res.get("peak reverse |a_t|").limit == 0.2
    assert res.get("peak reverse |a_n|").limit == 0.2
    assert res.get("heading vs travel direction").ok
    assert res.get("motion against the declared direction").ok
    # direction values: anything below 0 is reverse, 0 and above forward
    for scale in (0.5, 7.0):
        again = verify_samples(t, x, y, seg, lim, theta=th, direction=np.where(d < 0, -scale,
                               0.0 if scale < 1 else scale), segment_names=names,
                               stop_waypoints=[1])  # fmt: skip
        assert again.checks == res.checks
    # declared forward all the way: the way back moves against the heading
    wrong = verify_samples(t, x, y, seg, lim, theta=th, segment_names=names, stop_waypoints=[1])
    _agree(wrong, _model(t, x, y, seg, names, lim, theta=th, stops={1}))
    m = wrong.get("motion against the declared direction")
    assert not m.ok and m.segment == "back" and m.value == pytest.approx(0.667, rel=1e-2)
    assert "peak reverse speed" not in [c.name for c in wrong.checks]
    # the chair turned round for the way back (θ = π), declared reverse: against
    turned = np.where(fwd, th, th + math.pi)
    bad = verify_samples(t, x, y, seg, lim, theta=turned, direction=d, segment_names=names,
                         stop_waypoints=[1])  # fmt: skip
    _agree(bad, _model(t, x, y, seg, names, lim, theta=turned, d=d, stops={1}))
    assert not bad.get("motion against the declared direction").ok


def test_every_check_with_a_heading_off_and_states_off_rest():
    t = np.arange(0.0, 6.0 + 1e-9, 0.1)
    v0, a0 = 0.4, 0.1
    s = v0 * t + 0.5 * a0 * t**2 - 0.005 * t**3
    x, y = FAR + s, FAR + 0.05 * s**2 / 6
    th = np.arctan2(0.1 * s / 6, 1.0) + 0.02 * np.sin(3 * t)
    seg = np.minimum((t / 2).astype(int), 2)
    names = ["A", "B", "C"]
    vT = v0 + a0 * 6 - 0.015 * 36
    aT = a0 - 0.03 * 6
    for start, end in (((v0, a0), (vT, aT)), ((0.0, 0.0), (0.0, 0.0)), ((v0, 0.0), None),
                       ((0.35, a0), (vT, 0.0))):  # fmt: skip
        res = verify_samples(t, x, y, seg, LIM, theta=th, segment_names=names, start=start,
                             end=end, stop_waypoints=[2])  # fmt: skip
        _agree(res, _model(t, x, y, seg, names, LIM, theta=th, start=start, end=end, stops={2}))
    good = verify_samples(t, x, y, seg, LIM, segment_names=names, start=(v0, a0), end=(vT, aT))
    assert good.get("speed at start").ok and good.get("|a_t| at end").ok
    assert not res.get("heading vs travel direction").ok


def test_rest_check_limits_are_the_offsets_of_their_windows():
    t = np.arange(0.0, 5.0 + 1e-9, 0.25)
    s = _profile(t, 2.0, 5.0)
    res = verify_samples(t, FAR + s, FAR + 0 * s, None, LIM)
    h, w = 0.25, 0.5
    for name in ("speed at start", "speed at end"):
        assert res.get(name).limit == pytest.approx(1e-3 + 0.8 * h**2 / 6.0, rel=1e-15)
    for name in ("|a_t| at start", "|a_t| at end"):
        assert res.get(name).limit == pytest.approx(2e-2 + 0.8 * (h + w) / 3.0, rel=1e-15)
    assert res.get("speed at start").time == 0.0 and res.get("speed at end").time == 5.0
    assert [c.name for c in res.checks][-1] == "a_w segment 0"  # one segment: no interior


def test_the_last_sample_alone_in_its_segment():
    t = np.arange(0.0, 4.0 + 1e-9, 0.5)
    s = _profile(t, 1.0, 4.0)
    seg = np.zeros(t.size, int)
    seg[-1] = 1
    res = verify_samples(t, FAR + s, FAR + 0 * s, seg, LIM)
    _agree(res, _model(t, FAR + s, FAR + 0 * s, seg, ["segment 0", "segment 1"], LIM))
    assert res.get("a_w segment 1").segment == "segment 1"
    with pytest.raises(SampleError) as err:
        verify_samples(t, FAR + s, FAR + 0 * s, seg + 1, LIM, segment_names=["A", "B"])
    assert "only 2 segment_names were given" in str(err.value)


def test_jerk_is_checked_unless_asked_not_to():
    t = np.arange(0.0, 4.0 + 1e-9, 0.5)
    s = _profile(t, 1.0, 4.0)
    names = [c.name for c in verify_samples(t, s + 0.1, 0 * s, None, LIM).checks]
    assert checks.PEAK_TANGENTIAL_JERK in names and "peak lateral jerk" in names
    off = [c.name for c in verify_samples(t, s + 0.1, 0 * s, None, LIM, check_jerk=False).checks]
    assert off == [n for n in names if "jerk" not in n]


def test_a_chair_at_rest_has_no_chord_to_judge():
    t = np.arange(0.0, 3.0 + 1e-9, 0.25)
    x = np.full_like(t, FAR + 0.1)
    res = verify_samples(t, x, x, None, LIM, theta=np.full_like(t, 2.0))
    assert res.get(checks.MOTION_AGAINST) == Check(checks.MOTION_AGAINST, 0.0, 0.0, True,
                                                   "segment 0", 0.0)  # fmt: skip
    assert res.get(checks.HEADING) == Check(checks.HEADING, 0.0, checks.HEADING_TOL, True,
                                            "segment 0", 0.0)  # fmt: skip
    assert res.ok


def test_verify_of_samples_keeps_their_segments(short):
    smp = short.sample(0.01)
    two = dataclasses.replace(smp, segment=(smp.t > 0.5 * smp.t[-1]).astype(smp.segment.dtype))
    names = [c.name for c in verify(two).checks]
    assert "a_w segment 0" in names and "a_w segment 1" in names
    assert "min speed at interior waypoints" in names


# --------------------------------------------------------------------------- chords


def test_direction_checks_chord_by_chord_exactly():
    t = np.arange(5.0)
    # forward along a heading of π/3, then a chord backwards, then one 0.05 rad to the left
    u = np.array([math.cos(math.pi / 3), math.sin(math.pi / 3)])
    p = np.array([[0.0, 0.0], 1.0 * u, 2.0 * u, 1.5 * u, [0.0, 0.0]])
    p[4] = p[3] + 0.5 * np.array([math.cos(math.pi / 3 + 0.05), math.sin(math.pi / 3 + 0.05)])
    th = np.full(5, math.pi / 3)
    against, offset = checks.direction_checks(t, p[:, 0], p[:, 1], th)
    assert against.tolist() == pytest.approx([0.0, 0.0, 0.5, 0.5 * (1 - math.cos(0.05)) * 0,
                                              0.0], abs=1e-12)  # fmt: skip
    assert offset.tolist() == pytest.approx([0.0, 0.0, 0.0, 0.05, 0.0], abs=1e-12)
    assert against.dtype == np.float64 and offset.dtype == np.float64
    # the heading turning through the chord's direction covers it; turning short does not
    turn = np.array([0.0, 0.0, 0.0, 0.04, 0.04]) + math.pi / 3
    _, off = checks.direction_checks(t, p[:, 0], p[:, 1], turn)
    assert off[3] == pytest.approx(0.01, abs=1e-12)
    late = np.array([0.0, 0.0, 0.0, 0.0, -0.05]) + math.pi / 3 + 0.1
    _, off = checks.direction_checks(t, p[:, 0], p[:, 1], late)
    assert off[3] == pytest.approx(0.0, abs=1e-12)  # heading 0.1 → 0.05 passes 0.05
    assert off[0] == pytest.approx(0.1, abs=1e-12)  # the heading 0.1 ahead of the chord


def test_direction_checks_a_change_of_direction_is_not_judged():
    t = np.arange(4.0)
    x = np.array([0.0, 1.0, 0.5, 0.0])
    against, offset = checks.direction_checks(t, x, 0 * x, 0 * x, direction=[1, 1, -1, -1])
    assert against.tolist() == [0.0] * 4 and offset.tolist() == [0.0] * 4
    against, _ = checks.direction_checks(t, x, 0 * x, 0 * x)  # all forward: chord 1 is back
    assert against.tolist() == [0.0, 0.5, 0.5, 0.0]
    against, _ = checks.direction_checks(t, x, 0 * x, 0 * x, direction=[-1, -1, 1, 1])
    assert against.tolist() == [1.0, 0.0, 0.5, 0.0]


def test_a_chair_sliding_sideways_fails_the_heading():
    """A chord exactly across the heading (no component along it) is neither forward nor
    against: it used to pass both checks; a differential-drive chair cannot slide."""
    t = np.arange(4.0)
    against, offset = checks.direction_checks(t, 0 * t, 0.5 * t, 0 * t)
    assert against.tolist() == [0.0] * 4
    assert offset.tolist() == pytest.approx([math.pi / 2] * 3 + [0.0])
    tt = np.arange(0.0, 10.0 + 1e-9, 0.1)
    s = _profile(tt, 3.0, 10.0)
    res = verify_samples(tt, 0 * s + 0.1, s + 0.1, None, Limits(), theta=0 * s)
    assert not res.get(checks.HEADING).ok and not res.ok


def _record():
    out = []
    return out, lambda name, values, limit, **kw: out.append(
        (name, np.asarray(values, float).tolist(), limit, kw.get("atol", 1e-6),
         np.asarray(kw.get("where")).tolist() if kw.get("where") is not None else None,
         np.asarray(kw.get("noise", 0.0)).tolist()))  # fmt: skip


def test_heading_check_judges_only_resolved_moving_chords():
    """A chord is judged when it is more than 1000 times its rounding bound and moves
    faster than 1 mm/s (strictly); the speed against the declared direction has 1 mm/s
    of slack, the heading none."""
    e = 2.0**-16
    # chords backwards (x decreasing): 1000 e against a rounding bound e (not resolved),
    # 1000.5 e (resolved), 2^-10 m in 0.9765625 s = exactly 1 mm/s (not moving), 2 mm
    # in 1 s (moving)
    t = np.array([0.0, 1.0, 2.0, 2.9765625, 3.9765625])
    x = np.array([0.0, -1000.0 * e, -2000.5 * e, -2000.5 * e - 2.0**-10, 0.0])
    x[4] = x[3] - 2e-3
    steps = -np.diff(x)
    assert steps[0] == 1e3 * e and steps[2] == checks._V_EPS * (t[3] - t[2])  # the edges
    err = SimpleNamespace(chord=np.array([e, e, 0.0, 0.0]))
    checks_, add = _record()
    checks._heading_check(add, t, x, 0 * x, 0 * x, np.ones(5, int), err)
    (name, values, limit, atol, where, noise), heading = checks_
    assert (name, limit, atol, where) == (checks.MOTION_AGAINST, 0.0, 1e-3, [1, 3])
    assert values == pytest.approx([steps[1], steps[3] / 1.0], rel=1e-12)
    assert noise == [e, 0.0]
    assert heading[0] == checks.HEADING and heading[2:5] == (checks.HEADING_TOL, 0.0, [1, 3])


def test_heading_check_slack_is_1_mm_s_against_and_none_on_the_heading():
    t = np.arange(4.0)
    err = SimpleNamespace(chord=np.zeros(3))
    book = checks._Book(t, np.zeros(4, int), ["A"], 0.0)
    # 1 m/s sideways and 0.9 mm/s backwards: within the slack
    x, y = np.array([0.0, 1.0, 1.0 - 0.9e-3, 2.0]), np.array([0.0, 0.0, 1.0, 1.0])
    checks._heading_check(book.add, t, x, y, 0 * x, np.ones(4, int), err)
    assert book.checks[0] == Check(checks.MOTION_AGAINST, pytest.approx(0.9e-3), 0.0, True,
                                   "A", 1.0)  # fmt: skip
    book = checks._Book(t, np.zeros(4, int), ["A"], 0.0)
    x = np.array([0.0, 1.0, 1.0 - 1.2e-3, 2.0])
    checks._heading_check(book.add, t, x, y, 0 * x, np.ones(4, int), err)
    assert not book.checks[0].ok
    book = checks._Book(t, np.zeros(4, int), ["A"], 0.0)
    x = np.array([0.0, 1.0, 2.0, 3.0])
    th = np.full(4, -(checks.HEADING_TOL + 5e-7))  # 0.5 µrad beyond the tolerance
    checks._heading_check(book.add, t, x, 0 * x, th, np.ones(4, int), err)
    assert book.checks[1].name == checks.HEADING and not book.checks[1].ok
    assert book.checks[1].value == pytest.approx(checks.HEADING_TOL + 5e-7, rel=1e-9)


def test_boundary_checks_have_no_absolute_slack():
    """The rest offsets are the whole tolerance: 0.5 µm/s beyond the speed's, 0.5 µm/s²
    beyond the acceleration's is a failure."""
    t = np.arange(4.0)
    jerk = 6e-3
    v_tol = 1e-3 + jerk / 6.0
    a_tol = 2e-2 + jerk * (1.0 + 2.0) / 3.0
    err = SimpleNamespace(chord=np.zeros(3))
    d1 = v_tol + 5e-7
    x = np.array([0.0, d1, d1 + d1 + 2 * (a_tol + 5e-7) / 2 * 2 / 2 * 1, 0.0])
    x[2] = d1 + (d1 + (a_tol + 5e-7))  # acc = 2 (d2 - d1) / 2 = a_tol + 0.5e-6
    x[3] = x[2] + 1.0
    book = checks._Book(t, np.array([0, 0, 1, 1]), ["A", "B"], 0.0)
    checks._boundary_checks(book, "v0", "a0", (0, 1, 2), (0.0, 0.0), x, 0 * x, err, jerk)
    v, a = book.checks
    assert v == Check("v0", pytest.approx(d1, rel=1e-12), pytest.approx(v_tol), False, "A", 0.0)
    assert a.name == "a0" and a.value == pytest.approx(a_tol + 5e-7, rel=1e-9) and not a.ok
    assert a.limit == pytest.approx(a_tol, rel=1e-15) and (a.segment, a.time) == ("A", 0.0)
    # backwards from the end: the last sample's segment and time, the sign of a reversed
    book = checks._Book(t, np.array([0, 0, 1, 1]), ["A", "B"], 0.0)
    xr = x[3] - x[::-1]
    checks._boundary_checks(book, "v1", "a1", (3, 2, 1), (0.0, 0.0), xr, 0 * xr, err, jerk)
    assert [(c.name, c.ok, c.segment, c.time) for c in book.checks] == [
        ("v1", False, "B", 3.0), ("a1", False, "B", 3.0)]  # fmt: skip
    assert book.checks[0].value == pytest.approx(d1, rel=1e-9)


def _interior(t, seg, x, stops, err=None, jerk=1.0):
    book = checks._Book(np.asarray(t, float), np.asarray(seg), ["A", "B", "C", "D"], 0.0)
    err = SimpleNamespace(chord=np.zeros(len(t) - 1)) if err is None else err
    checks._interior_checks(book, np.asarray(x, float), 0 * np.asarray(x, float), err, stops,
                            jerk)  # fmt: skip
    return book.checks


def test_interior_speed_is_the_slowest_crossing_at_least_1_mm_s():
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    x = [0.0, 1.0, 1.5, 1.5 + 1e-3, 3.0]
    assert _interior(t, [0, 0, 1, 2, 2], x, set()) == [
        Check(checks.MIN_INTERIOR_SPEED, pytest.approx(1e-3, rel=1e-9), 1e-3,
              bool(x[3] - x[2] >= 1e-3), "C", 3.0)]  # fmt: skip
    exact = _interior([0.0, 1.0, 2.0, 3.0], [0, 0, 1, 1], [-0.5, 0.0, 1e-3, 1.0], set())
    assert exact == [Check(checks.MIN_INTERIOR_SPEED, 1e-3, 1e-3, True, "B", 2.0)]
    slower = _interior([0.0, 1.0, 2.0, 3.0], [0, 0, 1, 1], [0.0, 0.5, 0.5 + 0.9e-3, 1.0], set())
    assert not slower[0].ok


def test_stop_speeds_judged_at_the_stop_waypoints_only():
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    x = [0.0, 1.0, 1.0 + 1.5e-3, 3.0, 3.0 + 2e-3]
    jerk = 6e-3
    tol = 1e-3 + jerk / 6.0  # 2 mm/s over a 1 s step
    got = _interior(t, [0, 0, 1, 2, 3], x, {1}, jerk=jerk)
    assert got[0] == Check("speed at stops", pytest.approx(1.5e-3, rel=1e-9), pytest.approx(tol),
                           True, "B", 2.0)  # fmt: skip
    assert got[1] == Check(checks.MIN_INTERIOR_SPEED, pytest.approx(2e-3, rel=1e-9), 1e-3,
                           True, "D", 4.0)  # fmt: skip
    # a stop waypoint at the last sample's segment; 0.5 µm/s above the offset fails
    x2 = [0.0, 1.0, 2.0, 3.0, 3.0 + tol + 5e-7]
    got = _interior(t, [0, 0, 1, 2, 3], x2, {3}, jerk=jerk)
    assert (
        got[0].name == "speed at stops"
        and not got[0].ok
        and (got[0].segment, got[0].time) == ("D", 4.0)
    )
    assert got[1].name == checks.MIN_INTERIOR_SPEED and got[1].time == 2.0  # B, then C: 1 m/s
    both = _interior(t, [0, 0, 1, 2, 3], [0.0, 1.0, 1.0 + 1e-4, 3.0, 3.0 + 2e-4], {1, 3},
                     jerk=jerk)  # fmt: skip
    assert both[0].value == pytest.approx(2e-4, rel=1e-9) and both[0].time == 4.0
    assert both[1] == Check(checks.MIN_INTERIOR_SPEED, pytest.approx(1.9999), 1e-3, True, "C",
                            3.0)  # fmt: skip


def test_segment_aw_of_hand_built_pieces_with_uneven_steps():
    t = np.array([0.0, 1.0, 3.0, 4.0, 8.0])
    seg = np.array([0, 1, 1, 1, 2])
    sq = np.array([9.0, 1.0, 1.0, 4.0, 16.0])
    h = np.diff(t)
    piece = 0.5 * (sq[1:] + sq[:-1]) * h  # 5, 2, 2.5, 40
    low = np.minimum(sq[1:], sq[:-1]) * h  # 1, 2, 1, 16
    got = dict(checks._segment_aw(t, seg, piece, low, 2.0))
    # segment 0 (one sample): only its boundary piece (low 1 over 1 s): 2·√1
    assert got[0] == pytest.approx(2.0)
    # segment 1: own pieces 2 + 2.5 over 3 s = 1.5; with the piece before (low 1, 1 s):
    # 5.5 / 4; with the one after (16, 4 s): 20.5 / 7; both: 21.5 / 8 -> 1.375
    assert got[1] == pytest.approx(2.0 * math.sqrt(5.5 / 4))
    # segment 2 (the last sample alone): the piece before it only: 16 / 4
    assert got[2] == pytest.approx(2.0 * math.sqrt(4.0))
    nan = piece.copy()
    nan[1] = math.nan
    bad = dict(checks._segment_aw(t, seg, nan, low, 2.0))
    assert math.isnan(bad[1]) and bad[0] == pytest.approx(2.0) and bad[2] == pytest.approx(4.0)


def test_segment_labels_at_the_edges_of_the_names():
    assert checks._segment_labels([0, 1, 1, 1], 4, ["A", "B"]).tolist() == [0, 1, 1, 1]
    assert checks._segment_labels([0, 0, 0, 1], 4, ["A", "B"]).tolist() == [0, 0, 0, 1]
    with pytest.raises(SampleError) as err:
        checks._segment_labels([1, 2, 3, 4], 4, list("ABCDEF"))
    assert str(err.value) == (
        "the samples run from segment 1 to 4, but 6 segment_names were given (0 to 5)"
    )
    with pytest.raises(SampleError) as err:
        checks._segment_labels([0, 0, 0, 0], 4, [])
    assert str(err.value) == (
        "segment[0] = 0 is not a segment: only 0 segment_names were given (labels 0 to -1)"
    )


def test_direction_all_forward_given_is_the_default():
    t = np.arange(0.0, 6.0 + 1e-9, 0.125)
    s = np.where(t <= 3.0, _profile(t, 1.5, 3.0), 1.5 - _profile(t - 3.0, 1.0, 3.0))
    x, y = FAR + s, FAR + 0 * s
    plain = verify_samples(t, x, y, None, LIM, theta=0 * t)
    given = verify_samples(t, x, y, None, LIM, theta=0 * t, direction=np.ones(t.size))
    assert given.checks == plain.checks
    assert not plain.get(checks.MOTION_AGAINST).ok


def test_direction_checks_work_in_double_precision_whatever_theta_is():
    t = np.arange(6.0)
    x, y = np.cos(0.3 * t) * 3.0, np.sin(0.3 * t) * 3.0
    th32 = (0.3 * t + 1.5 * math.pi + 0.15).astype(np.float32)  # turned back: against
    a32, o32 = checks.direction_checks(t, x, y, th32)
    a64, o64 = checks.direction_checks(t, x, y, th32.astype(np.float64))
    assert a32.tolist() == a64.tolist() and o32.tolist() == o64.tolist()
    assert a64.dtype == np.float64 and o64.dtype == np.float64 and a64[:-1].min() > 0.5
    ints = checks.direction_checks(t, t, 0 * t, [0, 0, 0, 0, 0, 0])
    assert ints[1].tolist() == [0.0] * 6 and ints[0].dtype == np.float64
