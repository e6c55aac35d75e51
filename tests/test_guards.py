"""Tests that catch a broken guard (issue 23 item 4).

Each test here fails when one of the hand mutations that used to survive is applied:
CasADi's own certification disabled, the sizing coordinate limit ×10, the tracker
verdict's error bound ×10 and its a_w tolerance ×10 (the verdict is called on a
synthetic run, at the documented defaults, so the thresholds are all that is tested).
The others live with their subject: the campaign resume's skip
(``test_campaign_resilience.py``), the rest-at-start tolerance ×10 and the per-segment
window off by one (``test_verify_honest.py``), the EKF gate ×10 (``test_smc_ekf.py``).
"""

from __future__ import annotations

import math
import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from comfort_planner.errors import PlanningError, SizeError
from comfort_planner.io import sizing
from comfort_planner.limits import Limits
from comfort_planner.paths.smooth import smooth_path_from_poses
from comfort_planner.timing.casadi import CasadiTiming
from comfort_planner.verification import checks
from smc.verdict import TrackThresholds, judge_run

# --------------------------------------------------------------------------- CasADi


@pytest.fixture(scope="module")
def short_path():
    return smooth_path_from_poses([[0.0, 0.0], [3.0, 0.0]], [0.0, 0.0])


def _failing(monkeypatch):
    """The independent verification answers "peak speed exceeded" for any trajectory."""
    bad = checks.Verification((checks.Check("peak speed", 9.0, 1.5, False, "AB", 1.0),))
    monkeypatch.setattr(checks, "_verify", lambda *a, **k: bad)
    checks._VERDICTS.clear()


def test_casadi_certifies_its_own_result(short_path, monkeypatch):
    """``CasadiTiming.parameterize`` itself (not only time_parameterize) refuses a
    trajectory the independent verification fails: ``if certify:`` → ``if False:`` in
    timing/casadi.py makes this test fail."""
    _failing(monkeypatch)
    with pytest.raises(PlanningError) as err:
        CasadiTiming().parameterize(short_path, Limits())
    assert err.value.status == "limits" and "peak speed 9 > 1.5" in str(err.value)
    flagged = CasadiTiming(certify=False).parameterize(short_path, Limits())
    assert flagged.info["verified"] is False
    monkeypatch.undo()
    checks._VERDICTS.clear()
    good = CasadiTiming().parameterize(short_path, Limits())
    assert good.info["verified"] is True


def test_time_parameterize_certify_false_is_honoured_by_casadi(short_path, monkeypatch):
    """``certify=False`` used to raise with the default CasADi method (its own
    certification ran anyway): now flagged, not refused."""
    from comfort_planner import time_parameterize

    _failing(monkeypatch)
    with pytest.raises(PlanningError):
        time_parameterize(short_path, Limits())
    traj = time_parameterize(short_path, Limits(), certify=False)
    assert traj.info["certified"] is False and traj.info["verified"] is False
    method = CasadiTiming()
    time_parameterize(short_path, Limits(), method, certify=False)
    assert method.certify is True  # the caller's object is left as it was


# --------------------------------------------------------------------------- sizing


def test_the_coordinate_limit_is_2_to_the_23_metres_exactly():
    """×10 (or ÷10) on MAX_ABS_COORDINATE_M makes this fail: the bound is where the float
    spacing passes 1e-9 m."""
    edge = 2.0**23
    assert sizing.MAX_ABS_COORDINATE_M == edge
    sizing.check_coordinates([edge, -edge, 0.0])  # inclusive
    assert np.spacing(np.nextafter(edge, 0.0)) < sizing.COORDINATE_RESOLUTION_M
    assert np.spacing(edge) > sizing.COORDINATE_RESOLUTION_M
    for beyond in (np.nextafter(edge, math.inf), 1.5 * edge, -3.0 * edge, 1e300):
        with pytest.raises(SizeError, match="too large"):
            sizing.check_coordinates([0.0, beyond])
    with pytest.raises(SizeError, match=r"^coordinate is not a number \(NaN\)"):
        sizing.check_coordinates([0.0, math.nan])  # not "inf m is too large"


def test_plan_refuses_a_route_beyond_the_coordinate_limit(tmp_path, capsys):
    from comfort_planner.cli.plan import main

    for offset, code in ((8.0e6, 0), (1.2 * 2.0**23, 2)):
        f = tmp_path / "far.csv"
        f.write_text(f"name,x,y,theta\nA,{offset!r},0,0\nB,{offset + 3.0!r},0,0\n")
        assert main([str(f)]) == code
        err = capsys.readouterr().err
        assert (code == 0) == (err == ""), err


def test_the_coordinate_message_names_the_figure_and_the_resolution():
    tail = "(coarser than 1e-09 m); shift the coordinates to a local origin"
    with pytest.raises(SizeError) as err:
        sizing.check_coordinates([1.0, -1e8])
    assert str(err.value) == (
        f"coordinate 1e+08 m is too large: beyond ±8388608 m a float resolves only 1.5e-08 m {tail}"
    )
    with pytest.raises(SizeError) as err:  # no finite figure: infinity, at the coarsest spacing
        sizing.check_coordinates([math.inf, -math.inf], "waypoint B x")
    assert str(err.value) == (
        f"waypoint B x inf m is too large: beyond ±8388608 m a float resolves only 1.5e+284 m "
        f"{tail}"
    )
    with warnings.catch_warnings():  # only NaN: refused, without numpy's All-NaN warning
        warnings.simplefilter("error")
        with pytest.raises(SizeError, match="not a number"):
            sizing.check_coordinates(np.full(3, math.nan))


def test_integer_coordinates_are_measured_as_floats():
    """|int64 min| overflows to itself (negative) in integers, and a Python int beyond
    int64 makes an object array: both are compared as floats."""
    sizing.check_coordinates(np.array([2**23, -(2**23)], dtype=np.int64))
    with pytest.raises(SizeError, match=r"^coordinate 9\.22337e\+18 m is too large"):
        sizing.check_coordinates(np.array([0, -(2**63)], dtype=np.int64))
    with pytest.raises(SizeError, match=r"^coordinate 1\.18059e\+21 m is too large"):
        sizing.check_coordinates([0, 2**70])


# --------------------------------------------------------------------------- verdict


def _run(error_after_settling: float, tracked_aw: float) -> SimpleNamespace:
    """A tracked run (what :func:`smc.verdict.judge_run` reads): settles at 2 s, then its
    largest |ye| is ``error_after_settling`` m; one segment after settling, of tracked
    a_w ``tracked_aw``; the true pose on the reference (the footprint check holds)."""
    t = np.arange(0.0, 20.0, 0.05)
    xe = np.where(t < 2.0, 0.3 * (1 - t / 2.0), 0.0)
    ye = np.where(t < 2.0, 0.3 * (1 - t / 2.0), 0.0)
    ye[(t > 10.0) & (t < 10.2)] = error_after_settling  # an excursion after settling
    zero = np.zeros((1, t.size))
    sim = SimpleNamespace(
        t=t, xe=xe[None, :], ye=ye[None, :], xe_true=zero, ye_true=zero, theta_e_true=zero
    )
    segment = SimpleNamespace(name="AB", judged=True, samples=100, a_w=tracked_aw)
    return SimpleNamespace(simulation=sim, segments=(segment,))


def _verdict(run: SimpleNamespace, th: TrackThresholds | None = None):
    th = TrackThresholds() if th is None else th
    return judge_run(
        run.simulation, run.segments, th, settle_threshold=0.05,
        aw_max=th.resolved_aw_max(None), k_factor=1.4,
    )  # fmt: skip


def test_the_verdict_error_bound_is_6_5_cm():
    """Default thresholds: an excursion of 7 cm after settling is outside (×10 on the
    bound would pass it), 6 cm is inside."""
    th = TrackThresholds()
    assert th.error_after_settling_m == 0.065
    bad = _verdict(_run(0.07, 0.2))
    assert not bad.ok and bad.reasons == ("error after settling 0.0700 m above 0.065 m",)
    assert _verdict(_run(0.06, 0.2)).ok


def test_the_verdict_aw_bound_has_no_tolerance_by_default():
    """Default thresholds: the plan's bound (0.31 without a plan) and no tolerance, so a
    tracked a_w 0.1 % over fails; a tolerance, when asked for, is applied and said."""
    th = TrackThresholds()
    assert th.resolved_aw_max(None) == 0.31 and th.aw_tolerance == 0.0
    assert th.resolved_aw_max(0.25) == 0.25  # the plan's own bound
    bad = _verdict(_run(0.0, 0.31 * 1.001))
    assert not bad.ok and len(bad.reasons) == 1 and "tracked a_w of segment AB" in bad.reasons[0]
    assert _verdict(_run(0.0, 0.31)).ok
    loose = TrackThresholds(aw_tolerance=0.10)
    bad = _verdict(_run(0.0, 0.31 * 1.11), loose)
    assert not bad.ok and "0.31 m/s² + 10 % = 0.341" in bad.reasons[0]
    assert _verdict(_run(0.0, 0.31 * 1.09), loose).ok


def test_the_verdict_settling_time_bound():
    th = TrackThresholds()
    assert th.settle_time_s == 15.0
    late = _run(0.0, 0.2)
    late.simulation.xe = np.where(late.simulation.t < 16.0, 0.3, 0.0)[None, :]
    res = _verdict(late)
    assert not res.ok and "later than 15 s" in res.reasons[0]


def test_the_verdict_settling_is_measured_from_the_runs_start():
    """The first sample inside the band (strictly below it) sets the settling time,
    counted from the run's own first instant (a re-planned run starts at t0 > 0); a
    settling time equal to the bound passes."""
    run = _run(0.0, 0.2)
    t0 = 100.0
    run.simulation.t = run.simulation.t + t0
    band = 0.05
    xe = np.full(run.simulation.t.size, 0.2)
    k = 300  # 15.0 s after the start
    xe[k - 1] = band  # on the band: not inside it
    xe[k:] = 0.0
    run.simulation.xe = xe[None, :]
    run.simulation.ye = np.zeros_like(xe)[None, :]
    assert run.simulation.t[k] - t0 == pytest.approx(15.0)
    res = _verdict(run, TrackThresholds(settle_time_s=15.0))
    assert res.ok, res.reasons  # 15.0 s is within "no later than 15 s"
    late = _verdict(run, TrackThresholds(settle_time_s=14.9))
    assert late.reasons == ("settles at 15.00 s (error below 0.05 m), later than 14.9 s",)
    xe[k + 1 :] = 0.2  # inside for one sample only: still settles at 15 s
    xe[k + 1] = 0.01
    assert _verdict(run, TrackThresholds(settle_time_s=15.0, error_after_settling_m=0.3)).ok


def test_the_verdict_of_a_run_that_never_settles_names_its_final_error():
    run = _run(0.0, 0.2)
    xe = np.linspace(0.3, 0.2, run.simulation.t.size)
    xe[-1] = 0.123  # the final error, not the one before it
    run.simulation.xe, run.simulation.ye = xe[None, :], np.zeros_like(xe)[None, :]
    res = _verdict(run)
    assert res.reasons == ("never settles (final error 0.123 m, threshold 0.05 m)",)


# --------------------------------------------------------------------------- io sizing


def test_nesting_is_refused_one_level_beyond_the_maximum():
    deepest = "[" * sizing.MAX_NESTING + "]" * sizing.MAX_NESTING
    sizing.check_nesting(deepest, "map.json")  # exactly the maximum: accepted
    for opening in "[{(":
        text = opening * (sizing.MAX_NESTING + 1)
        with pytest.raises(SizeError) as err:
            sizing.check_nesting(text, "map.json")
        assert str(err.value) == (
            f"map.json: nested more than {sizing.MAX_NESTING} levels deep; flatten the "
            "geometry collections"
        )
    mixed = "[{(" * (sizing.MAX_NESTING // 3) + ")}]" * (sizing.MAX_NESTING // 3)
    sizing.check_nesting(mixed * 5, "map.wkt")  # depth comes back down: siblings
    sizing.check_nesting("x[a]" * 100 + "X" * 50, "map.wkt")
    # Only brackets count: letters between them neither open nor close a level.
    with pytest.raises(SizeError):
        sizing.check_nesting("[X" * (sizing.MAX_NESTING + 1), "map.wkt")
    # A closing bracket takes one level off, no more, no less.
    deep = "[" * 20 + "]" + "[" * (sizing.MAX_NESTING - 18)  # 33 levels at the end
    with pytest.raises(SizeError):
        sizing.check_nesting(deep, "map.wkt")
    sizing.check_nesting("[" * 20 + "]" + "[" * (sizing.MAX_NESTING - 19), "map.wkt")  # 32


def test_nesting_counts_what_the_parser_reads():
    """GeoJSON: brackets inside strings are skipped (escapes honoured); WKT: comment lines
    are skipped, quotes mean nothing. 32 levels pass, 33 are refused."""
    closing = '"' + "]" * 40 + '"'

    def geojson(prefix: str, levels: int) -> str:  # the outer object is one level
        return "{" + prefix + '"c": ' + "[" * (levels - 1) + "]" * (levels - 1) + "}"

    sizing.check_nesting(geojson(f'"name": {closing}, ', 32), "map.json")
    for prefix in (
        f'"name": {closing}, ',
        '"name": "\\"' + "]" * 40 + '", ',  # an escaped quote does not end the string
    ):
        with pytest.raises(SizeError):
            sizing.check_nesting(geojson(prefix, 33), "map.json")
    with pytest.raises(SizeError):  # blanks before the opening brace: still GeoJSON
        sizing.check_nesting(" \n\t" + geojson(f'"name": {closing}, ', 33), "map.json")
    # An escaped backslash ends the escape: the quote after it closes the string, so the
    # brackets that follow are outside it.
    with pytest.raises(SizeError):
        sizing.check_nesting('{"a": "\\\\", "b": ' + "[" * 32 + "]" * 32 + "}", "map.json")
    sizing.check_nesting('{"a": "\\\\", "b": ' + "[" * 31 + "]" * 31 + "}", "map.json")
    sizing.check_nesting('{"name": "' + "[" * 40 + '"}', "map.json")  # opening ones neither
    # WKT
    deep = "(" * 33
    for comment in ("# " + ")" * 40, "   # " + ")" * 40, "#"):
        with pytest.raises(SizeError):
            sizing.check_nesting(f"{comment}\n{deep}", "map.wkt")
        sizing.check_nesting(f"{comment}\n{deep[:-1]}", "map.wkt")
    with pytest.raises(SizeError):  # a quote in WKT starts nothing
        sizing.check_nesting('"' + deep, "map.wkt")
    with pytest.raises(SizeError):  # levels carry over from one line to the next
        sizing.check_nesting("(" * 20 + "\n" + "(" * 13, "map.wkt")
    with pytest.raises(SizeError):  # '#' starts no comment in GeoJSON
        sizing.check_nesting('{"a":\n# ' + "[" * 32, "map.json")


def test_obstacle_vertices_are_refused_one_beyond_the_maximum():
    sizing.check_vertices(sizing.MAX_OBSTACLE_VERTICES, "map.wkt")
    with pytest.raises(SizeError, match=r"map\.wkt: 200001 obstacle vertices, more than"):
        sizing.check_vertices(sizing.MAX_OBSTACLE_VERTICES + 1, "map.wkt")


def test_the_verdict_bounds_are_inclusive():
    """An error after settling of exactly the bound, a tracked a_w of exactly
    aw_max·(1 + tolerance): both inside (the thresholds say "at most")."""
    th = TrackThresholds(error_after_settling_m=0.0625, aw_max=0.25, aw_tolerance=0.5)
    assert _verdict(_run(0.0625, 0.375), th).ok
    assert not _verdict(_run(0.0625, 0.375 * (1 + 1e-12)), th).ok
    assert not _verdict(_run(0.0625 * (1 + 1e-12), 0.375), th).ok


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"settle_time_s": 0.0}, "settle_time_s must be a positive number, got 0.0"),
        ({"settle_time_s": math.inf}, "settle_time_s must be a positive number, got inf"),
        ({"error_after_settling_m": -1.0}, "error_after_settling_m must be a positive number"),
        ({"aw_max": 0.0}, "aw_max must be a positive number, None or FROM_PLAN, got 0.0"),
        ({"aw_max": math.nan}, "aw_max must be a positive number, None or FROM_PLAN, got nan"),
        ({"aw_tolerance": math.inf}, "aw_tolerance must be >= 0, got inf"),
        ({"aw_tolerance": -0.1}, "aw_tolerance must be >= 0, got -0.1"),
    ],
)
def test_thresholds_refuse_what_would_make_the_verdict_meaningless(kwargs, message):
    with pytest.raises(ValueError) as err:
        TrackThresholds(**kwargs)
    assert str(err.value).startswith(message)
    assert TrackThresholds(aw_max=None, aw_tolerance=0.0).aw_max is None


def test_grid_sizing_boundaries_and_messages():
    top = sizing.MAX_GRID_INTERVALS
    assert sizing.check_grid(0.0, 0.25) == 1  # never fewer than one interval
    assert sizing.check_grid(1.0, 0.25) == 4
    assert sizing.check_grid(1.1, 0.25) == 5  # rounded up
    assert sizing.check_grid(top * 0.25, 0.25) == top  # exactly the maximum: accepted
    with pytest.raises(SizeError) as err:
        sizing.check_grid(top * 0.25 + 1e-6, 0.25)
    assert str(err.value) == (
        f"the route is {top * 0.25 + 1e-6:.6g} m long: at ds=0.25 m the grid would have "
        f"{(top * 0.25 + 1e-6) / 0.25:.3g} intervals, more than the maximum {top}; use ds="
        "0.26 or more, or split the route"
    )
    for length, ds in ((-1.0, 0.25), (math.inf, 0.25), (math.nan, 0.25), (1.0, 0.0),
                       (1.0, -0.1), (1.0, math.inf), (1.0, math.nan)):  # fmt: skip
        with pytest.raises(SizeError, match=r"cannot size a grid of .* m at ds = .* m"):
            sizing.check_grid(length, ds)


def test_sample_sizing_boundaries_and_hints():
    top = sizing.MAX_SAMPLES
    assert sizing.check_samples(0.0, 0.01) == 2  # the first and the final instant
    assert sizing.check_samples(1.0, 0.25) == 6
    assert sizing.check_samples(top * 0.5, 0.5) == top + 2  # exactly the maximum
    with pytest.raises(SizeError) as err:
        sizing.check_samples(3.0e4, 0.02, "the plan")
    assert str(err.value) == (
        "the plan lasts 30000 s: at 0.02 s steps that is 1.5e+06 samples, more than the "
        "maximum 1000000; use dt=0.03 or more, or a shorter route"
    )
    with pytest.raises(SizeError, match="shorten the route or its dwells$"):
        sizing.check_samples(2.0e6, 0.5)  # beyond what --dt 1 allows
    with pytest.raises(SizeError, match="shorten the route or its dwells$"):
        sizing.check_samples(2.0e4, 0.01)  # the verification's own 10 ms
    with pytest.raises(SizeError, match=r"use dt=1 or more"):
        sizing.check_samples(top * 1.0, 0.5)  # needs exactly 1 s: still a --dt
    for duration, dt in ((-1.0, 0.01), (math.inf, 0.01), (math.nan, 0.01), (1.0, 0.0),
                         (1.0, -0.01)):  # fmt: skip
        with pytest.raises(SizeError, match=r"cannot sample the trajectory of .* s at dt = "):
            sizing.check_samples(duration, dt)


def test_trip_sizing_checks_both_steps_and_names_the_speed():
    top = sizing.MAX_SAMPLES
    sizing.check_trip(top * 0.01, 1.0, 0.01)  # exactly the maximum at 10 ms
    sizing.check_trip(1000.0, 1.0, 1e-3)  # 1e6 samples at 1 ms: accepted
    with pytest.raises(SizeError) as err:
        sizing.check_trip(2000.0, 1.0, 1e-3)  # 2e6 at 1 ms, 2e5 at 10 ms
    assert str(err.value) == (
        "at v_max=1 m/s the 2000 m route lasts at least 2e+03 s, 2e+06 samples at 0.001 s, "
        "more than the maximum 1000000; raise it to v_max=2 m/s or more, or shorten the route"
    )
    with pytest.raises(SizeError) as err:  # fine at --dt 0.5, not at the 10 ms checks
        sizing.check_trip(2.0e4, 1.0, 0.5)
    assert "2e+06 samples at 0.01 s" in str(err.value) and "raise it to v_max=2 m/s" in str(
        err.value
    )


def test_the_speed_the_trip_check_advises_is_enough_at_both_steps():
    """Beyond the maximum at both steps, the finer one is reported: its speed satisfies
    the coarser step too (reporting the coarser one advised a speed still refused)."""
    with pytest.raises(SizeError) as err:  # 1000 km: 2e6 samples at 0.5 s, 1e8 at 10 ms
        sizing.check_trip(1.0e6, 1.0, 0.5)
    assert str(err.value) == (
        "at v_max=1 m/s the 1e+06 m route lasts at least 1e+06 s, 1e+08 samples at 0.01 s, "
        "more than the maximum 1000000; raise it to v_max=100 m/s or more, or shorten the route"
    )
    sizing.check_trip(1.0e6, 100.0, 0.5)  # the advice is enough
    with pytest.raises(SizeError) as err:  # 200 km at 1 ms: 2e8 samples, 2e7 at 10 ms
        sizing.check_trip(2.0e5, 1.0, 1e-3)
    assert "2e+08 samples at 0.001 s" in str(err.value)
    # 200 m/s would be enough, but Limits accepts at most 100 m/s: no speed to advise
    assert str(err.value).endswith(
        "shorten the route (no v_max up to the maximum 100 m/s is enough)"
    )
    assert "raise it" not in str(err.value)
    sizing.check_trip(2.0e5, 200.0, 1e-3)  # (a v_max Limits would refuse)
