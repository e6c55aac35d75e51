"""Faults of the chair and its map (issue 24 item 2): injection, parsing, and for each fault
of the issue a seeded fast subset that reaches one of the two targets.

The targets (:func:`smc.faults.assess_run`): the true error stays within 0.15 m from the
third marker fix on and the filter is never lost (bounded), or the navigation is reported
degraded within 2 markers of the fault's onset (detected). The benchmark
``benchmarks/bench_ekf.py --faults`` measures the same on more routes and runs.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import comfort_planner
from smc.ekf_parameters import EKFParameters
from smc.faults import (
    FAULT_KINDS,
    DisplacedMarker,
    GyroBiasStep,
    GyroScaleStep,
    MissingMarker,
    RadiusError,
    RadiusStep,
    SlipBursts,
    TrackWidthError,
    assess_run,
    fault_set,
    parse_fault,
    plant_with_faults,
    split_map,
    with_faults,
)
from smc.gyro import YawGyro, YawGyroSensor
from smc.integrity import IntegrityParameters, NavState
from smc.msr import FALSE_MARKER, place_markers
from smc.navigation import NavigationMode, with_navigation
from smc.plant import PlantParameters, WheelchairPlant
from smc.reference import Reference
from smc.track import TrackOptions, track_batch
from waypoints import Marker, bundled, load_markers


@pytest.fixture(scope="module")
def routes():
    out = {}
    for name in ("path1", "path2"):
        traj = comfort_planner.plan(bundled(f"{name}.csv"))
        out[name] = (
            Reference.from_trajectory(traj, dt=0.01),
            load_markers(bundled(f"{name}_markers.csv")),
        )
    return out


def _options(markers, seed=0, gyro=True, params=None):
    return with_navigation(
        TrackOptions(plant=PlantParameters.realistic(), seed=seed),
        NavigationMode.MARKERS,
        markers,
        params=EKFParameters() if params is None else params,
        gyro=YawGyro() if gyro else None,
    )


def _run(routes, name, case, trials=3, seed=0, params=None):
    ref, markers = routes[name]
    opts = with_faults(_options(markers, seed, params=params), case.faults)
    runs = track_batch(ref, opts, trials)
    return runs, [assess_run(r, case) for r in runs]


# ------------------------------------------------------------------ parsing
@pytest.mark.parametrize(
    ("text", "fault"),
    [
        ("gyro-bias-step:14.5,0.5deg", GyroBiasStep(14.5, math.radians(0.5))),
        ("gyro-bias-step:3,0.01", GyroBiasStep(3.0, 0.01)),
        ("gyro-scale-step:14.5,0.05", GyroScaleStep(14.5, 0.05)),
        ("displaced-marker:M4,0,0.05", DisplacedMarker("M4", 0.0, 0.05)),
        ("displaced-marker:3,0.1,-0.02", DisplacedMarker(3, 0.1, -0.02)),
        ("missing-marker:M4", MissingMarker("M4")),
        ("track-width:0.05", TrackWidthError(0.05)),
        ("radius:0.02,0.001", RadiusError(0.02, 0.001)),
        ("radius-step:10,-0.02,0", RadiusStep(10.0, -0.02, 0.0)),
        ("slip-bursts:0.1,0.05,0.5", SlipBursts(0.1, 0.05, 0.5)),
    ],
)
def test_parse_fault(text, fault):
    assert parse_fault(text) == fault


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("gyro-drift:1,2", "unknown fault 'gyro-drift'"),
        ("gyro-bias-step:1", "takes 2 value(s) T,RATE, got 1"),
        ("gyro-bias-step:1,nan", "non-finite"),
        ("gyro-bias-step:-1,0.01", "t_s must be in [0"),
        ("gyro-bias-step:1,1", "rate must be in [-0.1, 0.1]"),
        ("track-width:5", "fraction must be in [-0.5, 0.5]"),
        ("slip-bursts:0.1,1.5,0.5", "loss must be in [0, 0.99]"),
        ("radius:0.02", "takes 2 value(s) R,L, got 1"),
        ("missing-marker:", "takes 1 value(s) M, got 0"),
    ],
)
def test_parse_fault_says_what_is_wrong(text, message):
    with pytest.raises(ValueError) as err:
        parse_fault(text)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_every_kind_parses_and_the_kinds_are_documented():
    import smc.faults

    examples = {
        "gyro-bias-step": "1,0.01",
        "gyro-scale-step": "1,0.01",
        "displaced-marker": "M1,0,0.05",
        "missing-marker": "M1",
        "track-width": "0.05",
        "radius": "0.01,0",
        "radius-step": "1,0.01,0",
        "slip-bursts": "0.1,0.05,0.5",
    }
    assert set(examples) == set(FAULT_KINDS)
    for kind, args in examples.items():
        parse_fault(f"{kind}:{args}")
        assert kind in smc.faults.__doc__


# --------------------------------------------------------------- injection
def test_split_map_moves_the_map_entry_and_takes_the_missing_marker_off_the_floor():
    m = (Marker("M1", 0, 0), Marker("M2", 5, 0), Marker("M3", 10, 0))
    mp, floor = split_map(m, [DisplacedMarker("M2", 0.0, 0.1), MissingMarker(2)])
    assert mp == (Marker("M1", 0, 0), Marker("M2", 5, 0.1), Marker("M3", 10, 0))
    assert floor == (Marker("M1", 0, 0), Marker("M2", 5, 0))
    with pytest.raises(ValueError, match="no marker named 'M9'"):
        split_map(m, [MissingMarker("M9")])
    with pytest.raises(ValueError, match="outside the map of 3 markers"):
        split_map(m, [DisplacedMarker(3, 0.1, 0.0)])


def test_two_injections_compose(routes):
    _, markers = routes["path1"]
    opts = with_faults(_options(markers), [DisplacedMarker("M4", 0.0, 0.05)])
    opts = with_faults(opts, [MissingMarker("M2"), GyroBiasStep(3.0, 0.01)])
    nav = opts.estimator
    assert [m.y for m in nav.markers if m.name == "M4"] == [
        next(m.y for m in markers if m.name == "M4") + 0.05
    ]
    assert "M2" not in {m.name for m in nav.world} and "M2" in {m.name for m in nav.markers}
    assert next(m for m in nav.world if m.name == "M4") == next(
        m for m in markers if m.name == "M4"
    )
    assert nav.gyro_faults == (GyroBiasStep(3.0, 0.01),)


def test_faults_that_need_markers_or_a_gyro_say_so(routes):
    _, markers = routes["path1"]
    # the library names its parameters, not the command line's options (issue 22)
    with pytest.raises(ValueError, match=r"need marker navigation \(NavigationMode.MARKERS\)"):
        with_faults(TrackOptions(), [MissingMarker("M2")])
    with pytest.raises(ValueError, match=r"needs a gyro \(with_navigation\(\.\.\., gyro="):
        with_faults(_options(markers, gyro=False), [GyroBiasStep(1.0, 0.01)])
    with pytest.raises(ValueError, match="not a fault"):
        with_faults(TrackOptions(), ["radius"])
    # plant faults need neither
    opts = with_faults(TrackOptions(), [TrackWidthError(0.05), RadiusStep(2.0, -0.02)])
    assert opts.plant.errors.track_width == 0.05
    assert opts.plant.errors.radius_steps == (RadiusStep(2.0, -0.02),)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.floats(1.2, 2.0), st.floats(-0.05, 0.05))
def test_a_radius_step_changes_the_ground_travel_from_its_instant(t_step, right):
    """Driving straight at constant wheel speed: the right wheel's ground travel per
    cycle is R·ω before the step and R·(1 + right)·ω after it (no slip, ideal chair)."""
    plant = plant_with_faults(PlantParameters(), [RadiusStep(t_step, right, 0.0)])
    dev = WheelchairPlant(plant, 1, np.random.default_rng(0))
    dev.reset(np.zeros((1, 3)))
    steps = int(round(0.05 / plant.tc))
    travel = []
    for _ in range(int((t_step + 2.5) / 0.05)):
        before = dev.pose.copy()
        dev.advance(np.array([[2.0, 2.0]]), steps)
        travel.append(np.hypot(*(dev.pose[0, :2] - before[0, :2])))
    t_end = np.arange(1, len(travel) + 1) * 0.05
    late = t_end > t_step + 1.0  # the wheel loops have settled on the new radius
    early = (t_end > 1.0) & (t_end <= t_step)
    assert early.any() and late.any()
    # the mean of both wheels' radii scales the straight-line travel
    ratio = np.mean(np.array(travel)[late]) / np.mean(np.array(travel)[early])
    assert ratio == pytest.approx(1.0 + right / 2.0, abs=2e-3)


def test_a_gyro_step_applies_from_the_first_period_at_its_instant():
    ideal = YawGyro(noise_density=0.0, bias_std=0.0, bias_walk=0.0, scale_std=0.0)
    sensor = YawGyroSensor(ideal, (GyroBiasStep(0.5, 0.02), GyroScaleStep(1.0, 0.1)))
    sensor.reset(np.zeros((1, 3)))
    rng = np.random.default_rng(0)
    dt, turn = 0.05, 0.01
    sensor.sense(np.zeros((1, 3)), None, rng)
    out, theta = [], 0.0
    for _ in range(40):
        theta += turn
        out.append(float(sensor.sense(np.array([[0.0, 0.0, theta]]), dt, rng)[0]))
    t_start = np.arange(40) * dt  # each period starts here
    want = np.where(t_start >= 0.5 - 1e-9, 0.02 * dt, 0.0) + turn * np.where(
        t_start >= 1.0 - 1e-9, 1.1, 1.0
    )
    np.testing.assert_allclose(out, want, atol=1e-12)


def test_a_missing_marker_is_logged_by_its_map_index(routes):
    ref, markers = routes["path1"]
    opts = with_faults(_options(markers), [MissingMarker("M2")])
    runs = track_batch(ref, opts, 2)
    log = runs[0].estimator.log
    true = log.truth[log.truth != FALSE_MARKER]
    names = {runs[0].estimator.markers[i].name for i in true}
    assert "M2" not in names and {"M1", "M3"} <= names  # map indices, M2's skipped


def test_fault_set_is_the_issues_list(routes):
    ref, markers = routes["path1"]
    cases = fault_set(ref, markers)
    names = [c.name for c in cases]
    assert len(names) == len(set(names)) == 24
    for want in ("none", "+2 % right radius", "+2 % both radii", "5 % slip bursts",
                 "track width +5 %", "gyro bias +0.5 °/s", "gyro scale +5 %",
                 "marker 5 cm lateral", "marker 10 cm lateral", "marker missing"):  # fmt: skip
        assert want in names
    assert sum(c.combination for c in cases) == 10
    assert all(len(c.faults) == 2 for c in cases if c.combination)
    mid = next(c for c in cases if c.name == "marker 5 cm lateral")
    (f,) = mid.faults
    assert math.hypot(f.dx, f.dy) == pytest.approx(0.05)
    # lateral: along the reference's normal at the marker (perpendicular to the path)
    m = markers[mid.marker]
    k = int(np.argmin(np.hypot(ref.x - m.x, ref.y - m.y)))
    assert abs(f.dx * math.cos(ref.theta[k]) + f.dy * math.sin(ref.theta[k])) < 1e-9
    bias = next(c for c in cases if c.name == "gyro bias +0.5 °/s")
    assert bias.onset_s == pytest.approx(ref.duration / 2) and bias.needs_gyro


# ------------------------------------------------------ each fault, a target
#: (fault, route): every run of a seeded 3-run batch reaches a target. The route is the
#: one of path1/path2 where the fault's mid-route marker or step is exercised.
TARGETS = [
    ("none", "path1"),
    ("+2 % right radius", "path1"),
    ("+2 % both radii", "path2"),
    ("5 % slip bursts", "path1"),
    ("track width +5 %", "path2"),
    ("gyro bias +0.5 °/s", "path1"),
    ("gyro bias −0.5 °/s", "path2"),
    ("gyro scale +5 %", "path1"),
    ("gyro scale −2 %", "path2"),
    ("marker 5 cm lateral", "path2"),
    ("marker 10 cm lateral", "path1"),
    ("marker 10 cm along", "path2"),
    ("marker missing", "path1"),
    ("radius step −2 % right", "path2"),
    ("bias + marker 5 cm", "path1"),
    ("bias + slip bursts", "path2"),
    ("scale +5 % + marker 5 cm", "path1"),
]


@pytest.mark.parametrize(("fault", "route"), TARGETS)
def test_each_fault_reaches_a_target(routes, fault, route):
    ref, markers = routes[route]
    case = next(c for c in fault_set(ref, markers) if c.name == fault)
    runs, outcomes = _run(routes, route, case)
    assert all(o.met for o in outcomes), [o.as_dict() for o in outcomes]
    if fault in ("none", "+2 % right radius", "+2 % both radii", "5 % slip bursts"):
        # the tuned faults: bounded, and no test raises an alarm; a degradation comes
        # only from a marker the ruler really dropped (its 2 % miss rate)
        assert all(o.bounded for o in outcomes)
        for r in runs:
            ekf = r.estimator
            info = ("rate-alarm", "uncertain", "recovered")  # events that change nothing
            flagged = [e for e in ekf.integrity_events if e.run == r.run
                       and e.state is not NavState.OK and e.code not in info]  # fmt: skip
            assert all(e.code == "marker-not-detected" for e in flagged), flagged
            for e in flagged:
                assert (r.run, ekf.markers[e.marker].name) in ekf.sensor.dropped, e


def test_a_bias_step_needs_the_monitor(routes):
    """Without the integrity monitor the same bias step is neither bounded nor reported:
    the target above is reached by the monitor, not by the fault being harmless."""
    ref, markers = routes["path1"]
    case = next(c for c in fault_set(ref, markers) if c.name == "gyro bias +0.5 °/s")
    _, off = _run(routes, "path1", case, params=EKFParameters(integrity=None))
    assert not any(o.bounded for o in off)
    assert all(o.worst_state == "unmonitored" and not o.detected for o in off)
    _, on = _run(routes, "path1", case)
    assert all(o.detected for o in on)
    assert all(o.reported_s >= o.onset_s for o in on)


def _benchmark_route(seed: int):
    """The fault benchmark's ``random <seed>`` route and markers (bench_ekf.py
    ``_fault_routes``: markers every 5 m at a seeded lateral offset)."""
    from waypoints.generate import random_route

    traj = comfort_planner.plan(random_route(3 + seed % 6, seed))
    lateral = float(np.random.default_rng(seed).uniform(-0.1, 0.1))
    return Reference.from_trajectory(traj, dt=0.01), place_markers(traj.path, 5.0, lateral=lateral)


@pytest.fixture(scope="module")
def random4():
    return _benchmark_route(4)


def test_a_fix_that_does_not_vouch_keeps_the_count_of_markers_without_one(random4):
    """random 4, gyro bias step + M3 missing, run 2 of the benchmark: M3 passes unseen, M4's
    fix is accepted with d² 10.3 (above χ²₂(0.99) = 9.21, below the gate), then the drift
    takes the chair past M5 unseen and 0.57 m off. An accepted fix used to end the count
    of markers without a fix, so with two misses needed to degrade the run ended with the
    navigation ok; a fix that does not vouch for the estimate now keeps the count of
    markers without a *consistent* fix (``degraded_unconfirmed``): degraded at M4, lost
    at M5. Judged with ``degraded_misses=2`` so that the single miss of M3 does not
    degrade first (that rule has its own test below)."""
    ref, markers = random4
    case = next(c for c in fault_set(ref, markers) if c.name == "bias + marker missing")
    params = EKFParameters(integrity=IntegrityParameters(degraded_misses=2))
    run = track_batch(ref, with_faults(_options(markers, params=params), case.faults), 3)[2]
    outcome = assess_run(run, case)
    assert outcome.max_error_m > 0.5  # the run the rule is for
    assert outcome.detected and outcome.markers_to_report == 1
    events = [e for e in run.estimator.integrity_events if e.run == 2]
    first = next(e for e in events if e.state is not NavState.OK)
    assert first.code == "no-consistent-fix"
    log = run.estimator.log
    fix = (log.run == 2) & log.accepted & (np.abs(log.t - first.t) < 1e-9)
    consistent = run.estimator.params.integrity.consistent_level
    assert fix.sum() == 1 and consistent < float(log.d2[fix][0]) < 13.82  # accepted, not consistent
    assert outcome.worst_state == "lost"  # M5 unseen while degraded by that fix


@pytest.fixture(scope="module")
def random10():
    return _benchmark_route(10)  # the fourth with ≥ 5 markers: held out


def test_one_expected_marker_passed_unseen_degrades(random10):
    """random 10, gyro bias +0.5 °/s, seed 1 (held out: not the benchmark's seed): the
    bias step comes 4.6 s before M4, whose fix looks fine (d² 1.9–8.4), and by M5 the
    chair is 0.3 m off and passes it unseen; the route ends before the next marker. No
    fix can show the fault in time, so it is the miss that must: after one, the last
    consistent fix is two spacings back, over which such a step can grow beyond 0.15 m.
    With two misses needed (``degraded_misses=2``, the previous default) no run is
    reported."""
    ref, markers = random10
    case = next(c for c in fault_set(ref, markers) if c.name == "gyro bias +0.5 °/s")
    runs = track_batch(ref, with_faults(_options(markers, seed=1), case.faults), 4)
    now = [assess_run(r, case) for r in runs]
    assert all(not o.bounded for o in now)  # detection is all that is left
    assert all(o.detected for o in now), [o.as_dict() for o in now]
    two = EKFParameters(integrity=IntegrityParameters(degraded_misses=2))
    opts = with_faults(_options(markers, seed=1, params=two), case.faults)
    assert not any(assess_run(r, case).detected for r in track_batch(ref, opts, 4))


def test_a_row_of_misses_alone_is_lost_at_lost_misses(routes):
    """path1 with M3 and M4 off the floor: one miss degrades, the second (degraded by the
    misses themselves, not by another test) does not mean lost; a third does."""
    ref, markers = routes["path1"]
    ip = IntegrityParameters()
    assert (ip.degraded_misses, ip.lost_misses) == (1, 3)
    two = track_batch(ref, with_faults(_options(markers),
                                       [MissingMarker("M3"), MissingMarker("M4")]), 2)  # fmt: skip
    three = track_batch(ref, with_faults(_options(markers), [MissingMarker("M3"),
                        MissingMarker("M4"), MissingMarker("M5")]), 2)  # fmt: skip
    for r in two:
        codes = [(e.code, e.state) for e in r.estimator.integrity_events if e.run == r.run]
        assert ("marker-not-detected", NavState.DEGRADED) in codes
        assert r.estimator.integrity_summary(r.run)["worst"] == "degraded", codes
    for r in three:
        assert r.estimator.integrity_summary(r.run)["worst"] == "lost"


def test_assess_run_recomputes_from_the_truth(routes):
    ref, markers = routes["path2"]
    case = next(c for c in fault_set(ref, markers) if c.name == "marker 10 cm lateral")
    runs, outcomes = _run(routes, "path2", case, trials=2)
    for r, o in zip(runs, outcomes, strict=True):
        sim = r.simulation
        err = np.hypot(sim.x_true[0] - sim.x_est[0], sim.y_true[0] - sim.y_est[0])
        assert o.max_error_m == pytest.approx(err.max())
        assert o.lost == (err.max() > 0.5)
        # the onset is the chair's first pass over the faulty marker (its ruler crossing)
        m = next(m for m in r.estimator.sensor.markers if m.name == markers[case.marker].name)
        d = r.estimator.ruler.offset
        ell = (
            (m.x - sim.x_true[0]) * np.cos(sim.theta_true[0])
            + (m.y - sim.y_true[0]) * np.sin(sim.theta_true[0])
            - d
        )
        k = int(np.flatnonzero((ell[:-1] > 0) & (ell[1:] <= 0))[0]) + 1
        assert o.onset_s == pytest.approx(sim.t[k] - sim.t[0])


def test_the_plausible_variation_is_validated():
    from smc.variation import TrialVariation

    with pytest.raises(ValueError, match="radius_std must be >= 0"):
        TrialVariation(radius_std=-0.1)
    assert not TrialVariation().active and TrialVariation.plausible().active
    assert dataclasses.replace(TrialVariation(), command_jitter=0.005).active


def test_a_report_is_a_decision_that_itself_degrades(routes):
    """An event made while the chair is already degraded carries that state; only an
    event whose own level is degraded (or lost) reports a fault."""
    from smc.integrity import IntegrityEvent, NavState

    ref, markers = routes["path2"]
    case = next(c for c in fault_set(ref, markers) if c.name == "none")
    (run,), (before,) = _run(routes, "path2", case, trials=1)
    assert before.reported_s is None  # this run's navigation stayed ok
    ekf, t0 = run.estimator, float(run.simulation.t[0])
    note = IntegrityEvent(t0 + 5.0, run.run, NavState.DEGRADED, "rate-alarm", "x",
                          level=NavState.OK)  # fmt: skip
    ekf._nav_events.append(note)
    assert ekf.integrity_summary(run.run)["events"][-1]["level"] == "ok"
    assert assess_run(run, case).reported_s is None  # a note, not a report
    ekf._nav_events.append(dataclasses.replace(note, t=t0 + 6.0, level=NavState.DEGRADED))
    assert assess_run(run, case).reported_s == pytest.approx(6.0)


def _first_report(run):
    return next(e for e in run.estimator.integrity_events
                if e.run == run.run and e.level is not NavState.OK)  # fmt: skip


def _poses(run, t, upto):
    """The chair's estimated poses after each of its detections up to ``t`` (or after)."""
    log = run.estimator.log
    return log.pose_after[(log.run == run.run) & ((log.t <= t + 1e-9) == upto)]


@pytest.fixture(scope="module")
def random9():
    return _benchmark_route(9)  # the third with ≥ 5 markers


def test_a_suspected_gyro_change_degrades_without_re_estimating(random9):
    """random 9, gyro bias step + track width 5 %, seed 1 (the held-out run): runs 1 and 2
    fix M4 after the onset and M5 at d² 8.0 and 10.6; the gyro-change GLR there is 9.5
    and 10.3 with the encoders agreeing (z ≥ 2), below the re-estimate's 10.8, and M6
    showed the fault — one marker late. A GLR above χ²₁(1 − 1e-2) = 6.63 now degrades
    at M5 (``gyro-suspect``) without re-estimating: the estimate up to and at that
    detection is the one without the rule; only the gyro's bias and scale variances
    grow (they change what comes later)."""
    ref, markers = random9
    case = next(c for c in fault_set(ref, markers) if c.name == "bias + track 5 %")
    opts = with_faults(_options(markers, seed=1), case.faults)
    now = track_batch(ref, opts, 4)[1:3]  # the benchmark's batch of 4
    for run in now:
        o = assess_run(run, case)
        assert o.detected and o.markers_to_report == 2, o.as_dict()
        first = _first_report(run)
        assert first.code == "gyro-suspect" and "encoders agree" in first.reason
    off = EKFParameters(integrity=IntegrityParameters(suspect_alpha=1e-3))  # = gyro_alpha
    before = track_batch(ref, with_faults(_options(markers, seed=1, params=off), case.faults), 4)
    for run, old in zip(now, before[1:3], strict=True):
        assert assess_run(old, case).markers_to_report == 3  # late without the suspicion
        t = _first_report(run).t
        assert np.array_equal(_poses(run, t, True), _poses(old, t, True))  # not re-estimated
        after, after_old = _poses(run, t, False), _poses(old, t, False)
        assert after.size and after_old.size
        # the widened variances change what comes later
        assert after.shape != after_old.shape or not np.array_equal(after, after_old)
        assert "bias and scale widened" in _first_report(run).reason


@pytest.fixture(scope="module")
def random5():
    return _benchmark_route(5)


def test_a_bad_fix_after_a_rate_alarm_degrades(random5):
    """random 5, right wheel radius step −2 %, seed 1, run 0 (the held-out run): the
    heading-rate monitor alarms after the step (gyro and encoders disagree), M5's fix is
    accepted at d² 9.3 and neither the gyro change (the encoders disagree with the
    wrong sign: they are the faulty ones) nor the encoder branch explains it; M6 was
    refused, one marker late. A fix that fits badly (d² > 5.99) after an alarm since the
    last fix now degrades at M5 (``heading-disagreement``)."""
    ref, markers = random5
    case = next(c for c in fault_set(ref, markers) if c.name == "radius step −2 % right")
    run = track_batch(ref, with_faults(_options(markers, seed=1), case.faults), 4)[0]
    o = assess_run(run, case)
    assert o.detected and o.markers_to_report == 2, o.as_dict()
    first = _first_report(run)
    assert first.code == "heading-disagreement" and "wheel radii widened by 2%" in first.reason
    events = run.estimator.integrity_events
    assert any(e.code == "rate-alarm" and e.run == 0 and e.t < first.t for e in events)
    off = EKFParameters(integrity=IntegrityParameters(heading_disagreement=False))
    opts = with_faults(_options(markers, seed=1, params=off), case.faults)
    old = track_batch(ref, opts, 4)[0]
    assert assess_run(old, case).markers_to_report == 3
    assert _first_report(old).code == "marker-inconsistent"


def test_a_rate_alarm_answered_by_a_fix_that_fits_is_not_held_against_a_later_one(random5):
    """random 5, gyro scale −2 %, seed 0, run 0: the heading-rate monitor alarms at 27.35 s,
    M5's fix at 28.35 s fits (d² 3.0) and M6's comes in at d² 6.9. The alarm was answered
    by M5: the navigation stays ok (held against M6, it flagged this run)."""
    ref, markers = random5
    case = next(c for c in fault_set(ref, markers) if c.name == "gyro scale −2 %")
    run = track_batch(ref, with_faults(_options(markers), case.faults), 4)[0]
    events = [e for e in run.estimator.integrity_events if e.run == 0]
    alarm = next(e for e in events if e.code == "rate-alarm")
    log = run.estimator.log
    fixes = (log.run == 0) & log.accepted & (log.t > alarm.t)
    level = run.estimator.params.integrity.gyro_test_level
    assert log.d2[fixes][0] < level < log.d2[fixes][1]  # fits, then fits badly
    assert all(e.level is NavState.OK for e in events)


def test_a_heading_disagreement_widens_the_wheel_calibration(random4):
    """random 4, right wheel radius step −2 %, seed 2, runs 0 and 2: a heading
    disagreement degrades at M4 (20.8 s) and the chair stays within 0.1 m. Unless the
    wheel calibration is widened by the change it suspects, M5 is refused (d² 17–25) and
    the chair, already degraded, is declared lost: a failed run for a chair that was
    fine. Widened by 2 % per wheel, M5's fix is taken and the navigation is degraded,
    not lost."""
    ref, markers = random4
    case = next(c for c in fault_set(ref, markers) if c.name == "radius step −2 % right")
    runs = track_batch(ref, with_faults(_options(markers, seed=2), case.faults), 4)
    narrow = EKFParameters(integrity=IntegrityParameters(wheel_step=1e-9))
    before = track_batch(ref, with_faults(_options(markers, seed=2, params=narrow), case.faults), 4)
    for k in (0, 2):
        assert _first_report(runs[k]).code == "heading-disagreement"
        assert _first_report(before[k]).code == "heading-disagreement"
        now, old = assess_run(runs[k], case), assess_run(before[k], case)
        assert now.bounded and now.worst_state == "degraded"
        assert old.bounded and old.worst_state == "lost"
