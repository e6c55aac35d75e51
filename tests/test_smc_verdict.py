"""The tracked run's verdict (issue 9 item 2, issue 11 item 6, issue 21 item 2): exit 5 when
a run does not settle or exceeds its thresholds, and the tracked a_w with the plan's k
factor.

The synthetic route is 14 m long: dead reckoning with the typical odometry errors drifts
0.15 m sideways there, beyond the doorway clearance (0.0675 m) the verdict checks on the
true pose. The runs meant to pass therefore use the ideal chair (``IDEAL``) or switch that
check off explicitly; the drift itself is tested in ``test_smc_verdict_truthful.py``."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from comfort_planner.cli.track import main
from comfort_planner.comfort.iso2631 import overall_aw
from comfort_planner.verification.footprint import Footprint
from smc.metrics import footprint_lateral_excursion
from smc.synthetic import route_reference
from smc.track import TrackOptions, track_trajectory
from smc.verdict import FROM_PLAN, TrackThresholds, VerdictCheck, _segment_check, judge_run


@pytest.fixture(scope="module")
def ref():
    return route_reference(((6.0, 0.0), (4.0, np.pi / 2), (4.0, 0.0)), cruise_speed=0.7)


@pytest.fixture(scope="module")
def csv(ref, tmp_path_factory):
    f = tmp_path_factory.mktemp("v") / "traj.csv"
    with open(f, "w") as fh:
        fh.write("t,x,y,theta,v,omega,a_t,omega_dot\n")
        for row in zip(ref.t, ref.x, ref.y, ref.theta, ref.v, ref.omega, ref.v_dot,
                       ref.omega_dot, strict=True):  # fmt: skip
            fh.write(",".join(f"{v:.17g}" for v in row) + "\n")
    return f


IDEAL = ["--odometry-errors", "ideal"]


def test_nominal_run_passes(csv, capsys):
    assert main([str(csv), *IDEAL]) == 0
    assert "verdict: ok" in capsys.readouterr().out
    # the typical chair drives the same plan 0.15 m off: outside a doorway, exit 5
    assert main([str(csv)]) == 5
    cap = capsys.readouterr()
    assert "true footprint" in cap.err and "clearance 0.0675 m" in cap.err
    assert main([str(csv), "--true-clearance", "none"]) == 0


@pytest.mark.parametrize(
    "args, phrase",
    [
        (["--controller", "smtt-paper", "--init-error=0,-0.3,0"], "never settles"),
        (["--init-error=-1,-1,0", "--settle-max", "2"], "later than 2 s"),
        (["--init-error=-1,-1,0", "--error-max", "0.001"], "error after settling"),
        (["--aw-max", "0.1"], "tracked a_w"),
        (["--aw-max", "0.2"], "above the bound 0.2 m/s² (1 of 1 segments above)"),
        (["--aw-max", "0.2", "--aw-tolerance", "0.05"], "above the bound 0.2 m/s² + 5 % = 0.210"),
        (["--true-clearance", "0.001"], "beyond the clearance 0.001 m"),
    ],
)
def test_outside_thresholds_exits_5_with_the_reason(csv, tmp_path, capsys, args, phrase):
    rep, out = tmp_path / "r.json", tmp_path / "t.csv"
    rc = main([str(csv), *IDEAL, *args, "--report", str(rep), "-o", str(out)])
    cap = capsys.readouterr()
    assert rc == 5
    assert cap.err.count("\n") == 1 and phrase in cap.err and "OUTSIDE LIMITS" in cap.err
    assert "OUTSIDE LIMITS" in cap.out  # the printed line carries it too
    verdict = json.loads(rep.read_text())["verdict"]
    assert verdict["ok"] is False and any(phrase in r for r in verdict["reasons"])
    failed = [c for c in verdict["checks"] if not c["ok"]]
    assert [c["detail"] for c in failed] == verdict["reasons"]  # reasons are the checks
    assert all(c["value"] is None or c["value"] > c["limit"] for c in failed)
    if "never settles" not in phrase:  # (a diverging law leaves the doorway too)
        assert len(failed) == 1  # only the check the option tightened fails
    assert out.exists()  # the evidence is written


def test_loose_thresholds_pass_the_same_runs(csv, capsys):
    assert main([str(csv), *IDEAL, "--init-error=-1,-1,0", "--settle-max", "30"]) == 0
    assert main([str(csv), *IDEAL, "--aw-max", "0.1", "--aw-tolerance", "10"]) == 0
    out = capsys.readouterr().out
    assert "tolerance 1000 % applied" in out  # a tolerance is never silent


@pytest.mark.parametrize(
    "args", [["--settle-max", "0"], ["--error-max", "-1"], ["--aw-tolerance", "nan"],
             ["--k-factor", "0"], ["--aw-max", "inf"], ["--true-clearance", "wide"],
             ["--true-clearance", "-0.1"], ["--command-shaping", "smooth"]]
)  # fmt: skip
def test_bad_thresholds_exit_2(csv, capsys, args):
    assert main([str(csv), *args]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_tracked_aw_uses_the_k_factor(ref):
    """a_w is eq. 15 of the tracked r.m.s. with the options' k, not a fixed 1.4."""
    r1 = track_trajectory(ref, TrackOptions(k_factor=1.0))
    r14 = track_trajectory(ref, TrackOptions(k_factor=1.4))
    m1, m14 = r1.metrics_whole_run, r14.metrics_whole_run
    assert m1.a_wx == pytest.approx(m14.a_wx)  # same run
    assert m1.a_w == pytest.approx(overall_aw(m1.a_wx, m1.a_wy, 0.0, k=1.0))
    assert m14.a_w == pytest.approx(1.4 * m1.a_w)
    assert r1.report()["k_factor"] == 1.0
    # the verdict judges the k the options carry (the one window is the whole run here)
    assert r1.segments[0].a_w == pytest.approx(m1.a_w, rel=1e-12)
    tight = TrackThresholds(aw_max=m1.a_w * 1.05, aw_tolerance=0.0, true_clearance_m=None)
    assert r1.verdict(tight).ok and not r14.verdict(tight).ok


def test_plan_track_reports_with_the_plans_k_factor(tmp_path):
    """``plan --k-factor 1 --track``: the tracked a_w is computed with k = 1."""
    from comfort_planner.cli.plan import main as plan_main
    from waypoints import bundled

    rep = tmp_path / "p.json"
    # Odometry on path1 (24 m) drifts 0.5 m: the true-pose check is switched off here to
    # look at the a_w; the segments planned at the bound track 0.3–2 % above it.
    rc = plan_main([str(bundled("path1.csv")), "--k-factor", "1", "--track",
                    "--true-clearance", "none", "--report", str(rep)])  # fmt: skip
    track = json.loads(rep.read_text())["track"]
    m = track["metrics_whole_run"]
    assert track["k_factor"] == 1.0
    assert m["a_w"] == pytest.approx(overall_aw(m["a_wx"], m["a_wy"], m["a_wz"], k=1.0))
    for seg in track["segments"]:
        assert seg["a_w"] == pytest.approx(overall_aw(seg["a_wx"], seg["a_wy"], k=1.0))
    assert track["verdict"]["thresholds"]["aw_max"] == 0.31
    over = [s for s in track["segments"] if s["a_w"] > 0.31]
    assert rc == (5 if over else 0)
    assert track["verdict"]["ok"] is (not over)


def test_thresholds_validate():
    with pytest.raises(ValueError):
        TrackThresholds(settle_time_s=0.0)
    with pytest.raises(ValueError):
        TrackThresholds(aw_max=-1.0)
    assert TrackThresholds(aw_max=None).aw_max is None


def test_recovery_comfort_limits_from_the_cli(csv, tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert main([str(csv), *IDEAL, "--init-error=-1,-1,0", "--yaw-rate-max", "0.4",
                 "--a-max", "0.5", "-o", str(out)]) == 0  # fmt: skip
    tab = np.genfromtxt(out, delimiter=",", names=True)
    assert np.all(np.abs(tab["omega_c"]) <= np.maximum(0.4, np.abs(tab["omega_d"])) + 1e-9)
    assert np.max(np.abs(np.diff(tab["v_c"]))) <= 0.5 * 0.05 + 1e-9
    for bad in (["--yaw-rate-max", "0"], ["--a-max", "-1"]):
        assert main([str(csv), *bad]) == 2


# ----------------------------------------------------------- judge_run on synthetic runs
#
# What :func:`smc.verdict.judge_run` reads of a run, built by hand: every check compared
# whole (name, value, limit, ok, unit, detail, note), on run 1 of a batch of two whose
# run 0 is different, on a clock that does not start at 0.

_FP = Footprint(length_front_m=0.5, length_rear_m=0.2, half_width_m=0.3)
_AW = "tracked a_w per segment"
_FOOT = "true footprint lateral excursion"


def _seg(name, a_w, judged=True, samples=10):
    return SimpleNamespace(name=name, a_w=a_w, judged=judged, samples=samples)


def _batch(settles: bool = True, ye_dominates: bool = False) -> SimpleNamespace:
    """Two runs, 40 instants 0.125 s apart from t = 5 s. Run 0 is on the reference from
    the start; run 1 starts 0.36 m off, enters the 5 cm band at instant 10 (1.25 s) and
    then stays within 4 cm (|xe|) or 6 cm (|ye|); its true pose is 0.5 m off before that
    instant (0.55 m at the first), within 3 cm after it, turned 0.1 rad at instant 30.
    With ``settles=False`` run 1 stays 0.35 m off, its final error (0.3, 0.4) m."""
    n = 40
    t = 5.0 + 0.125 * np.arange(n)
    xe, ye = np.zeros((2, n)), np.zeros((2, n))
    ye_true, theta_true = np.zeros((2, n)), np.zeros((2, n))
    if settles:
        xe[1, :10], ye[1, :10] = 0.3, 0.2
        xe[1, 10:] = 0.01
        xe[1, 25] = -0.04  # the largest |xe| after settling: negative
        ye[1, 20] = -0.06 if ye_dominates else 0.03
    else:
        xe[1] = 0.35
        xe[1, -1] = 0.3
        ye[1] = np.linspace(0.2, 0.3, n)
        ye[1, -1] = 0.4  # the final error is hypot(0.3, 0.4) = 0.5, not the one before
    ye_true[1, :10] = 0.5
    ye_true[1, 0] = 0.55  # its very first instant the farthest
    ye_true[1, 10:] = 0.01
    ye_true[1, 30], theta_true[1, 30] = -0.03, 0.1
    ye_true[0] = 0.2  # run 0's footprint is well outside: never the one judged
    return SimpleNamespace(
        t=t, xe=xe, ye=ye, xe_true=np.zeros((2, n)), ye_true=ye_true, theta_e_true=theta_true
    )


def _excursion(sim, start):
    exc = footprint_lateral_excursion(
        sim.xe_true[1, start:], sim.ye_true[1, start:], sim.theta_e_true[1, start:], _FP
    )
    return float(np.max(exc))


def _judge(sim, th, segments=(), aw_max=0.3, k=1.4):
    return judge_run(sim, segments, th, settle_threshold=0.05, aw_max=aw_max, k_factor=k, run=1)


def test_judge_run_reports_every_check_whole_on_the_run_asked_for():
    sim = _batch()
    th = TrackThresholds(settle_time_s=2.0, error_after_settling_m=0.05,
                         true_clearance_m=0.1, footprint=_FP)  # fmt: skip
    segments = (_seg("A", 0.9, judged=False), _seg("B", 0.2), _seg("C", 0.25))
    value = _excursion(sim, 10)
    # the chair's own outline, turned: not the default footprint's figure, nor |ye_true|
    assert value != pytest.approx(_excursion_default(sim, 10)) and value > 0.03
    res = _judge(sim, th, segments)
    assert res.checks == (
        VerdictCheck("settling", 1.25, 2.0, True, "s",
                     "settles at 1.25 s (error below 0.05 m), within 2 s",
                     "controller's error (estimated pose)"),
        VerdictCheck("error after settling", 0.04, 0.05, True, "m",
                     "error after settling 0.0400 m within 0.05 m",
                     "max |xe|, |ye| of the controller's error"),
        VerdictCheck(_AW, 0.25, 0.3, True, "m/s²",
                     "tracked a_w of segment C 0.250 m/s² (k = 1.4) within the bound 0.3 m/s²",
                     "worst segment C; 2/3 segments judged (1 before settling: recovery, "
                     "shown not judged); eq. 15 unweighted, k = 1.4"),
        VerdictCheck(_FOOT, value, 0.1, True, "m",
                     f"true footprint {value:.3f} m beside the reference footprint, "
                     "within the clearance 0.1 m",
                     "true pose, from the settling instant; max |ye_true| 0.030 m"),
    )  # fmt: skip
    assert res.ok and res.thresholds is th
    # |ye| the larger after settling: the error is the larger of the two
    ye_big = _judge(_batch(ye_dominates=True), th, segments)
    assert ye_big.check("error after settling") == VerdictCheck(
        "error after settling", 0.06, 0.05, False, "m",
        "error after settling 0.0600 m above 0.05 m", "max |xe|, |ye| of the controller's error",
    )  # fmt: skip


def _excursion_default(sim, start):
    exc = footprint_lateral_excursion(
        sim.xe_true[1, start:], sim.ye_true[1, start:], sim.theta_e_true[1, start:]
    )
    return float(np.max(exc))


def test_judge_run_failing_every_check_says_which_and_by_how_much():
    sim = _batch()
    value = _excursion(sim, 10)
    th = TrackThresholds(settle_time_s=1.0, error_after_settling_m=0.03,
                         true_clearance_m=0.01, footprint=_FP)  # fmt: skip
    res = _judge(sim, th, (_seg("B", 0.2), _seg("C", 0.25)), aw_max=0.22, k=1.0)
    assert res.checks == (
        VerdictCheck("settling", 1.25, 1.0, False, "s",
                     "settles at 1.25 s (error below 0.05 m), later than 1 s",
                     "controller's error (estimated pose)"),
        VerdictCheck("error after settling", 0.04, 0.03, False, "m",
                     "error after settling 0.0400 m above 0.03 m",
                     "max |xe|, |ye| of the controller's error"),
        VerdictCheck(_AW, 0.25, 0.22, False, "m/s²",
                     "tracked a_w of segment C 0.250 m/s² (k = 1) above the bound 0.22 m/s² "
                     "(1 of 2 segments above)",
                     "worst segment C; 2/2 segments judged; eq. 15 unweighted, k = 1"),
        VerdictCheck(_FOOT, value, 0.01, False, "m",
                     f"true footprint {value:.3f} m beside the reference footprint, "
                     "beyond the clearance 0.01 m",
                     "true pose, from the settling instant; max |ye_true| 0.030 m"),
    )  # fmt: skip
    assert not res.ok and len(res.reasons) == 4


def test_judge_run_bounds_are_inclusive_and_checks_can_be_switched_off():
    sim = _batch()
    value = _excursion(sim, 10)
    th = TrackThresholds(settle_time_s=1.25, error_after_settling_m=0.04,
                         true_clearance_m=value, footprint=_FP)  # fmt: skip
    res = _judge(sim, th, (_seg("B", 0.3),), aw_max=0.3)
    assert res.ok and [c.ok for c in res.checks] == [True] * 4
    off = _judge(sim, TrackThresholds(true_clearance_m=None), (_seg("B", 9.0),), aw_max=None)
    assert [c.name for c in off.checks] == ["settling", "error after settling"]
    assert off.ok


def test_judge_run_of_a_run_that_never_settles():
    """Run 1 never enters the band (run 0 of the batch does, at once): not settled, the
    error after settling not judged, every segment shown as recovery, the footprint
    judged over the whole run."""
    sim = _batch(settles=False)
    th = TrackThresholds(true_clearance_m=0.6, footprint=_FP)
    value = _excursion(sim, 0)
    assert value > 0.5  # from the first instant on: there is no settling instant
    res = _judge(sim, th, (_seg("A", 0.9, judged=False), _seg("B", 0.8, judged=False)))
    assert res.checks == (
        VerdictCheck("settling", None, 15.0, False, "s",
                     "never settles (final error 0.500 m, threshold 0.05 m)"),
        VerdictCheck("error after settling", None, 0.065, True, "m",
                     "not judged: the run never settles", "not judged"),
        VerdictCheck(_AW, None, 0.3, True, "m/s²",
                     "not judged: no segment begins after the settling instant",
                     "0/2 segments judged (2 before settling: recovery, shown not judged)"),
        VerdictCheck(_FOOT, value, 0.6, True, "m",
                     f"true footprint {value:.3f} m beside the reference footprint, "
                     "within the clearance 0.6 m",
                     "true pose, from the settling instant; max |ye_true| 0.550 m"),
    )  # fmt: skip
    assert res.reasons == ("never settles (final error 0.500 m, threshold 0.05 m)",)
    # run 0 of the same batch settles at its first instant
    first = judge_run(sim, (), th, settle_threshold=0.05, aw_max=None, k_factor=1.4)
    assert first.check("settling").value == 0.0 and first.check("settling").ok


def test_segment_check_with_a_tolerance_counts_the_segments_above():
    segs = (_seg("B", 0.2), _seg("C", 0.34), _seg("E", 0.5), _seg("Z", 0.1))
    res = _segment_check(segs, 0.3, 0.1, 1.0)
    bound = 0.3 * 1.1
    assert res == VerdictCheck(
        _AW, 0.5, bound, False, "m/s²",
        "tracked a_w of segment E 0.500 m/s² (k = 1) above the bound 0.3 m/s² + 10 % = 0.330 "
        "(2 of 4 segments above)",
        "worst segment E; 4/4 segments judged; eq. 15 unweighted, k = 1; tolerance 10 % applied",
    )  # fmt: skip
    # exactly the bound with its tolerance passes; a segment without samples is not judged
    # (counted with the ones shown, not judged)
    at = _segment_check((_seg("B", bound), _seg("X", 9.0, samples=0)), 0.3, 0.1, 1.4)
    assert at == VerdictCheck(
        _AW, bound, bound, True, "m/s²",
        "tracked a_w of segment B 0.330 m/s² (k = 1.4) within the bound 0.3 m/s² + 10 % = 0.330",
        "worst segment B; 1/2 segments judged (1 before settling: recovery, shown not judged); "
        "eq. 15 unweighted, k = 1.4; tolerance 10 % applied",
    )  # fmt: skip
    none = _segment_check((_seg("A", 0.9, judged=False),), 0.3, 0.1, 1.4)
    assert none == VerdictCheck(
        _AW, None, bound, True, "m/s²", "not judged: no segment begins after the settling instant",
        "0/1 segments judged (1 before settling: recovery, shown not judged); "
        "tolerance 10 % applied",
    )  # fmt: skip
    assert _segment_check((), 0.3, 0.0, 1.4).note == "0/0 segments judged"
    one = _segment_check((_seg("B", 0.5, samples=1),), 0.3, 0.0, 1.4)  # one sample is judged
    assert not one.ok and one.value == 0.5


def test_segment_check_a_nan_a_w_never_passes():
    res = _segment_check((_seg("B", 0.1), _seg("C", math.nan)), 0.3, 0.0, 1.4)
    assert not res.ok and res.detail.endswith("(1 of 2 segments above)")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"settle_time_s": "15"}, "settle_time_s must be a positive number, got '15'"),
        ({"settle_time_s": -1.0}, "settle_time_s must be a positive number, got -1.0"),
        ({"settle_time_s": math.nan}, "settle_time_s must be a positive number, got nan"),
        ({"error_after_settling_m": "x"}, "error_after_settling_m must be a positive number, "
                                          "got 'x'"),
        ({"error_after_settling_m": 0.0}, "error_after_settling_m must be a positive number, "
                                          "got 0.0"),
        ({"error_after_settling_m": math.inf}, "error_after_settling_m must be a positive "
                                               "number, got inf"),
        ({"aw_max": "0.3"}, "aw_max must be a positive number, None or FROM_PLAN, got '0.3'"),
        ({"aw_max": math.inf}, "aw_max must be a positive number, None or FROM_PLAN, got inf"),
        ({"aw_max": -0.3}, "aw_max must be a positive number, None or FROM_PLAN, got -0.3"),
        ({"aw_tolerance": math.nan}, "aw_tolerance must be >= 0, got nan"),
        ({"true_clearance_m": "0.1"}, "true_clearance_m must be a positive number or None, "
                                      "got '0.1'"),
        ({"true_clearance_m": 0.0}, "true_clearance_m must be a positive number or None, "
                                    "got 0.0"),
        ({"true_clearance_m": math.inf}, "true_clearance_m must be a positive number or None, "
                                         "got inf"),
        ({"true_clearance_m": math.nan}, "true_clearance_m must be a positive number or None, "
                                         "got nan"),
    ],
)  # fmt: skip
def test_thresholds_name_the_bad_value_exactly(kwargs, message):
    with pytest.raises(ValueError) as err:
        TrackThresholds(**kwargs)
    assert str(err.value) == message


def test_thresholds_accept_small_positive_values_and_the_sentinels():
    th = TrackThresholds(settle_time_s=0.5, error_after_settling_m=0.5, aw_max=0.5,
                         aw_tolerance=0.5, true_clearance_m=0.5)  # fmt: skip
    assert (th.settle_time_s, th.error_after_settling_m, th.aw_max, th.aw_tolerance,
            th.true_clearance_m) == (0.5, 0.5, 0.5, 0.5, 0.5)  # fmt: skip
    assert TrackThresholds(settle_time_s=1, aw_max=1, true_clearance_m=1).aw_max == 1  # ints
    assert TrackThresholds(aw_max=None, true_clearance_m=None).true_clearance_m is None
    assert (
        TrackThresholds().aw_max is FROM_PLAN and TrackThresholds(aw_tolerance=0).aw_tolerance == 0
    )


def test_judge_run_carries_the_navigation_status_and_its_check():
    """A monitored run that was lost fails "navigation not lost" (one more reason); the
    verdict carries the status; an unmonitored run has no such check."""
    from smc.integrity import NavState
    from smc.verdict import NavigationStatus

    sim = _batch()
    th = TrackThresholds(settle_time_s=2.0, error_after_settling_m=0.05,
                         true_clearance_m=0.1, footprint=_FP)  # fmt: skip
    lost = NavigationStatus(
        monitored=True, worst=NavState.LOST, final=NavState.LOST, degraded_at_s=3.0,
        reason="marker M2 not detected", lost_at_s=4.5, lost_reason="3 markers not detected",
    )  # fmt: skip
    res = judge_run(sim, (), th, settle_threshold=0.05, aw_max=0.3, k_factor=1.4, run=1,
                    navigation=lost)  # fmt: skip
    assert res.navigation is lost and not res.ok and not res.clean
    assert res.checks[-1] == lost.check() and res.checks[-1].value == 4.5
    assert res.reasons == ("navigation lost at 4.50 s: 3 markers not detected",)
    plain = _judge(sim, th)
    assert plain.navigation == NavigationStatus() and plain.ok
    assert [c.name for c in plain.checks] == [c.name for c in res.checks[:-1]]


def test_track_result_verdict_judges_its_own_navigation():
    """TrackResult.verdict passes the run's navigation status (from the EKF's integrity
    summary) to the verdict."""
    from smc.track import TrackResult
    from smc.verdict import NavigationStatus

    sim = _batch()
    fake = SimpleNamespace(
        options=SimpleNamespace(
            thresholds=TrackThresholds(settle_time_s=2.0, error_after_settling_m=0.05,
                                       true_clearance_m=0.1, footprint=_FP),
            settle_threshold=0.05, a_max=FROM_PLAN, k_factor=FROM_PLAN,
            smtt_gains=SimpleNamespace(accel_limit=1.0),
        ),
        reference=SimpleNamespace(plan=None), simulation=sim, segments=(), k_factor=1.4,
        run=1,
    )  # fmt: skip
    summary = {"worst": "lost", "state": "lost", "degraded_at_s": 3.0,
               "first_reason": "why", "events": [{"state": "lost", "t_s": 4.5,
                                                  "reason": "lost it"}]}  # fmt: skip
    fake.navigation_status = lambda: NavigationStatus.from_summary(summary)
    res = TrackResult.verdict(fake)
    assert res.navigation.lost_at_s == 4.5 and not res.ok
    assert "navigation lost at 4.50 s: lost it" in res.reasons
