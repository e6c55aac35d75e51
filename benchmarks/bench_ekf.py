"""The marker EKF under the chair's faults (issue 11 item 5): accuracy table.

For path1 and path2 with their bundled markers and the realistic chair
(:meth:`smc.plant.PlantParameters.realistic`: typical geometry errors, 2 % random slip,
rough floor, latency 1), each fault case — none, +2 % right wheel radius, +2 % both
radii, 5 % slip bursts (0.1 per s per wheel, 0.5 s) — is tracked ``--trials`` times as
one batch (seed ``--seed``) with three estimators:

* ``old``: the 3-state filter of the previous round (``calibrate=False``, no retraction);
* ``default``: :class:`smc.ekf_parameters.EKFParameters` defaults (online calibration, retraction);
* ``previous``: the default with the previous round's calibration priors (independent
  3 % on δ_R, δ_L and δ_T; the default has std(δ_R − δ_L) = 1.5 % and δ_T 1.5 %);
* ``perfect fix``: a bound no marker filter can beat — at every true marker detection the
  estimate is set to the true pose, and between markers it dead-reckons with the chair's
  true radii and track (only the slip stays unknown, which no encoder sees);
* ``oracle 1st``: the same, but with the nominal radii and track until the first true
  detection (no marker filter can know the geometry before its first marker): a run it
  loses is lost for want of detections (the ruler missed the first marker), not by the
  filter;
* ``gyro``: the default filter with a yaw gyro (:class:`smc.gyro.YawGyro` defaults) for
  the heading, its bias and scale as states — the two bounds above are bounds for the
  encoders' heading only;
* ``gyro σ_b×1``: the same with the bias prior at the gyro's own ``bias_std`` instead of
  twice it (``EKFParameters.gyro_bias_std``).

Per case and estimator it prints the max ‖true − estimate‖ over each run (median, max),
the runs above 0.15 m and above 0.5 m (lost: beyond the ruler's half-length markers are
no longer seen), how many of the lost runs had a marker missed by the ruler (``miss``),
the longest run of consecutive rejected true markers, and for the calibrating filter
the final δ_R − δ_L (median). Then A–L (53 m, markers every 5 m) with false markers at
0.05 (default) and 1 per metre: ``old``, ``previous``, ``default`` and ``gyro``,
``--al-trials`` runs for the seeds ``--seed`` + 1 and + 2.

``--random-routes N`` instead tracks N random routes (:func:`waypoints.generate.random_route`,
3–8 waypoints; route k seeded k) planned with the default limits, markers every 5 m
along the planned path (a random lateral offset within ±0.1 m per route), each fault
case 4 runs, ``default`` against ``gyro``: runs above 0.15 m, lost, and of those how
many had a ruler miss.

``--faults`` (issue 24) instead runs the whole fault set of
:func:`smc.faults.fault_set` — the tuned faults, a 5 % track-width error, gyro bias steps
(±0.5 °/s) and scale steps (+5 %, −2 %) at mid-route, a marker displaced 5 and 10 cm
sideways and 10 cm along the path, a missing marker, a −2 % right-radius step, and ten
pairs — on path1, path2 and the first ``--fault-routes`` random routes with at least 5
markers, ``--trials`` runs each (seed ``--seed``), with the gyro-aided filter and its
integrity monitor (``--no-gyro``: the encoders-only filter; ``--no-integrity``: the
monitor off, the baseline). Each run is judged by :func:`smc.faults.assess_run`:
*bounded* (true error ≤ 0.15 m from the third fix on and never beyond 0.5 m) or
*detected* (the navigation left ``ok`` within 2 true detections of the onset), else
*late* (reported later) or *neither*. Per fault it prints the runs above 0.15 m after
the third fix, those beyond 0.5 m, those in the lost state, those beyond 0.5 m *not* in
the lost state, the four categories, the largest error and which target the fault meets.

``--flags N`` (issue 24, the price of the monitor) runs the fault set's first five rows —
no fault, the three tuned faults, the track-width error: a chair that should stay ``ok``
— on the N random routes past the first four of ``--faults`` (``--trials`` runs each,
seed ``--seed``) and prints how many runs were flagged (worst state not ``ok``), by the
code of the first decision that degraded them, and how many were lost.

Usage::

    python benchmarks/bench_ekf.py [--trials 10] [--seed 0] [--al-trials 6] [--json rows.json]
    python benchmarks/bench_ekf.py --seeds 6     # seeds 0-5 pooled into one table
    python benchmarks/bench_ekf.py --random-routes 30
    python benchmarks/bench_ekf.py --faults --trials 8 --fault-routes 4 [--json rows.json]
    python benchmarks/bench_ekf.py --flags 12 --trials 4 --seed 1
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np

import comfort_planner
from smc.ekf import MarkerEKF
from smc.ekf_parameters import EKFParameters
from smc.gyro import YawGyro
from smc.msr import FALSE_MARKER, MagneticRuler, place_markers
from smc.navigation import NavigationMode, with_navigation
from smc.odometry import arc_step
from smc.plant import OdometryErrors, PlantParameters
from smc.reference import Reference
from smc.track import TrackOptions, track_batch
from waypoints import bundled, load_markers

TYPICAL = OdometryErrors.typical()
CASES = {
    "none (typical chair)": TYPICAL,
    "+2 % right radius": dataclasses.replace(TYPICAL, wheel_radius_right=0.02),
    "+2 % both radii": dataclasses.replace(
        TYPICAL, wheel_radius_right=0.02, wheel_radius_left=0.02
    ),
    "5 % slip bursts": dataclasses.replace(
        TYPICAL, slip_burst_rate=0.1, slip_burst=0.05, slip_burst_duration=0.5
    ),
}
OLD = EKFParameters(calibrate=False, retract_window=0.0)
PREVIOUS = EKFParameters(radius_difference_std=0.03 * 2**0.5, calibration_std=(0.03,) * 3)
GYRO_DATASHEET = EKFParameters(gyro_bias_std=YawGyro().bias_std)


class PerfectFix(MarkerEKF):
    """The bound: the true pose at every true detection, the true geometry between."""

    def __init__(self, *args, errors: OdometryErrors, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._err = errors

    def reset(self, pose0) -> None:
        super().reset(pose0)
        self._hits = np.zeros(np.asarray(pose0).shape[0], dtype=int)

    def _knows_geometry(self):
        """Whether each chair dead-reckons with its true radii and track (always)."""
        return True

    def predict(self, d_right, d_left) -> None:
        e, known = self._err, self._knows_geometry()
        d_r = np.asarray(d_right) * (1 + np.where(known, e.wheel_radius_right, 0.0))
        d_l = np.asarray(d_left) * (1 + np.where(known, e.wheel_radius_left, 0.0))
        lt = self.track_m * (1 + np.where(known, e.track_width, 0.0))
        x, y, t = arc_step(
            self._x[:, 0], self._x[:, 1], self._x[:, 2], 0.5 * (d_r + d_l), (d_r - d_l) / lt
        )
        self._x = self._x.copy()
        self._x[:, 0], self._x[:, 1], self._x[:, 2] = x, y, t

    def observe(self, t, true_pose, rng) -> None:
        if self._rng is None:
            self._rng = rng.spawn(1)[0]
        reading = self.sensor.sense(t, true_pose, self._rng)
        hit = (reading.valid & (reading.truth != FALSE_MARKER)).any(axis=1)
        self._x[hit, :3] = true_pose[hit]
        self._hits = self._hits + hit


class FirstFixOracle(PerfectFix):
    """:class:`PerfectFix` with the nominal geometry until the first true detection."""

    def _knows_geometry(self):
        return self._hits > 0


def longest_true_rejection_run(log, run: int) -> int:
    """Longest run of consecutive rejected true-marker detections of one chair."""
    sel = (log.run == run) & ~log.is_false
    best = cur = 0
    for ok in log.accepted[sel]:
        cur = 0 if ok else cur + 1
        best = max(best, cur)
    return best


def _plan(name: str):
    traj = comfort_planner.plan(bundled(f"{name}.csv"), comfort_planner.Limits())
    ref = Reference.from_trajectory(traj, dt=0.01)
    if name == "AL":
        return ref, place_markers(traj.path, 5.0)
    return ref, load_markers(bundled(f"{name}_markers.csv"))


def _runs(ref, markers, errors, estimator, trials, seed, false_rate=None):
    plant = PlantParameters.realistic(errors)
    ruler = MagneticRuler() if false_rate is None else MagneticRuler(false_rate=false_rate)
    if estimator in ("perfect fix", "oracle 1st"):
        cls = PerfectFix if estimator == "perfect fix" else FirstFixOracle

        def nav(p):
            return cls(markers, ruler, track_m=p.wheelchair.track_m, errors=errors)

        opts = TrackOptions(plant=plant, seed=seed, estimator=nav)
    else:
        params = {"old": OLD, "previous": PREVIOUS, "gyro σ_b×1": GYRO_DATASHEET}.get(
            estimator, EKFParameters()
        )
        gyro = YawGyro() if estimator.startswith("gyro") else None
        opts = with_navigation(
            TrackOptions(plant=plant, seed=seed), NavigationMode.MARKERS, markers,
            ruler=ruler, params=params, gyro=gyro,
        )  # fmt: skip
    t0 = time.process_time()
    res = track_batch(ref, opts, trials)
    cpu = time.process_time() - t0
    err = np.array([r.estimation.max_position for r in res])
    log = res[0].estimator.log
    row = {
        "median_m": float(np.median(err)),
        "max_m": float(err.max()),
        "above_0.15": int(np.sum(err > 0.15)),
        "lost_0.5": int(np.sum(err > 0.5)),
        # lost runs in which the ruler missed a marker that passed under the bar
        "lost_with_miss": int(np.sum((err > 0.5) & (res[0].estimator.sensor.missed > 0))),
        "above_with_miss": int(np.sum((err > 0.15) & (res[0].estimator.sensor.missed > 0))),
        "trials": trials,
        "cpu_s": cpu,
    }
    if estimator not in ("perfect fix", "oracle 1st"):
        row["max_true_rejections_in_a_row"] = max(
            longest_true_rejection_run(log, b) for b in range(trials)
        )
        fa = log.accepted & log.is_false & ~log.retracted
        row["false_kept"] = int(fa.sum())
        row["false_total"] = int(log.is_false.sum())
        cal = res[0].estimator.calibration
        if cal is not None:
            row["dR_minus_dL"] = float(np.median(cal[:, 0] - cal[:, 1]))
    return row


ESTIMATORS = ("old", "previous", "default", "perfect fix", "oracle 1st", "gyro", "gyro σ_b×1")


def _path_rows(trials: int, seed: int, echo: bool) -> list[dict]:
    rows = []
    for path in ("path1", "path2"):
        ref, markers = _plan(path)
        for case, errors in CASES.items():
            for est in ESTIMATORS:
                r = _runs(ref, markers, errors, est, trials, seed)
                rows.append({"path": path, "case": case, "estimator": est, "seed": seed, **r})
                if echo:
                    rej = r.get("max_true_rejections_in_a_row", "")
                    cal = f"{r['dR_minus_dL']:.4f}" if "dR_minus_dL" in r else ""
                    print(
                        f"{path:6} {case:22} {est:12} {r['median_m']:7.3f} {r['max_m']:7.3f} "
                        f"{r['above_0.15']:>6} {r['lost_0.5']:>5} {r['lost_with_miss']:>4} "
                        f"{rej!s:>4} {cal:>7}",
                        flush=True,
                    )
    return rows


def _al_rows(trials: int, seeds, echo: bool) -> list[dict]:
    ref, markers = _plan("AL")
    rows = []
    for fr in (0.05, 1.0):
        for seed in seeds:
            for est in ("old", "previous", "default", "gyro"):
                r = _runs(ref, markers, TYPICAL, est, trials, seed, false_rate=fr)
                rows.append({"path": "AL", "false_rate": fr, "seed": seed, "estimator": est, **r})
                if echo:
                    print(
                        f"false {fr:4}/m seed {seed} {est:8} median {r['median_m']:.3f} m "
                        f"max {r['max_m']:.2f} m, >0.5 m: {r['lost_0.5']}, false kept "
                        f"{r['false_kept']}/{r['false_total']}, true rejected in a row "
                        f"{r['max_true_rejections_in_a_row']}",
                        flush=True,
                    )
    return rows


def _pooled(rows: list[dict]) -> None:
    """Lost runs (with a ruler miss), runs above 0.15 m, median and range of the
    per-seed medians, largest max — per (path, case, estimator) over all seeds."""
    print(
        f"{'path':6} {'case':22} {'estimator':12} {'runs':>4} {'lost (miss)':>11} {'>0.15':>5}"
        "  median of seed medians (range)   max  rej"
    )
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        case = r.get("case") or f"false {r['false_rate']}/m"
        groups.setdefault((r["path"], case, r["estimator"]), []).append(r)
    for (path, case, est), rs in groups.items():
        meds = np.array([r["median_m"] for r in rs])
        lost = sum(r["lost_0.5"] for r in rs)
        miss = sum(r["lost_with_miss"] for r in rs)
        print(
            f"{path:6} {case:22} {est:12} {sum(r['trials'] for r in rs):>4} "
            f"{lost:>5} ({miss}){'':>4} {sum(r['above_0.15'] for r in rs):>5}  "
            f"{np.median(meds):.3f} ({meds.min():.3f}-{meds.max():.3f})"
            f"{max(r['max_m'] for r in rs):>10.2f}"
            f"{max(r.get('max_true_rejections_in_a_row', -1) for r in rs):>5}",
            flush=True,
        )


def _random_route_rows(n_routes: int) -> list[dict]:
    """Default and gyro filters on random planned routes (module notes)."""
    from waypoints.generate import random_route

    rows = []
    for seed in range(n_routes):
        traj = comfort_planner.plan(random_route(3 + seed % 6, seed), comfort_planner.Limits())
        ref = Reference.from_trajectory(traj, dt=0.01)
        lateral = float(np.random.default_rng(seed).uniform(-0.1, 0.1))
        markers = place_markers(traj.path, 5.0, lateral=lateral)
        for case, errors in CASES.items():
            for est in ("default", "gyro"):
                r = _runs(ref, markers, errors, est, 4, seed)
                rows.append({"path": f"random {seed}", "case": case, "estimator": est, **r})
    print(f"{n_routes} random routes, markers every 5 m, 4 runs per case; errors in m")
    print(f"{'case':22} {'estimator':8} {'runs':>4} {'>0.15 (miss)':>12} {'lost (miss)':>11}  max")
    for case in CASES:
        for est in ("default", "gyro"):
            rs = [r for r in rows if r["case"] == case and r["estimator"] == est]

            def total(key, rs=rs):
                return sum(r[key] for r in rs)

            print(
                f"{case:22} {est:8} {total('trials'):>4} "
                f"{total('above_0.15'):>5} ({total('above_with_miss')}){'':>4} "
                f"{total('lost_0.5'):>4} ({total('lost_with_miss')}){'':>4} "
                f"{max(r['max_m'] for r in rs):5.2f}",
                flush=True,
            )
    return rows


def _fault_routes(n_random: int) -> list[tuple[str, Reference, tuple]]:
    """path1, path2 and the first ``n_random`` random routes with ≥ 5 markers 5 m apart."""
    from waypoints.generate import random_route

    routes = [(name, *_plan(name)) for name in ("path1", "path2")]
    seed = 0
    while sum(name.startswith("random") for name, _, _ in routes) < n_random and seed < 200:
        traj = comfort_planner.plan(random_route(3 + seed % 6, seed), comfort_planner.Limits())
        lateral = float(np.random.default_rng(seed).uniform(-0.1, 0.1))
        markers = place_markers(traj.path, 5.0, lateral=lateral)
        if len(markers) >= 5:
            routes.append((f"random {seed}", Reference.from_trajectory(traj, dt=0.01), markers))
        seed += 1
    return routes


def _fault_rows(trials: int, seed: int, n_random: int, gyro: bool, integrity: bool) -> list[dict]:
    """The fault matrix (module notes): one row per route and fault case."""
    from smc.faults import assess_run, fault_set, with_faults

    params = EKFParameters() if integrity else EKFParameters(integrity=None)
    rows = []
    for name, ref, markers in _fault_routes(n_random):
        for case in fault_set(ref, markers):
            if case.needs_gyro and not gyro:
                continue
            opts = with_navigation(
                TrackOptions(plant=PlantParameters.realistic(), seed=seed),
                NavigationMode.MARKERS, markers, params=params,
                gyro=YawGyro() if gyro else None,
            )  # fmt: skip
            opts = with_faults(opts, case.faults)
            t0 = time.process_time()
            runs = track_batch(ref, opts, trials)
            cpu = time.process_time() - t0
            outcomes = [assess_run(r, case) for r in runs]
            rows.append({"route": name, "fault": case.name, "cpu_s": cpu, "trials": trials,
                         "outcomes": [o.as_dict() for o in outcomes]})  # fmt: skip
            print(f"  {name:10} {case.name:30} " + " ".join(o.category[0] for o in outcomes),
                  flush=True)  # fmt: skip
    return rows


def _flag_rows(trials: int, seed: int, n_routes: int) -> list[dict]:
    """The first five rows of the fault set on the random routes past the first four
    (module notes, ``--flags``): flagged runs and the decision that flagged each."""
    from smc.faults import fault_set, with_faults

    rows, codes = [], {}
    for name, ref, markers in _fault_routes(4 + n_routes)[6:]:
        for case in fault_set(ref, markers)[:5]:
            opts = with_navigation(
                TrackOptions(plant=PlantParameters.realistic(), seed=seed),
                NavigationMode.MARKERS, markers, params=EKFParameters(), gyro=YawGyro(),
            )  # fmt: skip
            for r in track_batch(ref, with_faults(opts, case.faults), trials):
                s = r.estimator.integrity_summary(r.run)
                first = next((e for e in s["events"] if e["level"] != "ok"), None)
                code = None if first is None else first["code"]
                if code is not None:
                    codes[code] = codes.get(code, 0) + 1
                why = None if first is None else first["reason"]
                rows.append({"route": name, "fault": case.name, "run": r.run,
                             "worst_state": s["worst"], "first_code": code,
                             "first_reason": why})  # fmt: skip
                if code is not None:
                    print(f"  {name:10} {case.name:22} run {r.run}: {s['worst']:8} {code}",
                          flush=True)  # fmt: skip
    flagged = sum(r["worst_state"] != "ok" for r in rows)
    lost = sum(r["worst_state"] == "lost" for r in rows)
    routes = sorted({r["route"] for r in rows}, key=lambda n: int(n.split()[1]))
    print(f"routes: {', '.join(routes)}")
    print(f"flagged {flagged} of {len(rows)} runs, lost {lost}; first degrading decision: "
          + ", ".join(f"{c} {k}" for c, k in codes.items()))  # fmt: skip
    return rows


def _fault_table(rows: list[dict]) -> None:
    """Pooled over the routes, per fault (module notes)."""
    print(
        f"{'fault':30} {'runs':>4} {'>0.15':>5} {'>0.5':>4} {'lost st':>7} {'>0.5 not lost':>13} "
        f"{'bounded':>7} {'detected':>8} {'late':>4} {'neither':>7} {'max m':>6}  target"
    )
    faults = list(dict.fromkeys(r["fault"] for r in rows))
    for fault in faults:
        out = [o for r in rows if r["fault"] == fault for o in r["outcomes"]]
        cat = [o["category"] for o in out]
        n = len(out)
        above = sum(o["error_after_third_fix_m"] > 0.15 for o in out)
        lost = sum(o["lost"] for o in out)
        lost_state = sum(o["worst_state"] == "lost" for o in out)
        unflagged = sum(o["lost"] and o["worst_state"] != "lost" for o in out)
        miss = cat.count("late") + cat.count("neither")
        if cat.count("bounded") == n:
            target = "bounded"
        elif miss == 0:
            target = "bounded or detected"
        else:
            target = f"neither in {miss} of {n}"
        print(
            f"{fault:30} {n:>4} {above:>5} {lost:>4} {lost_state:>7} {unflagged:>13} "
            f"{cat.count('bounded'):>7} {cat.count('detected'):>8} {cat.count('late'):>4} "
            f"{cat.count('neither'):>7} {max(o['max_error_m'] for o in out):6.2f}  {target}",
            flush=True,
        )
    cpu = sum(r["cpu_s"] for r in rows)
    print(f"tracking CPU {cpu:.0f} s for {sum(r['trials'] for r in rows)} runs")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--seeds", type=int, default=None,
        help="pool seeds 0..N-1 (A-L: seeds 1..N+1 once each) and print one table",
    )  # fmt: skip
    ap.add_argument("--al-trials", type=int, default=6)
    ap.add_argument("--random-routes", type=int, default=None, metavar="N")
    ap.add_argument("--json", default=None)
    ap.add_argument("--faults", action="store_true", help="the issue-24 fault matrix")
    ap.add_argument("--fault-routes", type=int, default=4, metavar="N",
                    help="random routes (>= 5 markers) beside path1 and path2 (4)")  # fmt: skip
    ap.add_argument("--no-gyro", action="store_true", help="--faults: encoders-only filter")
    ap.add_argument("--no-integrity", action="store_true", help="--faults: monitor off")
    ap.add_argument("--flags", type=int, default=None, metavar="N",
                    help="fault-free and tuned-fault runs flagged on N more routes")  # fmt: skip
    args = ap.parse_args()
    if args.flags is not None:
        if args.trials < 1 or args.flags < 1:
            raise SystemExit("bench_ekf: --trials and --flags must be >= 1")
        print(f"flags: the fault set's first five rows, {args.trials} runs each (seed "
              f"{args.seed}), on {args.flags} random routes past the first four")  # fmt: skip
        rows = _flag_rows(args.trials, args.seed, args.flags)
    elif args.faults:
        if args.trials < 1 or args.fault_routes < 0:
            raise SystemExit("bench_ekf: --trials must be >= 1 and --fault-routes >= 0")
        what = "encoders only" if args.no_gyro else "gyro-aided"
        print(
            f"fault matrix: {args.trials} runs per route and fault (seed {args.seed}), "
            f"{what} filter, integrity {'off' if args.no_integrity else 'on'}; "
            "b bounded, d detected, l late, n neither"
        )
        rows = _fault_rows(
            args.trials, args.seed, args.fault_routes, not args.no_gyro, not args.no_integrity
        )
        _fault_table(rows)
    elif args.random_routes is not None:
        if args.random_routes < 1:
            raise SystemExit("bench_ekf: --random-routes must be >= 1")
        rows = _random_route_rows(args.random_routes)
    elif args.seeds is not None:
        if args.seeds < 1:
            raise SystemExit("bench_ekf: --seeds must be >= 1")
        print(
            f"{args.trials} trials per case and seed, seeds 0-{args.seeds - 1} pooled "
            f"(A-L: {args.al_trials} trials, seeds 1-{args.seeds + 1}); errors in m"
        )
        rows = [r for s in range(args.seeds) for r in _path_rows(args.trials, s, False)]
        rows += _al_rows(args.al_trials, range(1, args.seeds + 2), False)
        _pooled(rows)
    else:
        print(f"{args.trials} trials per case, one batch, seed {args.seed}; errors in m")
        print(
            f"{'path':6} {'case':22} {'estimator':12} {'median':>7} {'max':>7} {'>0.15':>6} "
            f"{'>0.5':>5} {'miss':>4} {'rej':>4} {'dR-dL':>7}"
        )
        rows = _path_rows(args.trials, args.seed, True)
        print(f"\nA-L, markers every 5 m, typical chair, {args.al_trials} trials per seed")
        rows += _al_rows(args.al_trials, (args.seed + 1, args.seed + 2), True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
