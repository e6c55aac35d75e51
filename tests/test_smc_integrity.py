"""Navigation integrity (issue 24 item 1): the heading-rate monitor, the navigation state
in the report, the verdict, the trials table, the figure and the CLIs."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.stats import chi2

import comfort_planner
from comfort_planner.cli.track import main as track_main
from comfort_planner.trajectory.csv_io import write_trajectory_csv
from smc.ekf_parameters import EKFParameters
from smc.faults import GyroBiasStep, with_faults
from smc.gyro import YawGyro
from smc.integrity import HeadingRateMonitor, IntegrityParameters, NavState
from smc.navigation import NavigationMode, run_trials, with_navigation
from smc.plant import PlantParameters
from smc.plots import _nav_intervals, tracking_figure
from smc.reference import Reference
from smc.track import TrackOptions, track_batch, track_trajectory
from smc.verdict import NAVIGATION_CHECK, NavigationStatus
from waypoints import bundled, load_markers


@pytest.fixture(scope="module")
def path1():
    traj = comfort_planner.plan(bundled("path1.csv"))
    return (
        traj,
        Reference.from_trajectory(traj, dt=0.01),
        load_markers(bundled("path1_markers.csv")),
    )


def _opts(markers, faults=(), seed=0, gyro=True):
    o = with_navigation(
        TrackOptions(plant=PlantParameters.realistic(), seed=seed),
        NavigationMode.MARKERS,
        markers,
        gyro=YawGyro() if gyro else None,
    )
    return with_faults(o, faults)


def _without_comfort(res):
    """The run's thresholds without the tracked-a_w check (what these tests judge is the
    navigation; the comfort of an open-loop plan is issue 21's)."""
    return dataclasses.replace(res.options.thresholds, aw_max=None)


def test_thresholds_are_the_documented_chi2_quantiles():
    p = IntegrityParameters()
    assert p.rate_threshold == pytest.approx(chi2.ppf(1 - 1e-6, 1))
    assert p.gyro_threshold == pytest.approx(chi2.ppf(1 - 1e-3, 1))
    assert p.exclude_threshold == pytest.approx(chi2.ppf(1 - 1e-3, 2))
    assert p.nis_threshold == pytest.approx(chi2.ppf(1 - 1e-3, 6))
    assert p.consistent_level == pytest.approx(chi2.ppf(0.99, 2))
    assert p.branch_threshold == pytest.approx(chi2.ppf(1 - 1e-3, 1))
    assert p.suspect_threshold == pytest.approx(chi2.ppf(1 - 1e-2, 1))
    with pytest.raises(ValueError, match="suspect_alpha"):
        IntegrityParameters(suspect_alpha=1e-4)  # a suspicion needs less than a repair
    with pytest.raises(ValueError, match="wheel_step"):
        IntegrityParameters(wheel_step=0.0)
    with pytest.raises(ValueError, match="rate_alpha"):
        IntegrityParameters(rate_alpha=0.0)
    with pytest.raises(ValueError, match="lost_misses"):
        IntegrityParameters(degraded_misses=3, lost_misses=2)
    assert NavState.from_label("degraded") is NavState.DEGRADED
    assert NavState.LOST > NavState.DEGRADED > NavState.OK


def _monitor_inputs(n, rng, bias_step=0.0, t_step=np.inf, dt=0.05, v=1.0, track=0.6):
    """Straight driving: encoders with random slip, a gyro with white noise."""
    d = v * dt
    t = np.arange(n) * dt
    slip = 1.0 + 0.006 * rng.standard_normal((n, 2))  # 2 % per 5 ms step, over 10 steps
    d_r, d_l = d * slip[:, 0], d * slip[:, 1]
    gyro = 2e-4 * math.sqrt(dt) * rng.standard_normal(n) + np.where(t >= t_step, bias_step, 0) * dt
    return d_r, d_l, gyro, dt, track


def test_the_rate_monitor_is_quiet_without_a_fault_and_sees_a_step():
    rng = np.random.default_rng(3)
    n = 2000  # 100 s
    quiet = HeadingRateMonitor(1, noise_density=2e-4, track_m=0.6, bias_prior=2e-3)
    d_r, d_l, g, dt, _ = _monitor_inputs(n, rng)
    alarms = sum(bool(quiet.step(d_r[k : k + 1], d_l[k : k + 1], g[k : k + 1], dt)[0][0])
                 for k in range(n))  # fmt: skip
    assert alarms == 0
    step = HeadingRateMonitor(1, noise_density=2e-4, track_m=0.6, bias_prior=2e-3)
    d_r, d_l, g, dt, _ = _monitor_inputs(n, rng, bias_step=math.radians(2.0), t_step=30.0)
    first = next(
        (k for k in range(n) if step.step(d_r[k : k + 1], d_l[k : k + 1], g[k : k + 1], dt)[0][0]),
        None,
    )
    assert first is not None and 30.0 <= first * dt <= 40.0


def test_the_integrity_state_is_in_the_report_and_the_verdict(path1):
    traj, ref, markers = path1
    res = track_trajectory(ref, _opts(markers, [GyroBiasStep(ref.duration / 2, 0.0087)]))
    rep = res.report()
    integ = rep["navigation"]["integrity"]
    assert set(integ) >= {"state", "worst", "degraded_at_s", "first_reason", "events",
                          "excluded_markers", "rate_alarms", "parameters"}  # fmt: skip
    assert integ["worst"] in ("degraded", "lost")
    assert integ["degraded_at_s"] >= ref.duration / 2
    v = res.verdict()
    assert not v.clean
    assert rep["verdict"]["navigation"]["state"] == integ["worst"]
    assert rep["verdict"]["clean"] is False
    assert rep["verdict"]["navigation"]["reason"] == integ["first_reason"]
    nav_check = v.check(NAVIGATION_CHECK)  # one more check of the verdict's list
    assert nav_check is not None
    assert nav_check.ok is (v.navigation.worst is not NavState.LOST)
    assert rep["verdict"]["checks"][-1]["name"] == NAVIGATION_CHECK
    if nav_check.ok:  # degraded, not lost: flagged, not failed (the pass text: below)
        assert "DEGRADED" in nav_check.detail
        assert v.navigation.flag in v.describe()
    # settling on the truth as well
    assert set(rep["settling"]) >= {"entered_s", "entered_true_s", "true_error_after_entry_m"}


def test_a_clean_run_is_clean_and_odometry_is_unmonitored(path1):
    traj, ref, markers = path1
    res = track_trajectory(ref, _opts(markers))
    # path1's open-loop plan tracks above 0.31 on some segments (issue 21: the verdict
    # judges the chair's true accelerations with no tolerance); that is the only check
    # a clean navigation may fail, and without the comfort check the run is clean
    failed = [c.name for c in res.verdict().checks if not c.ok]
    assert failed in ([], ["tracked a_w per segment"])
    v = res.verdict(_without_comfort(res))
    assert v.ok and v.clean and v.navigation.monitored
    assert v.describe() == "ok"
    assert v.check(NAVIGATION_CHECK).ok and v.check(NAVIGATION_CHECK).value is None
    odo = track_trajectory(ref, TrackOptions(plant=PlantParameters.realistic()))
    assert not odo.verdict().navigation.monitored
    assert odo.verdict().check(NAVIGATION_CHECK) is None  # nothing judged it
    assert odo.report()["verdict"]["navigation"]["monitored"] is False
    off = with_navigation(TrackOptions(), NavigationMode.MARKERS, markers,
                          params=EKFParameters(integrity=None))  # fmt: skip
    assert track_trajectory(ref, off).report()["navigation"]["integrity"] is None


def test_lost_fails_the_verdict_and_exits_5(path1, tmp_path, capsys):
    traj, ref, markers = path1
    step = GyroBiasStep(3.0, math.radians(3.0))  # 3 °/s: markers pass unseen
    runs = track_batch(ref, _opts(markers, [step]), 2)
    for r in runs:
        v = r.verdict()
        assert v.navigation.worst is NavState.LOST
        assert not v.ok and any(x.startswith("navigation lost at ") for x in v.reasons)
        lost = v.check(NAVIGATION_CHECK)
        assert not lost.ok and lost.detail == v.navigation.failure
        assert lost.value == pytest.approx(v.navigation.lost_at_s)
    csv = tmp_path / "p1.csv"
    write_trajectory_csv(traj, csv)
    report = tmp_path / "r.json"
    code = track_main([str(csv), "--navigation", "markers", "--markers",
                       str(bundled("path1_markers.csv")), "--gyro",
                       "--fault", "gyro-bias-step:3,3deg", "--report", str(report)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 5 and "navigation lost at" in err and "\n" == err[-1] and err.count("\n") == 1
    assert json.loads(report.read_text())["verdict"]["navigation"]["state"] == "lost"


def test_fault_options_on_the_cli(path1, tmp_path, capsys):
    traj, _, _ = path1
    csv = tmp_path / "p1.csv"
    write_trajectory_csv(traj, csv)
    mk = str(bundled("path1_markers.csv"))
    # a gyro fault needs the gyro: one line, exit 2
    code = track_main([str(csv), "--navigation", "markers", "--markers", mk,
                       "--fault", "gyro-bias-step:10,0.5deg"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "needs a gyro (--gyro)" in err and err.count("\n") == 1
    code = track_main([str(csv), "--fault", "missing-marker:M4"])
    err = capsys.readouterr().err
    assert code == 2 and "need marker navigation (--navigation markers)" in err
    code = track_main([str(csv), "--fault", "warp-drive:1"])
    assert code == 2 and "unknown fault 'warp-drive'" in capsys.readouterr().err
    code = track_main([str(csv), "--integrity", "off"])
    assert code == 2 and "--integrity needs --navigation markers" in capsys.readouterr().err
    # repeatable, and applied: the report's map has M4 moved, the floor has no M2
    report = tmp_path / "r.json"
    code = track_main([str(csv), "--navigation", "markers", "--markers", mk, "--gyro",
                       "--fault", "displaced-marker:M4,0,0.05", "--fault", "missing-marker:M2",
                       "--trials", "2", "--report", str(report)])  # fmt: skip
    out = capsys.readouterr().out
    assert code in (0, 5)
    assert " nav" in out.splitlines()[1]
    rep = json.loads(report.read_text())
    assert {t["table_row"]["navigation"] for t in rep["trials"]} <= {"ok", "degraded", "lost"}


def test_plan_track_takes_the_fault_option(tmp_path, capsys):
    from comfort_planner.cli.plan import main as plan_main

    report = tmp_path / "r.json"
    code = plan_main([str(bundled("path1.csv")), "--track", "--navigation", "markers",
                      "--gyro", "--fault", "gyro-bias-step:12,0.5deg",
                      "--fault", "track-width:0.05", "--report", str(report)])  # fmt: skip
    err = capsys.readouterr().err
    assert code in (0, 5)
    rep = json.loads(report.read_text())["track"]
    assert rep["navigation"]["integrity"]["worst"] != "ok"
    assert rep["odometry_errors"]["track_width"] == 0.05
    assert "navigation" in err and err.count("\n") == 1, err  # said, in one line


def test_plan_track_says_a_degraded_pass_on_stderr(tmp_path, capsys):
    """A tracked plan that holds its thresholds with the navigation degraded (a marker
    missing from the floor) exits 0 and says so in one line on stderr, as ``track``
    does."""
    from comfort_planner.cli.plan import main as plan_main

    code = plan_main([str(bundled("path1.csv")), "--track", "--navigation", "markers",
                      "--gyro", "--fault", "missing-marker:M4", "--aw-tolerance", "0.2",
                      "--true-clearance", "0.5", "-o", str(tmp_path / "p.csv")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0
    assert err.count("\n") == 1 and "tracking ok, navigation DEGRADED at " in err, err
    assert "marker M4 passed under the bar" in err


def test_trials_table_and_figure_show_the_navigation(path1):
    traj, ref, markers = path1
    trials = run_trials(ref, _opts(markers, [GyroBiasStep(ref.duration / 2, 0.0087)]), 3)
    rows = trials.rows()
    assert all(r["navigation"] in ("degraded", "lost") for r in rows)
    assert trials.average()["navigation"] == max(
        (r["navigation"] for r in rows), key=NavState.from_label
    )
    table = trials.table("t")
    assert all(r["navigation"] in line for r, line in zip(rows, table.splitlines()[3:6],
                                                              strict=True))  # fmt: skip
    assert "verdict: " in table and "navigation" in table.splitlines()[-1]
    v = trials.verdict()
    assert not v.clean and v.navigation.reason.startswith("trial ")
    # the figure shades the intervals the navigation was not ok
    res = trials.results[0]
    spans = _nav_intervals(res.estimator, res.run, float(res.simulation.t[-1]))
    assert spans and spans[0][0] >= ref.duration / 2 - 1e-9
    fig = tracking_figure(res)
    ax_e = fig.axes[1]
    labels = {p.get_label() for p in ax_e.patches}
    assert any(lbl.startswith("navigation ") for lbl in labels)


def test_navigation_status_from_a_summary():
    s = {"state": "ok", "worst": "lost", "degraded_at_s": 4.0, "first_reason": "why",
         "events": [{"t_s": 4.0, "state": "degraded", "reason": "why"},
                    {"t_s": 9.5, "state": "lost", "reason": "gone"}]}  # fmt: skip
    n = NavigationStatus.from_summary(s)
    assert n.worst is NavState.LOST and n.final is NavState.OK
    assert n.failure == "navigation lost at 9.50 s: gone"
    assert n.flag == "navigation degraded at 4.00 s: why; LOST at 9.50 s: gone"
    straight = NavigationStatus.from_summary({**s, "degraded_at_s": 9.5, "first_reason": "gone"})
    assert straight.flag == "navigation LOST at 9.50 s: gone"  # lost at once
    ok = NavigationStatus.from_summary({**s, "worst": "ok", "events": []})
    assert ok.failure is None and ok.flag is None
    assert NavigationStatus.worst_of([ok, n, ok]) is n
    assert NavigationStatus.worst_of([]).monitored is False


def test_degraded_passes_flagged_and_lost_is_one_failed_check():
    from smc.verdict import TrackThresholds, TrackVerdict, VerdictCheck

    why = "marker M4 excluded"
    summary = {"state": "ok", "worst": "degraded", "degraded_at_s": 4.0, "first_reason": why,
               "events": [{"t_s": 4.0, "state": "degraded", "reason": why}]}  # fmt: skip
    degraded = NavigationStatus.from_summary(summary)
    held = VerdictCheck("settling", 1.0, 15.0, True, "s", "settles at 1.00 s")
    v = TrackVerdict((held, degraded.check()), TrackThresholds(), degraded)
    assert v.ok and not v.clean and v.reasons == ()
    assert v.describe() == "ok, navigation DEGRADED at 4.00 s: marker M4 excluded"
    assert v.as_dict()["clean"] is False and v.as_dict()["checks"][-1]["ok"] is True
    lost = NavigationStatus.from_summary(
        {**summary, "worst": "lost", "state": "lost",
         "events": [*summary["events"], {"t_s": 9.5, "state": "lost", "reason": "gone"}]}
    )  # fmt: skip
    v = TrackVerdict((held, lost.check()), TrackThresholds(), lost)
    assert not v.ok and v.reasons == ("navigation lost at 9.50 s: gone",)
    assert v.check(NAVIGATION_CHECK).value == 9.5 and v.check(NAVIGATION_CHECK).unit == "s"
    assert v.describe() == "OUTSIDE LIMITS: navigation lost at 9.50 s: gone"  # said once
    trial = lost.check().prefixed("trial 2 (seed 0, run 1)")  # as TrialsResult names it
    v = TrackVerdict((held, trial), TrackThresholds(), lost)
    assert v.describe() == (  # said once, inside the trial's reason
        "OUTSIDE LIMITS: trial 2 (seed 0, run 1): navigation lost at 9.50 s: gone"
    )


# ------------------------------------------------------- the expected-marker state machine
def _state_machine(**integrity):
    """A real MarkerEKF (one chair standing still far from its map) whose expected-marker
    rules are driven directly: ``miss(m)`` is map marker m passed unseen, ``miss(m,
    seen=True)`` passed, detected and refused, ``fix(m, d2)`` an accepted fix."""
    from smc.ekf import MarkerEKF
    from waypoints import Marker

    ekf = MarkerEKF([Marker(f"M{i}", 100.0 + 5.0 * i, 50.0) for i in range(12)],
                    params=EKFParameters(integrity=IntegrityParameters(**integrity)))  # fmt: skip
    clock = [0.0]

    def step():
        clock[0] += 5.0
        ekf._t_prev = clock[0]
        return clock[0]

    def miss(m, seen=False):
        t = step()
        ekf._exp_t[0, m] = t - 2.0 * ekf.params.missed_after  # passed under the bar
        if seen:
            ekf._near_t[0, m], ekf._near_d2[0, m] = t - 0.5, 20.0
        ekf._watch_expected(t)
        return ekf.integrity_events[-1]

    def fix(m, d2):
        ekf._after_fix(0, step(), m, d2, False)

    return ekf, miss, fix


def test_one_miss_degrades_and_misses_alone_are_lost_at_the_third():
    ekf, miss, fix = _state_machine()
    assert miss(0).state is NavState.DEGRADED
    assert miss(1).state is NavState.DEGRADED  # degraded by misses alone: not yet lost
    assert miss(2).state is NavState.LOST
    ekf, miss, fix = _state_machine(degraded_misses=2)  # the previous rule
    assert miss(0).state is NavState.OK and miss(1).state is NavState.DEGRADED


@pytest.mark.parametrize("order", ["bad fix, miss, miss", "miss, bad fix, miss"])
def test_an_inconsistent_fix_and_two_misses_are_lost_in_either_order(order):
    """The same evidence — one fix accepted with d² 10.3 (> χ²₂(0.99)) and two markers
    passed unseen — gives the same state whatever its order."""
    ekf, miss, fix = _state_machine()
    steps = {"bad fix": lambda m: fix(m, 10.3), "miss": miss}
    for m, name in enumerate(order.split(", ")):
        steps[name](m)
    assert ekf.nav_state[0] == NavState.LOST


def test_a_refused_marker_after_a_miss_is_lost():
    """Seen and refused is stronger evidence than a miss: while degraded it is lost."""
    ekf, miss, fix = _state_machine()
    miss(0)
    event = miss(1, seen=True)
    assert (event.code, event.state) == ("marker-inconsistent", NavState.LOST)


def test_two_inconsistent_fixes_degrade_and_consistent_ones_recover():
    ekf, miss, fix = _state_machine()
    fix(0, 10.3)
    assert ekf.nav_state[0] == NavState.OK  # one: the ruler's noise, 1 % of fixes
    fix(1, 10.3)
    assert ekf.integrity_events[-1].code == "no-consistent-fix"
    assert ekf.nav_state[0] == NavState.DEGRADED
    fix(2, 1.0)
    fix(3, 1.0)
    assert ekf.nav_state[0] == NavState.OK  # two consistent fixes: recovered
    assert miss(4).state is NavState.DEGRADED  # a new row: degraded, not lost


def test_a_miss_at_every_other_marker_keeps_the_chair_degraded():
    """Documented: one consistent fix between misses neither recovers nor loses it."""
    ekf, miss, fix = _state_machine()
    for m in range(0, 10, 2):
        miss(m)
        fix(m + 1, 1.0)
    assert ekf.nav_state[0] == NavState.DEGRADED


def test_another_test_degrading_after_a_miss_makes_the_next_miss_lost():
    ekf, miss, fix = _state_machine()
    miss(0)
    fix(1, 1.0)  # consistent, but one is not enough to recover
    ekf._note(0, NavState.DEGRADED, "nis", "windowed NIS over its threshold")
    assert miss(2).state is NavState.LOST  # the doubt is no longer that of misses alone


def test_a_doubt_widens_the_suspected_source_and_nothing_else():
    """``gyro-suspect`` grows the gyro bias and scale variances by one step each,
    ``heading-disagreement`` each wheel's radius variance by ``wheel_step``²; the state
    and every other covariance entry stay."""
    from smc.ekf import MarkerEKF
    from smc.gyro import YawGyro
    from waypoints import Marker

    ip = IntegrityParameters()
    ekf = MarkerEKF([Marker("M0", 5.0, 0.0)], params=EKFParameters(integrity=ip), gyro=YawGyro())
    ekf.reset(np.zeros((2, 3)))
    n = ekf._x.shape[1]
    gyro = {n - 2: ip.gyro_bias_step**2, n - 1: ip.gyro_scale_step**2}
    wheels = {3: ip.wheel_step**2, 4: ip.wheel_step**2}
    for code, grown in (("gyro-suspect", gyro), ("heading-disagreement", wheels)):
        x, P = ekf._x.copy(), ekf._P.copy()
        ekf._widen(1, code)
        dP = ekf._P - P
        expect = np.zeros_like(P)
        for i, v in grown.items():
            expect[1, i, i] = v
        assert np.array_equal(ekf._x, x)
        np.testing.assert_allclose(dP, expect, atol=1e-15)
