"""The tracker's verdict: thresholds a tracked run must meet, and what it met.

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

from smc.integrity import NavState

__all__ = [
    "NavigationStatus",
    "TrackThresholds",
    "TrackVerdict",
]


@dataclass(frozen=True)
class TrackThresholds:
    """When a tracked run counts as outside its limits (``track`` and ``plan --track``
    exit 5).

    A run passes when all of these hold for the controller's error (estimated pose):

    * ‖(xe, ye)‖ first falls below ``TrackOptions.settle_threshold`` (5 cm) no later
      than ``settle_time_s`` after the start;
    * from that instant to the end, max |xe| and max |ye| stay within
      ``error_after_settling_m`` (excursions above 5 cm, e.g. when a marker fix moves the
      estimate just before the chair stops, pass if they stay within it);
    * the tracked a_w (eq. 15 with the options' ``k_factor``, over the window of
      :attr:`TrackResult.table_metrics`) is at most ``aw_max·(1 + aw_tolerance)``.

    Parameters
    ----------
    settle_time_s : float
        Largest settling time, s (15, the reach requirement of the default SM-TT).
    error_after_settling_m : float
        Largest |xe| and |ye| after settling, m (0.065, the Table-2 acceptance bound).
    aw_max : float or None
        Bound on the tracked a_w, m/s² (0.31, the planner's default); None = not checked.
    aw_tolerance : float
        Relative tolerance on ``aw_max`` (0.10). The tracked a_w exceeds the plan's: the
        command is a 50 ms staircase the PI wheel loops follow within each period, and
        the errors are corrected on top; measured +4.6 % on the A–L plan (0.324 against
        0.309 planned, whole run, k = 1.4, typical odometry errors).
    """

    settle_time_s: float = 15.0
    error_after_settling_m: float = 0.065
    aw_max: float | None = 0.31
    aw_tolerance: float = 0.10

    def __post_init__(self) -> None:
        for name in ("settle_time_s", "error_after_settling_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        if self.aw_max is not None and not (math.isfinite(self.aw_max) and self.aw_max > 0.0):
            raise ValueError(f"aw_max must be a positive number or None, got {self.aw_max!r}")
        if not (math.isfinite(self.aw_tolerance) and self.aw_tolerance >= 0.0):
            raise ValueError(f"aw_tolerance must be >= 0, got {self.aw_tolerance!r}")

    def as_dict(self) -> dict:
        """Plain-JSON form."""
        return {
            "settle_time_s": self.settle_time_s,
            "error_after_settling_m": self.error_after_settling_m,
            "aw_max": self.aw_max,
            "aw_tolerance": self.aw_tolerance,
        }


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
        """One line when the navigation left ``ok`` at some instant (None otherwise)."""
        if self.worst is NavState.OK:
            return None
        return f"navigation {self.worst.label.upper()} at {self.degraded_at_s:.2f} s: {self.reason}"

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
    """Whether a tracked run holds its thresholds.

    Attributes
    ----------
    ok : bool
        True when every check passes.
    reasons : tuple of str
        One line per failed check (empty when ``ok``).
    thresholds : TrackThresholds
        What was checked.
    navigation : NavigationStatus
        The navigation integrity (module notes): lost is one of the ``reasons``,
        degraded makes the pass not :attr:`clean`.
    """

    ok: bool
    reasons: tuple[str, ...]
    thresholds: TrackThresholds
    navigation: NavigationStatus = field(default_factory=NavigationStatus)

    @property
    def clean(self) -> bool:
        """Passed, and the navigation never left ``ok``."""
        return self.ok and self.navigation.worst is NavState.OK

    def as_dict(self) -> dict:
        """Plain-JSON form (the report's ``verdict``)."""
        return {
            "ok": self.ok,
            "clean": self.clean,
            "reasons": list(self.reasons),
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
            lost_only = flag is not None and self.navigation.failure in self.reasons
            return text if flag is None or lost_only else f"{text}; {flag}"
        return "ok" if flag is None else f"ok, {flag}"
