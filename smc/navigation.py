"""Navigation modes and repeated trials, as in the paper's §4 (Tables 2 and 3).

* :class:`NavigationMode` — dead reckoning (``ODOMETRY``, Table 2) or the EKF fusing
  odometry with magnetic markers (``MARKERS``, Table 3);
* :class:`MarkerNavigation` — the estimator factory for
  :attr:`smc.track.TrackOptions.estimator`; :func:`with_navigation` sets a mode on
  options;
* :func:`run_trials` — N trials as one vectorised batch (:func:`~smc.track.track_batch`)
  (the paper made three trials per path) and tabulate Table 3's columns per trial and
  their average, plus the true pose error the simulation knows;
* :data:`PAPER_TABLE2`, :data:`PAPER_TABLE3` — the paper's measured rows, to compare.

>>> opts = with_navigation(TrackOptions(), NavigationMode.MARKERS, markers)  # doctest: +SKIP
>>> print(run_trials(reference, opts, trials=3, seed=0).table("Path 1"))  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from smc.ekf import MarkerEKF
from smc.ekf_parameters import EKFParameters
from smc.gyro import GyroBiasStep, GyroScaleStep, YawGyro
from smc.integrity import NavState
from smc.metrics import SegmentTrackedComfort
from smc.msr import MagneticRuler
from smc.plant import PlantParameters
from smc.reference import Reference
from smc.track import TrackOptions, TrackResult, track_batch
from smc.verdict import NavigationStatus, TrackThresholds, TrackVerdict
from waypoints import Marker

__all__ = [
    "NavigationMode",
    "MarkerNavigation",
    "with_navigation",
    "MARKERS_ERROR_AFTER_SETTLING_M",
    "TrialsResult",
    "run_trials",
    "TABLE3_COLUMNS",
    "TRUTH_COLUMNS",
    "PAPER_TABLE2",
    "PAPER_TABLE3",
]


class NavigationMode(Enum):
    """How the chair estimates its pose."""

    #: Dead reckoning from the wheel encoders only (paper Table 2).
    ODOMETRY = "odometry"
    #: EKF fusing odometry with magnetic-marker detections (paper Table 3).
    MARKERS = "markers"


@dataclass(frozen=True)
class MarkerNavigation:
    """Estimator factory: ``MarkerNavigation(markers)(plant)`` is a :class:`MarkerEKF`.

    Parameters
    ----------
    markers : sequence of Marker
        The map, m.
    ruler : MagneticRuler
        The ruler (specification and simulated error rates).
    params : EKFParameters
        Filter noise model and gate.
    world : sequence of Marker, optional
        Markers actually on the floor, if they differ from the map.
    gyro : smc.gyro.YawGyro, optional
        A yaw-rate gyro fused for the heading (see :class:`~smc.ekf.MarkerEKF`).
    gyro_faults : tuple of GyroBiasStep or GyroScaleStep
        Faults of the simulated gyro (:func:`smc.faults.with_faults`); the filter is
        not told of them.
    """

    markers: tuple[Marker, ...]
    ruler: MagneticRuler = field(default_factory=MagneticRuler)
    params: EKFParameters = field(default_factory=EKFParameters)
    world: tuple[Marker, ...] | None = None
    gyro: YawGyro | None = None
    gyro_faults: tuple[GyroBiasStep | GyroScaleStep, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "markers", tuple(self.markers))
        if not self.markers:
            raise ValueError("marker navigation needs at least one marker")
        if self.gyro is not None and not self.params.calibrate:
            raise ValueError("a gyro needs the calibrating EKF (EKFParameters(calibrate=True))")
        if self.world is not None:
            object.__setattr__(self, "world", tuple(self.world))

    def __call__(self, plant: PlantParameters) -> MarkerEKF:
        """A fresh filter for the chair ``plant`` (its nominal track)."""
        return MarkerEKF(
            self.markers,
            self.ruler,
            self.params,
            track_m=plant.wheelchair.track_m,
            world=self.world,
            gyro=self.gyro,
            gyro_faults=self.gyro_faults,
        )


#: Least bound on the error after settling with marker navigation, m.
MARKERS_ERROR_AFTER_SETTLING_M = 0.15


def with_navigation(
    options: TrackOptions,
    mode: NavigationMode,
    markers: Sequence[Marker] | None = None,
    *,
    ruler: MagneticRuler | None = None,
    params: EKFParameters | None = None,
    gyro: YawGyro | None = None,
) -> TrackOptions:
    """``options`` with the estimator of ``mode`` (markers required for MARKERS).

    With markers the verdict's bound on the error after settling is raised to at least
    :data:`MARKERS_ERROR_AFTER_SETTLING_M` (0.15 m): each accepted fix moves the estimate
    — and with it the controller's error — by up to the estimation error (issue 11:
    true − estimate ≤ 0.15 m); measured on path2, jumps of up to 0.07 m.

    Parameters
    ----------
    options : smc.track.TrackOptions
        The options to extend.
    mode : NavigationMode
        Odometry only or markers (EKF).
    markers : sequence of waypoints.Marker, optional
        Marker positions, m (required for markers).
    ruler : smc.msr.MagneticRuler, optional
        The sensing ruler's model (default the RobChair's).
    params : smc.ekf_parameters.EKFParameters, optional
        EKF noise parameters (default values).
    gyro : smc.gyro.YawGyro, optional
        A yaw-rate gyro the EKF fuses for the heading (markers only; default none).
    """
    mode = NavigationMode(mode)
    if mode is NavigationMode.ODOMETRY:
        if gyro is not None:
            raise ValueError("a gyro is fused by the marker EKF only (navigation markers)")
        return dataclasses.replace(options, estimator=None)
    if not markers:
        raise ValueError("marker navigation needs a marker map")
    nav = MarkerNavigation(
        tuple(markers),
        MagneticRuler() if ruler is None else ruler,
        EKFParameters() if params is None else params,
        gyro=gyro,
    )
    th = options.thresholds
    th = dataclasses.replace(
        th, error_after_settling_m=max(th.error_after_settling_m, MARKERS_ERROR_AFTER_SETTLING_M)
    )
    return dataclasses.replace(options, estimator=nav, thresholds=th)


#: Table 3's columns (and Table 2's), in order: errors m, m, rad; accelerations m/s².
TABLE3_COLUMNS = (
    "max_xe", "rms_xe", "max_ye", "rms_ye", "max_theta_e", "rms_theta_e",
    "a_wx", "a_wy", "a_wz", "a_w",
)  # fmt: skip
#: Ground-truth columns: max ‖true − estimated position‖ and max true tracking error, m.
TRUTH_COLUMNS = ("max_position_error", "max_true_tracking_error")
_COUNT_COLUMNS = ("accepted", "rejected", "false_rejected", "false_total")


def _paper(rows):
    return tuple(dict(zip(TABLE3_COLUMNS, r, strict=True)) for r in rows)


#: Paper Table 2 (odometry navigation): trials I–III and the average per path.
PAPER_TABLE2 = {
    "path1": _paper([
        (0.0419, 0.0152, 0.0612, 0.0140, 0.2263, 0.0461, 0.2407, 0.2029, 0.0618, 0.4452),
        (0.0450, 0.0159, 0.0448, 0.0113, 0.1689, 0.0426, 0.2417, 0.2052, 0.0600, 0.4480),
        (0.0493, 0.0182, 0.0864, 0.0195, 0.2787, 0.0514, 0.2354, 0.1891, 0.0570, 0.4266),
        (0.0454, 0.0164, 0.0641, 0.0149, 0.2246, 0.0467, 0.2393, 0.1991, 0.0596, 0.4399),
    ]),
    "path2": _paper([
        (0.0581, 0.0245, 0.0614, 0.0190, 0.2935, 0.0769, 0.2696, 0.2356, 0.0564, 0.5045),
        (0.0498, 0.0232, 0.0560, 0.0181, 0.3775, 0.0783, 0.2710, 0.2149, 0.0531, 0.4872),
        (0.0492, 0.0211, 0.0406, 0.0137, 0.2171, 0.0649, 0.2777, 0.2246, 0.0572, 0.5034),
        (0.0524, 0.0229, 0.0527, 0.0169, 0.2960, 0.0734, 0.2728, 0.2250, 0.0556, 0.4984),
    ]),
}  # fmt: skip
#: Paper Table 3 (magnetic-markers navigation): trials I–III and the average per path.
PAPER_TABLE3 = {
    "path1": _paper([
        (0.2528, 0.0923, 0.2932, 0.0768, 0.3779, 0.0950, 0.2275, 0.2138, 0.0584, 0.4410),
        (0.2210, 0.0517, 0.1982, 0.0424, 0.2572, 0.0721, 0.2502, 0.2247, 0.0709, 0.4761),
        (0.2039, 0.0748, 0.1945, 0.0452, 0.2527, 0.0642, 0.2222, 0.1977, 0.0652, 0.4215),
        (0.2259, 0.0729, 0.2286, 0.0548, 0.2959, 0.0771, 0.2333, 0.2121, 0.0648, 0.4462),
    ]),
    "path2": _paper([
        (0.1626, 0.0586, 0.2222, 0.0626, 0.2299, 0.0698, 0.3071, 0.2234, 0.0518, 0.5342),
        (0.1647, 0.0511, 0.2390, 0.0687, 0.2585, 0.0758, 0.2892, 0.2447, 0.0565, 0.5334),
        (0.1849, 0.0515, 0.2739, 0.0685, 0.2982, 0.0814, 0.3023, 0.2416, 0.0753, 0.5470),
        (0.1707, 0.0537, 0.2450, 0.0666, 0.2622, 0.0757, 0.2995, 0.2366, 0.0612, 0.5382),
    ]),
}  # fmt: skip


def _row(result: TrackResult) -> dict:
    m = result.table_metrics
    row = {
        "seed": result.options.seed,
        "run": result.run,
        **{c: float(getattr(m, c)) for c in TABLE3_COLUMNS},
    }
    est = result.estimation
    row["max_position_error"] = float(est.max_position) if est is not None else float("nan")
    row["max_true_tracking_error"] = (
        float(est.max_true_tracking) if est is not None else float("nan")
    )
    nav = result.navigation_summary()
    det = nav.get("detections")
    if det is not None:
        row["accepted"] = det["accepted"]
        row["rejected"] = det["rejected"]
        row["false_rejected"] = det["false_rejected"]
        row["false_total"] = det["false_rejected"] + det["false_accepted"]
    st = result.truth_settling()  # settling on the truth as well (issue 24)
    row["settle_entry_s"] = st.entered_s
    row["settle_entry_true_s"] = st.entered_true_s
    row["true_error_after_settling_m"] = st.true_error_after_entry_m
    integ = nav.get("integrity")
    if integ is not None:  # the navigation state (issue 24): worst, when it first degraded
        row["navigation"] = integ["worst"]
        row["degraded_at_s"] = integ["degraded_at_s"]
    return row


@dataclass(frozen=True, eq=False)
class TrialsResult:
    """Repeated runs of one reference, one batch seeded S (one :class:`TrackResult` each).

    Attributes
    ----------
    results : tuple of TrackResult
        One per trial, in seed order.
    """

    results: tuple[TrackResult, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "results", tuple(self.results))
        if not self.results:
            raise ValueError("no trials")

    @property
    def mode(self) -> NavigationMode:
        """Navigation mode of the trials."""
        nav = self.results[0].navigation_summary()["mode"]
        return NavigationMode.MARKERS if nav == "markers" else NavigationMode.ODOMETRY

    def rows(self) -> list[dict]:
        """One dict per trial: ``seed``, :data:`TABLE3_COLUMNS` (over the whole run when
        there is no initial error, see :attr:`TrackResult.table_metrics`),
        :data:`TRUTH_COLUMNS` and, with markers, detection counts."""
        return [_row(r) for r in self.results]

    def average(self) -> dict:
        """Column means over the trials (counts are summed)."""
        rows = self.rows()
        out = {}
        for key in rows[0]:
            if key in ("seed", "run", "navigation", "degraded_at_s"):
                continue
            vals = [r[key] for r in rows]
            if any(v is None for v in vals):  # a time that never came: no mean
                out[key] = None
                continue
            out[key] = int(sum(vals)) if key in _COUNT_COLUMNS else float(np.mean(vals))
        out["trials"] = len(rows)
        if "navigation" in rows[0]:  # the worst state over the trials
            out["navigation"] = max((r["navigation"] for r in rows), key=NavState.from_label)
        return out

    def verdict(self, thresholds: TrackThresholds | None = None) -> TrackVerdict:
        """All trials against ``thresholds`` (default each trial's options): ok only if
        every trial is; the reasons name the trial and its seed.

        Parameters
        ----------
        thresholds : TrackThresholds, optional
            The pass criteria; default each trial's ``options.thresholds``.
        """
        verdicts = [r.verdict(thresholds) for r in self.results]
        checks = tuple(
            c.prefixed(f"trial {i + 1} (seed {r.options.seed}, run {r.run})")
            for i, (r, v) in enumerate(zip(self.results, verdicts, strict=True))
            for c in v.checks
        )
        nav = NavigationStatus.worst_of([v.navigation for v in verdicts])
        if nav.worst is not NavState.OK:  # name the trial in the flag
            i = next(i for i, v in enumerate(verdicts) if v.navigation is nav)
            nav = dataclasses.replace(nav, reason=f"trial {i + 1}: {nav.reason}")
        return TrackVerdict(checks=checks, thresholds=verdicts[0].thresholds, navigation=nav)

    @property
    def segments_worst(self) -> tuple[SegmentTrackedComfort, ...]:
        """Per segment, the trial with the largest tracked a_w (its
        :class:`~smc.metrics.SegmentTrackedComfort`)."""
        per_trial = [r.segments for r in self.results]
        return tuple(max(col, key=lambda s: s.a_w) for col in zip(*per_trial, strict=True))

    def report(self) -> dict:
        """``{"trials": [report_i, …], "average": {...}, "verdict": {...}}`` (plain
        JSON)."""
        reports = []
        for r, row in zip(self.results, self.rows(), strict=True):
            rep = r.report()
            rep["table_row"] = row
            reports.append(rep)
        return {
            "trials": reports,
            "average": self.average(),
            "segments_worst": [sg.as_dict() for sg in self.segments_worst],
            "verdict": self.verdict().as_dict(),
        }

    def table(self, title: str = "") -> str:
        """Text table: one line per trial and the average, Table 3's columns plus the
        true errors (and detections accepted/rejected with markers).

        Parameters
        ----------
        title : str
            Printed above the table.
        """
        markers = self.mode is NavigationMode.MARKERS
        head = (
            f"{'trial':>7} {'seed:run':>8} {'Max xe':>7} {'RMS xe':>7} {'Max ye':>7} {'RMS ye':>7} "
            f"{'Max θe':>7} {'RMS θe':>7} {'a_wx':>6} {'a_wy':>6} {'a_wz':>6} {'a_w':>6} "
            f"{'max|Δp|':>8} {'true err':>8}"
        )
        if markers:
            head += f" {'acc/rej':>8} {'false rej':>9} {'nav':>8}"
        units = (
            f"{'':>7} {'':>8} {'[m]':>7} {'[m]':>7} {'[m]':>7} {'[m]':>7} {'[rad]':>7} "
            f"{'[rad]':>7} {'[m/s²]':>6} {'[m/s²]':>6} {'[m/s²]':>6} {'[m/s²]':>6} "
            f"{'[m]':>8} {'[m]':>8}"
        )
        lines = [title] if title else []
        lines += [head, units]

        def fmt(label, seed, r):
            s = f"{label:>7} {seed:>8} " + " ".join(
                f"{r[c]:{6 if c.startswith('a_w') else 7}.4f}" for c in TABLE3_COLUMNS
            )
            s += f" {r['max_position_error']:8.4f} {r['max_true_tracking_error']:8.4f}"
            if markers:
                s += f" {str(r['accepted']) + '/' + str(r['rejected']):>8}"
                s += f" {str(r['false_rejected']) + '/' + str(r['false_total']):>9}"
                s += f" {r.get('navigation', ''):>8}"
            return s

        rows = self.rows()
        for i, r in enumerate(rows):
            lines.append(fmt(_roman(i + 1), f"{r['seed']}:{r['run']}", r))
        lines.append(fmt("average", "", self.average()))
        lines.append(
            "max|Δp|: max ‖true − estimated position‖; true err: max ‖(xe, ye)‖ of the true "
            "pose"
            + (
                "; acc/rej: detections; false rej: false markers rejected/all; nav: worst "
                "navigation state (smc.integrity)"
                if markers
                else ""
            )  # fmt: skip
        )
        worst = [sg for sg in self.segments_worst if sg.judged and sg.samples]
        if worst:
            w = max(worst, key=lambda sg: sg.a_w)
            over = sum(1 for sg in worst if not sg.ok)
            lines.append(
                f"tracked a_w per segment (worst trial each): worst {w.name} {w.a_w:.4f} m/s²"
                f" (planned {w.planned_a_w:.4f}); {over} of {len(worst)} judged segments "
                "above the bound"
            )
        lines.append(f"verdict: {self.verdict().describe()}")
        return "\n".join(lines)


def _roman(n: int) -> str:
    if not 0 < n < 40:
        return str(n)
    out = ""
    for value, sym in ((10, "X"), (9, "IX"), (5, "V"), (4, "IV"), (1, "I")):
        while n >= value:
            out += sym
            n -= value
    return out


def run_trials(
    reference: Reference,
    options: TrackOptions,
    trials: int = 3,
    seed: int | None = None,
) -> TrialsResult:
    """Track ``reference`` ``trials`` times as one vectorised batch
    (:func:`smc.track.track_batch`).

    Parameters
    ----------
    reference : Reference
        The trajectory.
    options : TrackOptions
        Controller, plant, estimator (navigation mode) …
    trials : int
        Number of trials (≥ 1); the paper made three per path.
    seed : int, optional
        Seed of the batch; default ``options.seed``. Trial i is column i of the batch
        (``result.run``), with its own random draws.

    Returns
    -------
    TrialsResult
    """
    if int(trials) != trials or trials < 1:
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    if seed is not None:
        options = dataclasses.replace(options, seed=int(seed))
    return TrialsResult(track_batch(reference, options, int(trials)))
