r"""Faults of the chair and its map, injectable into a tracking run (issue 24).

Every fault is a small frozen dataclass; a run takes a tuple of them, in any order
(:func:`with_faults` puts them into a :class:`smc.track.TrackOptions`). Where each acts:

===================  =========================================  ==========================
fault                what changes                               applied in
===================  =========================================  ==========================
RadiusError          true wheel radii, constant                 plant (OdometryErrors)
RadiusStep           true wheel radii change at ``t_s``         plant (radius_steps)
TrackWidthError      true track width, constant                 plant (OdometryErrors)
SlipBursts           bursts of lost ground travel               plant (OdometryErrors)
GyroBiasStep         gyro bias jumps by ``rate`` at ``t_s``     simulated gyro (sensor)
GyroScaleStep        gyro scale error jumps at ``t_s``          simulated gyro (sensor)
DisplacedMarker      the map's entry is off the floor marker    the EKF's map, not the floor
MissingMarker        the map has a marker the floor has not     the floor, not the map
===================  =========================================  ==========================

The filter is never told of a fault: a plant fault changes the chair, a gyro step what
the simulated gyro outputs (:class:`smc.gyro.YawGyroSensor`), a map fault what the filter
believes against what is on the floor. ``t_s`` is measured from the start of the run
(the reference's first instant), s; rates in rad/s; relative errors dimensionless
(0.05 = 5 %); displacements in metres.

From the command line (``track`` and ``plan --track``) each fault is one ``--fault
KIND:ARGS`` (:func:`parse_fault`)::

    gyro-bias-step:T,RATE       RATE rad/s, or e.g. 0.5deg (deg/s)
    gyro-scale-step:T,DS        e.g. gyro-scale-step:14.5,0.05
    displaced-marker:M,DX,DY    M a marker name (M4) or 0-based index; DX, DY m
    missing-marker:M
    track-width:F               radius:R,L               radius-step:T,R,L
    slip-bursts:RATE,LOSS,DURATION

:func:`fault_set` builds the issue's fault set for one route (the benchmark's rows:
``benchmarks/bench_ekf.py --faults``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from comfort_planner.io.inputs import finite_number, parse_number
from smc.gyro import GyroBiasStep, GyroScaleStep
from smc.plant import RadiusStep
from waypoints import Marker

if TYPE_CHECKING:  # pragma: no cover - typing only
    from smc.plant import PlantParameters
    from smc.reference import Reference
    from smc.track import TrackOptions

__all__ = [
    "RadiusError",
    "RadiusStep",
    "TrackWidthError",
    "SlipBursts",
    "GyroBiasStep",
    "GyroScaleStep",
    "DisplacedMarker",
    "MissingMarker",
    "Fault",
    "FaultCase",
    "FaultOutcome",
    "FAULT_KINDS",
    "BOUND_AFTER_THIRD_FIX_M",
    "LOST_ERROR_M",
    "DETECT_WITHIN_MARKERS",
    "assess_run",
    "fault_set",
    "split_map",
    "gyro_steps",
    "plant_with_faults",
    "parse_fault",
    "with_faults",
]


def _marker_key(v) -> int | str:
    if isinstance(v, str) and v:
        return v
    if isinstance(v, int) and not isinstance(v, bool) and v >= 0:
        return v
    raise ValueError(f"marker must be a name or a 0-based index, got {v!r}")


@dataclass(frozen=True)
class RadiusError:
    """True radii R(1 + right), R(1 + left) for the whole run.

    Parameters
    ----------
    right, left : float
        Relative radius errors (0.02 = +2 %), in [−0.5, 0.5].
    """

    right: float = 0.0
    left: float = 0.0

    def __post_init__(self) -> None:
        for n in ("right", "left"):
            object.__setattr__(self, n, finite_number(n, getattr(self, n), low=-0.5, high=0.5))


@dataclass(frozen=True)
class TrackWidthError:
    """True track L(1 + fraction).

    Parameters
    ----------
    fraction : float
        Relative track error (0.05 = 5 % wider), in [−0.5, 0.5].
    """

    fraction: float

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "fraction", finite_number("fraction", self.fraction, low=-0.5, high=0.5)
        )


@dataclass(frozen=True)
class SlipBursts:
    """Poisson slip bursts per wheel (:class:`smc.plant.OdometryErrors`).

    Parameters
    ----------
    rate : float
        Bursts per second per wheel (≥ 0).
    loss : float
        Fraction of the ground travel lost during a burst, in [0, 1).
    duration : float
        Length of a burst, s (> 0).
    """

    rate: float = 0.1
    loss: float = 0.05
    duration: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", finite_number("rate", self.rate, low=0.0))
        object.__setattr__(self, "loss", finite_number("loss", self.loss, low=0.0, high=0.99))
        object.__setattr__(self, "duration", finite_number("duration", self.duration, low=1e-3))


@dataclass(frozen=True)
class DisplacedMarker:
    """The map's entry of a marker is (dx, dy) away from where it is on the floor.

    Parameters
    ----------
    marker : int or str
        The marker: its 0-based index in the map or its name (``"M4"``).
    dx, dy : float
        The map's error, m (|dx|, |dy| ≤ 10 m).
    """

    marker: int | str
    dx: float = 0.0
    dy: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "marker", _marker_key(self.marker))
        for n in ("dx", "dy"):
            object.__setattr__(self, n, finite_number(n, getattr(self, n), low=-10.0, high=10.0))


@dataclass(frozen=True)
class MissingMarker:
    """A marker is in the map but not on the floor (removed, or never laid).

    Parameters
    ----------
    marker : int or str
        Its 0-based index in the map or its name.
    """

    marker: int | str

    def __post_init__(self) -> None:
        object.__setattr__(self, "marker", _marker_key(self.marker))


#: Any fault of this module.
Fault = (
    RadiusError | RadiusStep | TrackWidthError | SlipBursts | GyroBiasStep | GyroScaleStep
    | DisplacedMarker | MissingMarker
)  # fmt: skip


def _index(markers: Sequence[Marker], key: int | str) -> int:
    if isinstance(key, str):
        names = [m.name for m in markers]
        if key not in names:
            shown = ", ".join(names[:12]) + (", …" if len(names) > 12 else "")
            raise ValueError(f"no marker named {key!r} in the map ({shown})")
        return names.index(key)
    if not 0 <= key < len(markers):
        raise ValueError(f"marker index {key} outside the map of {len(markers)} markers")
    return key


def split_map(
    markers: Sequence[Marker], faults: Iterable[Fault], floor: Sequence[Marker] | None = None
) -> tuple[tuple[Marker, ...], tuple[Marker, ...]]:
    """``(map, floor)`` after the map faults: a displaced marker moves the map's entry, a
    missing one is taken off the floor (the other faults are ignored).

    Parameters
    ----------
    markers : sequence of Marker
        The map (as surveyed, or already faulty).
    faults : iterable of Fault
        The faults.
    floor : sequence of Marker, optional
        What is on the floor, if it already differs from the map (default: the map).
    """
    mp = list(markers)
    on_floor = list(markers if floor is None else floor)
    gone = set()
    for f in faults:
        if isinstance(f, DisplacedMarker):
            i = _index(markers, f.marker)
            m = mp[i]
            mp[i] = Marker(m.name, m.x + f.dx, m.y + f.dy)
        elif isinstance(f, MissingMarker):
            gone.add(markers[_index(markers, f.marker)].name)
    return tuple(mp), tuple(m for m in on_floor if m.name not in gone)


def gyro_steps(faults: Iterable[Fault]) -> tuple[GyroBiasStep | GyroScaleStep, ...]:
    """The gyro faults, in time order.

    Parameters
    ----------
    faults : iterable of Fault
        The faults.
    """
    steps = [f for f in faults if isinstance(f, GyroBiasStep | GyroScaleStep)]
    return tuple(sorted(steps, key=lambda f: f.t_s))


def plant_with_faults(plant: PlantParameters, faults: Iterable[Fault]) -> PlantParameters:
    """``plant`` with the plant faults applied (the other faults are ignored): a radius or
    track error replaces the plant's, slip bursts replace its bursts, radius steps are
    added to its ``radius_steps``.

    Parameters
    ----------
    plant : smc.plant.PlantParameters
        The simulated chair.
    faults : iterable of Fault
        The faults.
    """
    e = plant.errors
    steps = list(e.radius_steps)
    for f in faults:
        if isinstance(f, RadiusError):
            e = dataclasses.replace(e, wheel_radius_right=f.right, wheel_radius_left=f.left)
        elif isinstance(f, TrackWidthError):
            e = dataclasses.replace(e, track_width=f.fraction)
        elif isinstance(f, SlipBursts):
            e = dataclasses.replace(
                e, slip_burst_rate=f.rate, slip_burst=f.loss, slip_burst_duration=f.duration
            )
        elif isinstance(f, RadiusStep):
            steps.append(f)
    e = dataclasses.replace(e, radius_steps=tuple(sorted(steps, key=lambda s: s.t_s)))
    return dataclasses.replace(plant, errors=e)


#: The ``--fault`` kinds and their arguments (:func:`parse_fault`).
FAULT_KINDS = {
    "gyro-bias-step": "T,RATE",
    "gyro-scale-step": "T,DS",
    "displaced-marker": "M,DX,DY",
    "missing-marker": "M",
    "track-width": "F",
    "radius": "R,L",
    "radius-step": "T,R,L",
    "slip-bursts": "RATE,LOSS,DURATION",
}


def parse_fault(text: str) -> Fault:
    """One ``--fault`` value of the CLI (module notes), e.g. ``gyro-bias-step:30,0.5deg``.

    Numbers follow the toolkit's grammar (:func:`comfort_planner.io.inputs.parse_number`);
    a rate or an angle suffixed ``deg`` is in degrees (per second), else radians.

    Parameters
    ----------
    text : str
        ``KIND:ARGS``.

    Raises
    ------
    ValueError
        One line naming the kind, its arguments and what was wrong.
    """
    kind, _, rest = text.partition(":")
    kind = kind.strip()
    if kind not in FAULT_KINDS:
        raise ValueError(f"unknown fault {kind!r}; one of {', '.join(FAULT_KINDS)}")
    args = [a.strip() for a in rest.split(",")] if rest.strip() else []
    want = FAULT_KINDS[kind].split(",")
    if len(args) != len(want):
        raise ValueError(
            f"{text!r}: {kind} takes {len(want)} value(s) {FAULT_KINDS[kind]}, got {len(args)}"
        )

    def num(a: str) -> float:
        if a.lower().endswith("deg"):
            return math.radians(parse_number(a[:-3]))
        return parse_number(a)

    def key(a: str) -> int | str:
        return int(a) if a.isdigit() else a

    try:
        if kind == "gyro-bias-step":
            return GyroBiasStep(num(args[0]), num(args[1]))
        if kind == "gyro-scale-step":
            return GyroScaleStep(num(args[0]), num(args[1]))
        if kind == "displaced-marker":
            return DisplacedMarker(key(args[0]), num(args[1]), num(args[2]))
        if kind == "missing-marker":
            return MissingMarker(key(args[0]))
        if kind == "track-width":
            return TrackWidthError(num(args[0]))
        if kind == "radius":
            return RadiusError(num(args[0]), num(args[1]))
        if kind == "radius-step":
            return RadiusStep(num(args[0]), num(args[1]), num(args[2]))
        return SlipBursts(num(args[0]), num(args[1]), num(args[2]))
    except ValueError as exc:
        raise ValueError(f"{text!r}: {exc}") from None


def with_faults(options: TrackOptions, faults: Iterable[Fault]) -> TrackOptions:
    """``options`` with ``faults`` injected: the plant faults into ``options.plant``, the
    gyro faults into the simulated gyro and the map faults into the marker EKF's map and
    floor.

    Parameters
    ----------
    options : smc.track.TrackOptions
        The run's options; for gyro or map faults its ``estimator`` must be a
        :class:`smc.navigation.MarkerNavigation` (with a gyro for the gyro faults).
    faults : iterable of Fault
        The faults.

    Raises
    ------
    ValueError
        A fault that needs marker navigation or a gyro the options do not have, or a
        marker that is not in the map.
    """
    from smc.navigation import MarkerNavigation

    faults = tuple(faults)
    bad = [f for f in faults if not isinstance(f, Fault)]
    if bad:
        raise ValueError(f"not a fault: {bad[0]!r}")
    opts = dataclasses.replace(options, plant=plant_with_faults(options.plant, faults))
    gyro = gyro_steps(faults)
    maps = [f for f in faults if isinstance(f, DisplacedMarker | MissingMarker)]
    if not (gyro or maps):
        return opts
    nav = options.estimator
    if not isinstance(nav, MarkerNavigation):
        raise ValueError("gyro and marker faults need marker navigation (NavigationMode.MARKERS)")
    if gyro and nav.gyro is None:
        raise ValueError("a gyro fault needs a gyro (with_navigation(..., gyro=YawGyro()))")
    mp, floor = split_map(nav.markers, maps, nav.world)
    nav = dataclasses.replace(
        nav, markers=mp, world=floor if maps else nav.world, gyro_faults=nav.gyro_faults + gyro
    )
    return dataclasses.replace(opts, estimator=nav)


@dataclass(frozen=True)
class FaultCase:
    """One row of the fault set (:func:`fault_set`).

    Attributes
    ----------
    name : str
        E.g. ``"gyro bias +0.5°/s"``.
    faults : tuple of Fault
        What is injected.
    onset_s : float or None
        When the last of the case's timed faults starts, s from the start (None: none is
        timed; a map fault's onset is the chair's first pass over its marker, found in
        the run by :func:`assess_run`).
    marker : int or None
        The map index of the faulty marker, for a map fault.
    needs_gyro : bool
        Whether the case needs a gyro (a gyro fault).
    combination : bool
        Whether the case combines two faults.
    """

    name: str
    faults: tuple[Fault, ...]
    onset_s: float | None = None
    marker: int | None = None
    needs_gyro: bool = False
    combination: bool = False


def _mid_marker(reference: Reference, markers: Sequence[Marker]) -> tuple[int, np.ndarray]:
    """The marker passed nearest half the route's length, and the reference's unit
    tangent there."""
    x, y = np.asarray(reference.x), np.asarray(reference.y)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    near = [int(np.argmin(np.hypot(x - m.x, y - m.y))) for m in markers]
    mid = int(np.argmin(np.abs(s[near] - 0.5 * s[-1])))
    th = float(np.asarray(reference.theta)[near[mid]])
    return mid, np.array([math.cos(th), math.sin(th)])


def fault_set(
    reference: Reference, markers: Sequence[Marker], *, combinations: bool = True
) -> tuple[FaultCase, ...]:
    """The issue-24 fault set on one route: the three tuned faults, a track-width error,
    gyro bias and scale steps, displaced and missing markers, a radius step, and the
    combinations of two, at mid-route.

    "Mid-route" is half the reference's duration for the steps and, for the map faults,
    the marker passed nearest half the route's length; a lateral displacement is along
    the reference's left normal there, an along-track one along its tangent.

    Parameters
    ----------
    reference : smc.reference.Reference
        The route's reference.
    markers : sequence of Marker
        Its (surveyed) marker map, at least two markers.
    combinations : bool
        Include the pairs (default True).

    Returns
    -------
    tuple of FaultCase
    """
    if len(markers) < 2:
        raise ValueError(f"the fault set needs at least 2 markers, got {len(markers)}")
    tm = 0.5 * float(reference.duration)
    mid, (tx, ty) = _mid_marker(reference, markers)
    nx, ny = -ty, tx
    nxt = min(mid + 1, len(markers) - 1)
    bias = GyroBiasStep(tm, math.radians(0.5))
    scale = GyroScaleStep(tm, 0.05)
    disp5 = DisplacedMarker(mid, 0.05 * nx, 0.05 * ny)
    missing = MissingMarker(mid)
    right = RadiusError(0.02, 0.001)
    slip = SlipBursts()
    track = TrackWidthError(0.05)

    def case(name, *faults, combination=False):
        steps = [f.t_s for f in faults if isinstance(f, RadiusStep | GyroBiasStep | GyroScaleStep)]
        maps = [f for f in faults if isinstance(f, DisplacedMarker | MissingMarker)]
        return FaultCase(
            name,
            tuple(faults),
            onset_s=max(steps) if steps else None,
            marker=mid if maps else None,
            needs_gyro=any(isinstance(f, GyroBiasStep | GyroScaleStep) for f in faults),
            combination=combination,
        )

    single = (
        case("none"),
        case("+2 % right radius", right),
        case("+2 % both radii", RadiusError(0.02, 0.02)),
        case("5 % slip bursts", slip),
        case("track width +5 %", track),
        case("gyro bias +0.5 °/s", bias),
        case("gyro bias −0.5 °/s", GyroBiasStep(tm, -math.radians(0.5))),
        case("gyro scale +5 %", scale),
        case("gyro scale −2 %", GyroScaleStep(tm, -0.02)),
        case("marker 5 cm lateral", disp5),
        case("marker 10 cm lateral", DisplacedMarker(mid, 0.10 * nx, 0.10 * ny)),
        case("marker 10 cm along", DisplacedMarker(mid, 0.10 * tx, 0.10 * ty)),
        case("marker missing", missing),
        case("radius step −2 % right", RadiusStep(tm, -0.02, 0.0)),
    )
    if not combinations:
        return single
    pairs = (
        case("bias + slip bursts", bias, slip, combination=True),
        case("bias + marker 5 cm", bias, disp5, combination=True),
        case("bias + marker missing", bias, missing, combination=True),
        case("bias + track 5 %", bias, track, combination=True),
        case("bias + right radius", bias, right, combination=True),
        case("scale +5 % + marker 5 cm", scale, disp5, combination=True),
        case("marker 5 cm + slip bursts", disp5, slip, combination=True),
        case("marker 5 cm + next missing", disp5, MissingMarker(nxt), combination=True),
        case("marker missing + right radius", missing, right, combination=True),
        case("track 5 % + scale +5 %", track, scale, combination=True),
    )
    return single + pairs


#: The issue's bound on the true error from the third marker fix on, m.
BOUND_AFTER_THIRD_FIX_M = 0.15
#: Beyond this the filter is lost (the ruler's half-length: markers go unseen), m.
LOST_ERROR_M = 0.5
#: A degradation reported within this many true detections after the onset counts.
DETECT_WITHIN_MARKERS = 2


@dataclass(frozen=True)
class FaultOutcome:
    """Which of the issue's two targets one faulty run reached (:func:`assess_run`).

    Attributes
    ----------
    max_error_m : float
        Max ‖true − estimated position‖ over the run, m.
    error_after_third_fix_m : float
        The same from the third accepted true fix on (its hold included), m; NaN with
        fewer than three fixes.
    lost : bool
        ``max_error_m`` above :data:`LOST_ERROR_M`.
    worst_state : str
        The worst navigation state reported (``"ok"``, ``"degraded"``, ``"lost"``;
        ``"unmonitored"`` without the integrity monitor).
    onset_s : float
        When the fault started, s from the start: 0 for a fault present all along, the
        step time of a step, the chair's first pass over the faulty marker for a map
        fault; for a pair the later of the two (from when both are present).
    reported_s : float or None
        First decision at or after the onset that itself degraded the navigation or
        declared it lost (not a note made while it was already degraded), s from the
        start.
    markers_to_report : int or None
        True detections from the onset up to that report (1: at the first marker).
    bounded : bool
        Target one: error ≤ :data:`BOUND_AFTER_THIRD_FIX_M` from the third fix on and
        never lost.
    detected : bool
        Target two: reported within :data:`DETECT_WITHIN_MARKERS` markers of the onset.
    """

    max_error_m: float
    error_after_third_fix_m: float
    lost: bool
    worst_state: str
    onset_s: float
    reported_s: float | None
    markers_to_report: int | None
    bounded: bool
    detected: bool

    @property
    def met(self) -> bool:
        """Either target reached."""
        return self.bounded or self.detected

    @property
    def category(self) -> str:
        """``"bounded"``, ``"detected"`` (not bounded but reported in time), ``"late"``
        (reported, later than the target) or ``"neither"``."""
        if self.bounded:
            return "bounded"
        if self.detected:
            return "detected"
        return "late" if self.reported_s is not None else "neither"

    def as_dict(self) -> dict:
        """Plain-JSON form."""
        return {**dataclasses.asdict(self), "category": self.category}


def _first_pass(sim, run: int, marker: Marker, offset: float) -> float | None:
    from smc.msr import ruler_coordinates

    pose = np.stack([sim.x_true[run], sim.y_true[run], sim.theta_true[run]], axis=1)
    ell, _ = ruler_coordinates(pose, np.array([[marker.x, marker.y]]), offset)
    k = np.flatnonzero((ell[:-1, 0] > 0.0) & (ell[1:, 0] <= 0.0))
    return None if k.size == 0 else float(sim.t[k[0] + 1])


def assess_run(result, case: FaultCase) -> FaultOutcome:
    """Judge one tracked run with ``case``'s faults against the issue's targets.

    Uses the simulation's truth (bookkeeping only): the true error, the true detections
    and, for a map fault, when the chair first passed the faulty marker.

    Parameters
    ----------
    result : smc.track.TrackResult
        A run tracked with the marker EKF (``options.estimator`` a
        :class:`smc.navigation.MarkerNavigation`).
    case : FaultCase
        The faults it ran with.
    """
    from smc.ekf import MarkerEKF
    from smc.metrics import position_error

    ekf = result.estimator
    if not isinstance(ekf, MarkerEKF):
        raise ValueError("assess_run needs a run tracked with the marker EKF")
    sim, b = result.simulation, result.run
    t = sim.t - sim.t[0]
    pe = position_error(sim)[0]
    log = ekf.log
    mine = log.run == b
    true = mine & ~log.is_false
    fixes = log.t[true & log.accepted & ~log.retracted] - sim.t[0]
    hold = ekf.params.resolved().fix_hold
    after = float(pe[t >= fixes[2] + hold].max()) if fixes.size > 2 else float("nan")
    worst = float(pe.max())
    onset = 0.0 if case.onset_s is None else float(case.onset_s)
    if case.marker is not None:
        surveyed = ekf.sensor.markers  # the floor: where the chair really passes it
        name = ekf.markers[case.marker].name
        on_floor = [m for m in surveyed if m.name == name]
        # a missing marker is passed where the map has it
        where = on_floor[0] if on_floor else ekf.markers[case.marker]
        passed = _first_pass(sim, 0, where, ekf.ruler.offset)
        if passed is not None:
            passed -= float(sim.t[0])
            onset = max(onset, passed)  # a pair: from when both faults are present
    summary = ekf.integrity_summary(b)
    reported = None
    if summary is not None:
        reported = next(
            (e["t_s"] - float(sim.t[0]) for e in summary["events"]
             if e["level"] != "ok" and e["t_s"] - float(sim.t[0]) >= onset - 1e-9),
            None,
        )  # fmt: skip
    n_mk = None
    if reported is not None:
        dt = log.t[true] - sim.t[0]
        n_mk = int(np.sum((dt >= onset - 1e-9) & (dt <= reported + 1e-9)))
    lost = worst > LOST_ERROR_M
    bounded = (not lost) and bool(after <= BOUND_AFTER_THIRD_FIX_M)
    detected = n_mk is not None and n_mk <= DETECT_WITHIN_MARKERS
    return FaultOutcome(
        max_error_m=worst,
        error_after_third_fix_m=after,
        lost=lost,
        worst_state="unmonitored" if summary is None else summary["worst"],
        onset_s=onset,
        reported_s=reported,
        markers_to_report=n_mk,
        bounded=bounded,
        detected=detected,
    )
