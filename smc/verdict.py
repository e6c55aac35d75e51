"""The tracker's verdict: thresholds a tracked run must meet, and what it met.

A verdict is a tuple of :class:`VerdictCheck` — each with its value, its limit and whether
it holds — so a report states every check, and a new check is one more entry. The checks
(:func:`judge_run`), on a run of one chair:

* **settling** — the controller's error ‖(xe, ye)‖ first falls below the settling band
  (5 cm) within ``settle_time_s``;
* **error after settling** — from that instant max |xe|, |ye| of the controller's error
  stay within ``error_after_settling_m``;
* **tracked a_w per segment** — eq. 15 of the chair's true accelerations (the plan's k)
  over every waypoint segment's planned window (:func:`smc.metrics.segment_tracked_comfort`)
  is at most the plan's a_w bound, **with no tolerance** unless one is given (and then
  the check says so). With an initial error, the segments that begin before the settling
  instant hold the recovery, not the plan's motion: they are shown, not judged. The
  bound applies to the unweighted eq.-15 value, the one the paper and the planner
  constrain (the Wd-weighted figures are reported beside it);
* **true footprint lateral excursion** — from the settling instant on, the *true*
  footprint sticks out sideways beyond the reference footprint by at most
  ``true_clearance_m`` (:func:`smc.metrics.footprint_lateral_excursion`). The default is
  the room a doorway leaves: ADA 2010 Standards §404.2.3 ask door openings for 32 in
  (815 mm) clear width at least, which leaves (0.815 − 0.68)/2 = 0.0675 m each side of
  the default 0.68 m footprint (:data:`DOORWAY_CLEARANCE_M`). Doors are the binding
  openings of an indoor route (A–L's I–J–K enters one); a corridor (§403.5.1, 36 in =
  915 mm) leaves 0.1175 m (:data:`CORRIDOR_CLEARANCE_M`). This check judges the chair,
  not its estimate: a dead-reckoning chair that drifts fails it honestly;
* **navigation not lost** — with the marker EKF's integrity monitor, the navigation was
  never *lost* (:class:`NavigationStatus`; the section below). Made only when a monitor
  ran: a run without one has nothing to judge it by.

Navigation integrity (issue 24)
-------------------------------
With the marker EKF's integrity monitor (:mod:`smc.integrity`) the verdict also carries
the run's navigation state (:class:`NavigationStatus`: ok / degraded / lost, when and
why). The decision:

* **lost** at any instant fails the run (one more reason, so ``track`` and
  ``plan --track`` exit 5): the chair did not know where it was, whatever the errors of
  the estimate say;
* **degraded** (and never lost) does not fail it — the monitor reacted, e.g. excluded
  a displaced marker or re-estimated the gyro, and the thresholds held — but the run is
  not a *clean* pass: :attr:`TrackVerdict.clean` is False, :meth:`TrackVerdict.describe`
  says ``ok, navigation DEGRADED at … s: reason``, the CLIs print that on stderr and the
  tables and campaign rows carry the state;
* a run without a monitor (odometry, or ``EKFParameters(integrity=None)``) is
  ``monitored = False``: its state reads ``ok`` because nothing judged it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from smc.integrity import NavState
from smc.metrics import SegmentTrackedComfort, footprint_lateral_excursion
from smc.simulation import SimulationResult

if TYPE_CHECKING:  # pragma: no cover - typing only
    from comfort_planner.verification.footprint import Footprint

__all__ = [
    "FromPlan",
    "FROM_PLAN",
    "NavigationStatus",
    "TrackThresholds",
    "TrackVerdict",
    "VerdictCheck",
    "judge_run",
    "PAPER_AW_MAX",
    "DEFAULT_FOOTPRINT_WIDTH_M",
    "DOORWAY_CLEAR_WIDTH_M",
    "CORRIDOR_CLEAR_WIDTH_M",
    "DOORWAY_CLEARANCE_M",
    "CORRIDOR_CLEARANCE_M",
    "NAVIGATION_CHECK",
]


class FromPlan(Enum):
    """Sentinel of an option whose value comes from the plan the reference came from."""

    #: Take the value from :attr:`smc.reference.Reference.plan` (else the paper's default).
    FROM_PLAN = "plan"


#: Take a limit from the plan (:class:`FromPlan`).
FROM_PLAN = FromPlan.FROM_PLAN

#: The paper's a_w bound, m/s² ("not uncomfortable", ISO 2631-1 Annex C): the bound a
#: reference without a plan is judged against unless told otherwise.
PAPER_AW_MAX = 0.31
#: Overall width of the default footprint, m (``verification.footprint.DEFAULT_FOOTPRINT``).
DEFAULT_FOOTPRINT_WIDTH_M = 0.68
#: ADA 2010 Standards §404.2.3: door openings 32 in (815 mm) clear width minimum.
DOORWAY_CLEAR_WIDTH_M = 0.815
#: ADA 2010 Standards §403.5.1: walking surfaces 36 in (915 mm) clear width minimum.
CORRIDOR_CLEAR_WIDTH_M = 0.915
#: Room each side of the default footprint in that doorway, m (0.0675).
DOORWAY_CLEARANCE_M = round(0.5 * (DOORWAY_CLEAR_WIDTH_M - DEFAULT_FOOTPRINT_WIDTH_M), 9)
#: Room each side of the default footprint in that corridor, m (0.1175).
CORRIDOR_CLEARANCE_M = round(0.5 * (CORRIDOR_CLEAR_WIDTH_M - DEFAULT_FOOTPRINT_WIDTH_M), 9)
#: Name of the navigation-integrity check (:meth:`NavigationStatus.check`).
NAVIGATION_CHECK = "navigation not lost"


@dataclass(frozen=True)
class TrackThresholds:
    """When a tracked run counts as outside its limits (``track`` and ``plan --track``
    exit 5); the checks are listed in the module notes.

    Parameters
    ----------
    settle_time_s : float
        Largest settling time, s (15, the reach requirement of the default SM-TT).
    error_after_settling_m : float
        Largest |xe| and |ye| of the controller's error after settling, m (0.065, the
        Table-2 acceptance bound).
    aw_max : float or None or FromPlan
        Bound on the tracked a_w of every judged segment, m/s²: :data:`FROM_PLAN`
        (default) takes the plan's ``Limits.aw_max`` from the reference
        (:attr:`smc.reference.Reference.plan`; :data:`PAPER_AW_MAX` = 0.31 without one);
        None = not checked.
    aw_tolerance : float
        Relative tolerance on ``aw_max`` (default 0: none). When above 0 the check's
        note says so. The tracked a_w exceeds the plan's by the closed loop's own
        accelerations (median +0.7 % per segment with the 5 ms reference feed, +8.7 % with
        the held 50 ms command, issue 21); closed-loop certification
        (:func:`comfort_planner.app.certification.certify_closed_loop`) plans for it
        instead of tolerating it.
    true_clearance_m : float or None
        Largest lateral excursion of the true footprint beyond the reference footprint
        after settling, m (default :data:`DOORWAY_CLEARANCE_M`, 0.0675); None = not
        checked.
    footprint : comfort_planner.verification.footprint.Footprint, optional
        The chair outline of that check (default ``DEFAULT_FOOTPRINT``, 1.10 × 0.68 m).
    """

    settle_time_s: float = 15.0
    error_after_settling_m: float = 0.065
    aw_max: float | None | FromPlan = FROM_PLAN
    aw_tolerance: float = 0.0
    true_clearance_m: float | None = DOORWAY_CLEARANCE_M
    footprint: Footprint | None = None

    def __post_init__(self) -> None:
        for name in ("settle_time_s", "error_after_settling_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        aw = self.aw_max
        if (
            aw is not None
            and aw is not FROM_PLAN
            and not (isinstance(aw, (int, float)) and math.isfinite(aw) and aw > 0.0)
        ):
            raise ValueError(
                f"aw_max must be a positive number, None or FROM_PLAN, got {self.aw_max!r}"
            )
        if not (math.isfinite(self.aw_tolerance) and self.aw_tolerance >= 0.0):
            raise ValueError(f"aw_tolerance must be >= 0, got {self.aw_tolerance!r}")
        c = self.true_clearance_m
        if c is not None and not (isinstance(c, (int, float)) and math.isfinite(c) and c > 0.0):
            raise ValueError(f"true_clearance_m must be a positive number or None, got {c!r}")

    def resolved_aw_max(self, plan_aw_max: float | None) -> float | None:
        """The a_w bound in m/s² (None: not checked), given the plan's (None if unknown).

        Parameters
        ----------
        plan_aw_max : float or None
            The plan's ``Limits.aw_max``, m/s², if the reference knows it.
        """
        if self.aw_max is FROM_PLAN:
            return PAPER_AW_MAX if plan_aw_max is None else float(plan_aw_max)
        return self.aw_max

    def as_dict(self) -> dict:
        """Plain-JSON form (``aw_max`` ``"plan"`` when taken from the plan)."""
        fp = self.footprint
        return {
            "settle_time_s": self.settle_time_s,
            "error_after_settling_m": self.error_after_settling_m,
            "aw_max": self.aw_max.value if self.aw_max is FROM_PLAN else self.aw_max,
            "aw_tolerance": self.aw_tolerance,
            "true_clearance_m": self.true_clearance_m,
            "footprint": None
            if fp is None
            else {
                "length_front_m": fp.length_front_m,
                "length_rear_m": fp.length_rear_m,
                "half_width_m": fp.half_width_m,
            },
        }


@dataclass(frozen=True)
class VerdictCheck:
    """One check of a verdict.

    Attributes
    ----------
    name : str
        What is checked, e.g. ``"settling"``.
    value : float or None
        The run's value (None when it has none, e.g. a run that never settles), in
        ``unit``.
    limit : float or None
        The largest value that passes, in ``unit``.
    ok : bool
        Whether the check holds.
    unit : str
        The unit of ``value`` and ``limit`` (``"s"``, ``"m"``, ``"m/s²"``).
    detail : str
        One line saying what was found (the verdict's reason when it fails).
    note : str
        Context: which segment, the tolerance applied, what was not judged.
    """

    name: str
    value: float | None
    limit: float | None
    ok: bool
    unit: str = ""
    detail: str = ""
    note: str = ""

    def as_dict(self) -> dict:
        """Plain-JSON form (one entry of the report's ``verdict.checks``)."""
        return {
            "name": self.name,
            "value": self.value,
            "limit": self.limit,
            "unit": self.unit,
            "ok": self.ok,
            "detail": self.detail,
            "note": self.note,
        }

    def prefixed(self, prefix: str) -> VerdictCheck:
        """The same check with ``prefix`` before its name and detail (a trial's).

        Parameters
        ----------
        prefix : str
            E.g. ``"trial 2 (seed 0, run 1)"``.
        """
        import dataclasses

        return dataclasses.replace(
            self, name=f"{prefix}: {self.name}", detail=f"{prefix}: {self.detail}"
        )


@dataclass(frozen=True)
class NavigationStatus:
    """The navigation-integrity part of a verdict (module notes).

    Attributes
    ----------
    monitored : bool
        Whether an integrity monitor ran (False: odometry, or the monitor off).
    worst : NavState
        The worst state of the run.
    final : NavState
        The state at the end of the run.
    degraded_at_s : float or None
        When the navigation first left ``ok``, s from the start (None if never).
    reason : str or None
        Why, one line (None if never).
    lost_at_s : float or None
        When it was first lost, s (None if never).
    lost_reason : str or None
        Why, one line.
    """

    monitored: bool = False
    worst: NavState = NavState.OK
    final: NavState = NavState.OK
    degraded_at_s: float | None = None
    reason: str | None = None
    lost_at_s: float | None = None
    lost_reason: str | None = None

    @classmethod
    def from_summary(cls, summary: dict | None) -> NavigationStatus:
        """From a :meth:`smc.ekf.MarkerEKF.integrity_summary` block (None: unmonitored).

        Parameters
        ----------
        summary : dict or None
            The ``integrity`` block of a run's navigation summary.
        """
        if summary is None:
            return cls()
        lost = next((e for e in summary["events"] if e["state"] == "lost"), None)
        return cls(
            monitored=True,
            worst=NavState.from_label(summary["worst"]),
            final=NavState.from_label(summary["state"]),
            degraded_at_s=summary["degraded_at_s"],
            reason=summary["first_reason"],
            lost_at_s=None if lost is None else float(lost["t_s"]),
            lost_reason=None if lost is None else lost["reason"],
        )

    @property
    def failure(self) -> str | None:
        """The verdict's reason when the navigation was lost (None otherwise)."""
        if self.worst is not NavState.LOST:
            return None
        return f"navigation lost at {self.lost_at_s:.2f} s: {self.lost_reason}"

    @property
    def flag(self) -> str | None:
        """One line when the navigation left ``ok`` at some instant (None otherwise): when
        and why it did, and when and why it was lost if it was."""
        if self.worst is NavState.OK:
            return None
        if self.worst is not NavState.LOST or self.lost_at_s is None:
            state = self.worst.label.upper()
            return f"navigation {state} at {self.degraded_at_s:.2f} s: {self.reason}"
        lost = f"LOST at {self.lost_at_s:.2f} s: {self.lost_reason}"
        if self.degraded_at_s is None or self.degraded_at_s >= self.lost_at_s:
            return f"navigation {lost}"
        return f"navigation degraded at {self.degraded_at_s:.2f} s: {self.reason}; {lost}"

    def as_dict(self) -> dict:
        """Plain-JSON form (the verdict's ``navigation``)."""
        return {
            "monitored": self.monitored,
            "state": self.worst.label,
            "final_state": self.final.label,
            "degraded_at_s": self.degraded_at_s,
            "reason": self.reason,
            "lost_at_s": self.lost_at_s,
            "lost_reason": self.lost_reason,
        }

    def check(self) -> VerdictCheck:
        """The verdict's ``"navigation not lost"`` check (fails when the navigation was
        lost at any instant; a degraded run passes it and carries the flag in its
        detail)."""
        lost = self.worst is NavState.LOST
        if lost:
            detail = self.failure
        elif self.worst is NavState.DEGRADED:
            detail = f"not lost; {self.flag}"
        else:
            detail = "navigation ok throughout"
        return VerdictCheck(
            NAVIGATION_CHECK, self.lost_at_s, None, not lost, "s" if lost else "", detail,
            f"integrity monitor; worst state {self.worst.label}, final {self.final.label}"
            + ("; degraded passes, flagged (not clean)" if self.worst is NavState.DEGRADED
               else ""),
        )  # fmt: skip

    @staticmethod
    def worst_of(statuses: list[NavigationStatus]) -> NavigationStatus:
        """The status with the worst state (the first of equals; unmonitored if empty).

        Parameters
        ----------
        statuses : list of NavigationStatus
            E.g. one per trial.
        """
        if not statuses:
            return NavigationStatus()
        return max(statuses, key=lambda s: (s.worst, -statuses.index(s)))


@dataclass(frozen=True)
class TrackVerdict:
    """Whether a tracked run holds its thresholds: every check with its value and limit.

    Attributes
    ----------
    checks : tuple of VerdictCheck
        Every check made, passed or not.
    thresholds : TrackThresholds
        What was checked.
    navigation : NavigationStatus
        The navigation integrity (module notes): lost fails its check (one of the
        ``reasons``), degraded makes the pass not :attr:`clean`.
    """

    checks: tuple[VerdictCheck, ...]
    thresholds: TrackThresholds
    navigation: NavigationStatus = field(default_factory=NavigationStatus)

    @property
    def clean(self) -> bool:
        """Passed, and the navigation never left ``ok``."""
        return self.ok and self.navigation.worst is NavState.OK

    @property
    def ok(self) -> bool:
        """True when every check passes."""
        return all(c.ok for c in self.checks)

    @property
    def reasons(self) -> tuple[str, ...]:
        """One line per failed check (empty when :attr:`ok`)."""
        return tuple(c.detail for c in self.checks if not c.ok)

    def check(self, name: str) -> VerdictCheck | None:
        """The check called ``name`` (None if it was not made).

        Parameters
        ----------
        name : str
            A check's name, e.g. ``"true footprint lateral excursion"``.
        """
        return next((c for c in self.checks if c.name == name), None)

    def as_dict(self) -> dict:
        """Plain-JSON form (the report's ``verdict``)."""
        return {
            "ok": self.ok,
            "clean": self.clean,
            "reasons": list(self.reasons),
            "checks": [c.as_dict() for c in self.checks],
            "navigation": self.navigation.as_dict(),
            "thresholds": self.thresholds.as_dict(),
        }

    def describe(self) -> str:
        """``"ok"``, ``"ok, navigation DEGRADED at … s: reason"`` or
        ``"OUTSIDE LIMITS: reason; reason"`` (with the navigation's flag after the
        reasons when it left ``ok`` and is not already one of them)."""
        flag = self.navigation.flag
        if not self.ok:
            text = "OUTSIDE LIMITS: " + "; ".join(self.reasons)
            failure = self.navigation.failure  # also inside a trial's prefixed reason
            lost_only = failure is not None and any(failure in r for r in self.reasons)
            return text if flag is None or lost_only else f"{text}; {flag}"
        return "ok" if flag is None else f"ok, {flag}"


def settle_index(result: SimulationResult, band: float, run: int = 0) -> int | None:
    """The first controller instant at which ‖(xe, ye)‖ of the controller's error is below
    ``band`` (the verdict's settling instant), or None.

    Parameters
    ----------
    result : SimulationResult
        The run.
    band : float
        Settling band, m.
    run : int
        Which run of the batch.
    """
    inside = np.flatnonzero(np.hypot(result.xe[run], result.ye[run]) < band)
    return int(inside[0]) if inside.size else None


def judge_run(
    result: SimulationResult,
    segments: tuple[SegmentTrackedComfort, ...],
    thresholds: TrackThresholds,
    *,
    settle_threshold: float,
    aw_max: float | None,
    k_factor: float,
    run: int = 0,
    navigation: NavigationStatus | None = None,
) -> TrackVerdict:
    """The checks of the module notes on run ``run`` of ``result``.

    Parameters
    ----------
    result : SimulationResult
        The simulated run(s).
    segments : tuple of SegmentTrackedComfort
        Its tracked comfort per segment (``judged`` marks the segments after settling).
    thresholds : TrackThresholds
        The limits.
    settle_threshold : float
        The settling band on ‖(xe, ye)‖, m.
    aw_max : float or None
        The resolved a_w bound, m/s² (None: not checked).
    k_factor : float
        The eq.-15 factor the segments were computed with (for the note).
    run : int
        Which run of the batch.
    navigation : NavigationStatus, optional
        The run's navigation integrity; when monitored, the ``"navigation not lost"``
        check is made (default: unmonitored, no check).

    Returns
    -------
    TrackVerdict
    """
    th, sim = thresholds, result
    checks = []
    first = settle_index(sim, settle_threshold, run)
    if first is None:
        err = float(np.hypot(sim.xe[run, -1], sim.ye[run, -1]))
        checks.append(VerdictCheck(
            "settling", None, th.settle_time_s, False, "s",
            f"never settles (final error {err:.3f} m, threshold {settle_threshold:g} m)",
        ))  # fmt: skip
        checks.append(VerdictCheck(
            "error after settling", None, th.error_after_settling_m, True, "m",
            "not judged: the run never settles", "not judged",
        ))  # fmt: skip
    else:
        t_in = float(sim.t[first] - sim.t[0])
        late = t_in > th.settle_time_s
        checks.append(VerdictCheck(
            "settling", t_in, th.settle_time_s, not late, "s",
            f"settles at {t_in:.2f} s (error below {settle_threshold:g} m), "
            + (f"later than {th.settle_time_s:g} s" if late else
               f"within {th.settle_time_s:g} s"),
            "controller's error (estimated pose)",
        ))  # fmt: skip
        worst = float(max(np.max(np.abs(sim.xe[run, first:])),
                          np.max(np.abs(sim.ye[run, first:]))))  # fmt: skip
        over = worst > th.error_after_settling_m
        checks.append(VerdictCheck(
            "error after settling", worst, th.error_after_settling_m, not over, "m",
            f"error after settling {worst:.4f} m "
            + ("above" if over else "within") + f" {th.error_after_settling_m:g} m",
            "max |xe|, |ye| of the controller's error",
        ))  # fmt: skip
    if aw_max is not None:
        checks.append(_segment_check(segments, aw_max, th.aw_tolerance, k_factor))
    if th.true_clearance_m is not None:
        start = 0 if first is None else first
        exc = footprint_lateral_excursion(
            sim.xe_true[run, start:], sim.ye_true[run, start:], sim.theta_e_true[run, start:],
            th.footprint,
        )  # fmt: skip
        value = float(np.max(exc))
        ye_true = float(np.max(np.abs(sim.ye_true[run, start:])))
        over = value > th.true_clearance_m
        checks.append(VerdictCheck(
            "true footprint lateral excursion", value, th.true_clearance_m, not over, "m",
            f"true footprint {value:.3f} m beside the reference footprint, "
            + ("beyond" if over else "within") + f" the clearance {th.true_clearance_m:g} m",
            f"true pose, from the settling instant; max |ye_true| {ye_true:.3f} m",
        ))  # fmt: skip
    nav = NavigationStatus() if navigation is None else navigation
    if nav.monitored:  # lost navigation is not a pass, whatever the errors say
        checks.append(nav.check())
    return TrackVerdict(checks=tuple(checks), thresholds=th, navigation=nav)


def _segment_check(segments, aw_max: float, tolerance: float, k: float) -> VerdictCheck:
    bound = aw_max * (1.0 + tolerance)
    judged = [s for s in segments if s.judged and s.samples > 0]
    tol = f" + {100 * tolerance:g} % = {bound:.3f}" if tolerance > 0.0 else ""
    applied = f"; tolerance {100 * tolerance:g} % applied" if tolerance > 0.0 else ""
    recovery = len(segments) - len(judged)
    shown = f"{len(judged)}/{len(segments)} segments judged" + (
        f" ({recovery} before settling: recovery, shown not judged)" if recovery else ""
    )
    if not judged:
        return VerdictCheck(
            "tracked a_w per segment", None, bound, True, "m/s²",
            "not judged: no segment begins after the settling instant",
            shown + applied,
        )  # fmt: skip
    worst = max(judged, key=lambda s: s.a_w)
    over = [s for s in judged if not s.a_w <= bound]
    detail = (
        f"tracked a_w of segment {worst.name} {worst.a_w:.3f} m/s² (k = {k:g}) "
        + ("above" if over else "within")
        + f" the bound {aw_max:g} m/s²{tol}"
        + (f" ({len(over)} of {len(judged)} segments above)" if over else "")
    )
    return VerdictCheck(
        "tracked a_w per segment", float(worst.a_w), bound, not over, "m/s²", detail,
        f"worst segment {worst.name}; {shown}; eq. 15 unweighted, k = {k:g}{applied}",
    )  # fmt: skip
