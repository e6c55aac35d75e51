r"""Faults of the chair and its map, injectable into a tracking run (issue 24).

Every fault is a small frozen dataclass; a run takes a tuple of them
(:func:`apply_faults`, ``TrackOptions`` through :func:`with_faults`). Where each acts:

===================  =========================================  ==========================
fault                what changes                               applied in
===================  =========================================  ==========================
RadiusError          true wheel radii, constant                 plant (OdometryErrors)
RadiusStep           true wheel radii change at t_s             plant (time-varying radii)
TrackWidthError      true track width, constant                 plant (OdometryErrors)
SlipBursts           bursts of lost ground travel               plant (OdometryErrors)
GyroBiasStep         gyro bias jumps by ``rate`` at t_s         simulated gyro (not the EKF)
GyroScaleStep        gyro scale-factor error jumps at t_s       simulated gyro (not the EKF)
DisplacedMarker      the map's entry is off the floor marker    the EKF's map (not the floor)
MissingMarker        the map has a marker the floor has not     the floor (not the map)
===================  =========================================  ==========================

The filter never sees a fault's parameters: a gyro step changes what the simulated gyro
outputs, a map fault what the filter believes. ``t_s`` is the time from the start of
the run (the reference's ``t0``), s; rates in rad/s; relative errors dimensionless.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from waypoints import Marker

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
    "split_map",
    "gyro_steps",
    "plant_with_faults",
    "parse_fault",
    "with_faults",
]


def _finite(name, v):
    if not (isinstance(v, int | float) and math.isfinite(v)):
        raise ValueError(f"{name} must be a finite number, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class RadiusError:
    """True radii R(1 + right), R(1 + left) for the whole run (relative)."""

    right: float = 0.0
    left: float = 0.0


@dataclass(frozen=True)
class RadiusStep:
    """From ``t_s`` on the true radii are further multiplied by (1 + right), (1 + left)
    (a tyre losing pressure, a load shifted onto one wheel)."""

    t_s: float
    right: float = 0.0
    left: float = 0.0

    def __post_init__(self):
        for n in ("t_s", "right", "left"):
            object.__setattr__(self, n, _finite(n, getattr(self, n)))


@dataclass(frozen=True)
class TrackWidthError:
    """True track L(1 + fraction)."""

    fraction: float


@dataclass(frozen=True)
class SlipBursts:
    """Poisson slip bursts per wheel: ``rate`` per s, ground travel reduced by ``loss``
    for ``duration`` s (see :class:`smc.plant.OdometryErrors`)."""

    rate: float = 0.1
    loss: float = 0.05
    duration: float = 0.5


@dataclass(frozen=True)
class GyroBiasStep:
    """The gyro's bias jumps by ``rate`` rad/s at ``t_s`` (a temperature or shock step)."""

    t_s: float
    rate: float

    def __post_init__(self):
        object.__setattr__(self, "t_s", _finite("t_s", self.t_s))
        object.__setattr__(self, "rate", _finite("rate", self.rate))


@dataclass(frozen=True)
class GyroScaleStep:
    """The gyro's scale-factor error jumps by ``scale`` (relative) at ``t_s``."""

    t_s: float
    scale: float

    def __post_init__(self):
        object.__setattr__(self, "t_s", _finite("t_s", self.t_s))
        object.__setattr__(self, "scale", _finite("scale", self.scale))


@dataclass(frozen=True)
class DisplacedMarker:
    """The map's entry of marker ``marker`` (index in the map, 0-based, or its name) is
    (dx, dy) m away from where the marker really is on the floor."""

    marker: int | str
    dx: float = 0.0
    dy: float = 0.0


@dataclass(frozen=True)
class MissingMarker:
    """Marker ``marker`` is in the map but not on the floor (removed, or never laid)."""

    marker: int | str


Fault = (
    RadiusError | RadiusStep | TrackWidthError | SlipBursts | GyroBiasStep | GyroScaleStep
    | DisplacedMarker | MissingMarker
)  # fmt: skip


def _index(markers, key) -> int:
    if isinstance(key, str):
        names = [m.name for m in markers]
        if key not in names:
            raise ValueError(f"no marker named {key!r} in the map ({', '.join(names)})")
        return names.index(key)
    if not 0 <= int(key) < len(markers):
        raise ValueError(f"marker index {key} outside the map of {len(markers)} markers")
    return int(key)


def split_map(markers, faults) -> tuple[tuple[Marker, ...], tuple[Marker, ...]]:
    """``(map, floor)`` from the surveyed markers and the map faults: a displaced marker
    moves the map's entry, a missing one is taken off the floor."""
    mp, floor = list(markers), list(markers)
    gone = set()
    for f in faults:
        if isinstance(f, DisplacedMarker):
            i = _index(markers, f.marker)
            m = mp[i]
            mp[i] = Marker(m.name, m.x + f.dx, m.y + f.dy)
        elif isinstance(f, MissingMarker):
            gone.add(_index(markers, f.marker))
    floor = [m for i, m in enumerate(floor) if i not in gone]
    return tuple(mp), tuple(floor)


def gyro_steps(faults) -> tuple:
    """The gyro faults, in time order."""
    return tuple(
        sorted((f for f in faults if isinstance(f, GyroBiasStep | GyroScaleStep)),
               key=lambda f: f.t_s)
    )  # fmt: skip


def plant_with_faults(plant, faults):
    """``plant`` (:class:`smc.plant.PlantParameters`) with the plant faults applied."""
    e = plant.errors
    steps = list(getattr(e, "radius_steps", ()))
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
    if steps:
        e = dataclasses.replace(e, radius_steps=tuple(sorted(steps, key=lambda s: s.t_s)))
    return dataclasses.replace(plant, errors=e)


def parse_fault(text: str):
    """One ``--fault`` value of the CLI, e.g. ``gyro-bias-step:30,0.5deg`` (rates in
    deg/s when suffixed ``deg``, else rad/s), ``gyro-scale-step:30,0.05``,
    ``displaced-marker:M4,0,0.05``, ``missing-marker:M4``, ``track-width:0.05``,
    ``radius:0.02,0``, ``radius-step:30,-0.02,0``, ``slip-bursts:0.1,0.05,0.5``."""
    kind, _, rest = text.partition(":")
    args = [a.strip() for a in rest.split(",")] if rest else []

    def num(a):
        if a.endswith("deg"):
            return math.radians(float(a[:-3]))
        return float(a)

    def key(a):
        return int(a) if a.isdigit() else a

    kinds = {
        "gyro-bias-step": lambda: GyroBiasStep(num(args[0]), num(args[1])),
        "gyro-scale-step": lambda: GyroScaleStep(num(args[0]), num(args[1])),
        "displaced-marker": lambda: DisplacedMarker(key(args[0]), num(args[1]), num(args[2])),
        "missing-marker": lambda: MissingMarker(key(args[0])),
        "track-width": lambda: TrackWidthError(num(args[0])),
        "radius": lambda: RadiusError(num(args[0]), num(args[1])),
        "radius-step": lambda: RadiusStep(num(args[0]), num(args[1]), num(args[2])),
        "slip-bursts": lambda: SlipBursts(*(num(a) for a in args)),
    }
    if kind not in kinds:
        raise ValueError(f"unknown fault {kind!r}; one of {', '.join(kinds)}")
    try:
        return kinds[kind]()
    except (IndexError, ValueError) as exc:
        raise ValueError(f"bad --fault {text!r}: {exc}") from None


def with_faults(options, faults):
    """``options`` (:class:`smc.track.TrackOptions`) with ``faults`` injected: the plant
    faults into ``options.plant``, the gyro faults into the simulated gyro and the map
    faults into the marker EKF's map and floor (``options.estimator`` must then be a
    :class:`smc.navigation.MarkerNavigation`; with a gyro for the gyro faults)."""
    from smc.navigation import MarkerNavigation

    faults = tuple(faults)
    opts = dataclasses.replace(options, plant=plant_with_faults(options.plant, faults))
    gyro = gyro_steps(faults)
    maps = [f for f in faults if isinstance(f, DisplacedMarker | MissingMarker)]
    if not (gyro or maps):
        return opts
    nav = options.estimator
    if not isinstance(nav, MarkerNavigation):
        raise ValueError("gyro and map faults need marker navigation")
    if gyro and nav.gyro is None:
        raise ValueError("a gyro fault needs a gyro (with_navigation(..., gyro=YawGyro()))")
    surveyed = nav.markers if nav.world is None else nav.world
    mp, floor = split_map(surveyed, maps)
    nav = dataclasses.replace(nav, markers=mp, world=floor, gyro_faults=nav.gyro_faults + gyro)
    return dataclasses.replace(opts, estimator=nav)
