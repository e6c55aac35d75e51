r"""The magnetic sensing ruler (MSR, paper §3): a bar of magnetic sensors across the chair.

Geometry
--------
The ruler is a straight bar of Hall sensors mounted across the chair (perpendicular to
its heading) at a distance ``offset`` = d ahead of the axle centre. Its frame has its
origin at the bar's centre ``(x + d cos θ, y + d sin θ)``, the longitudinal axis along
the heading and the lateral axis to the left. A floor marker at ``(mx, my)`` has the
ruler-frame coordinates

    ℓ = cos θ (mx − x) + sin θ (my − y) − d          (longitudinal, ahead > 0)
    λ = −sin θ (mx − x) + cos θ (my − y)             (lateral along the bar, left > 0)

(the d terms cancel in λ). The marker is *under the bar* when ℓ crosses 0 from ahead
to behind while |λ| ≤ length/2.

Sensor model (:class:`MagneticRulerSensor`)
-------------------------------------------
Called once per controller period with the true pose, the simulated ruler

* finds every map marker whose ℓ changed sign (> 0 → ≤ 0) since the previous call, at
  the instant ℓ = 0 (linear interpolation between the two calls) and with |λ| there
  within the bar;
* drops it with probability ``miss_rate`` (a missed detection);
* reports the lateral position along the bar, ``pitch·round((λ + n)/pitch)`` with
  n ~ N(0, ``noise_std**2``): the position of the strongest sensor after interpolation
  noise, clipped to the bar;
* reports the *age* of the crossing, the time since the ruler saw it, on the ruler's
  own sampling grid (``sample_period``, the 5 ms bus cycle): the crossing happened
  between ``age`` and ``age + resolution`` seconds before the report;
* adds false markers (magnetic distortions: rebars, manholes, cables) as a Poisson
  process of ``false_rate`` per metre travelled by the bar, each at a uniform position
  along the bar and a uniform instant within the period.

All random draws come from the generator passed to :meth:`MagneticRulerSensor.sense`,
so a run is reproducible from its seed. Readings carry the ground truth (which marker,
or −1 for a false one) for bookkeeping only; the estimator must not use it.

:func:`place_markers` puts markers along a planned path at a given spacing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from comfort_planner.paths.geometry import PathLike
from waypoints import Marker

__all__ = [
    "MagneticRuler",
    "RulerReading",
    "MagneticRulerSensor",
    "ruler_coordinates",
    "place_markers",
    "FALSE_MARKER",
]

#: ``RulerReading.truth`` of a false marker (a magnetic distortion).
FALSE_MARKER = -1


@dataclass(frozen=True)
class MagneticRuler:
    """Specification of the magnetic sensing ruler (SI units).

    Parameters
    ----------
    offset : float
        d, distance of the bar ahead of the axle centre, m (under the footrest).
    length : float
        Length of the bar, m; markers with |λ| > length/2 are not seen.
    pitch : float
        Spacing of the sensors along the bar, m (0.6 m / 0.015 m = 41 sensors).
    noise_std : float
        Standard deviation of the lateral position before quantisation to the pitch, m.
    long_std : float
        Standard deviation of the along-travel position at which the crossing is
        signalled (finite magnetic footprint of a marker), m.
    sample_period : float
        The ruler's own sampling period, s; crossing instants are known to it.
    miss_rate : float
        Probability that a marker passing under the bar is not reported, in [0, 1).
    false_rate : float
        False detections (magnetic distortions) per metre travelled by the bar, 1/m.
    """

    offset: float = 0.55
    length: float = 0.60
    pitch: float = 0.015
    noise_std: float = 0.004
    long_std: float = 0.01
    sample_period: float = 0.005
    miss_rate: float = 0.02
    false_rate: float = 0.05

    def __post_init__(self) -> None:
        for name in ("offset", "length", "pitch", "noise_std", "long_std", "sample_period"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if not self.length > 0.0 or not self.sample_period > 0.0:
            raise ValueError("length and sample_period must be positive")
        if not 0.0 <= self.miss_rate < 1.0:
            raise ValueError(f"miss_rate must be in [0, 1), got {self.miss_rate!r}")
        if not (math.isfinite(self.false_rate) and self.false_rate >= 0.0):
            raise ValueError(f"false_rate must be finite and >= 0, got {self.false_rate!r}")

    @property
    def half_length(self) -> float:
        """Half the bar length, m."""
        return 0.5 * self.length

    @property
    def lateral_variance(self) -> float:
        """Variance of the reported lateral position, m²: noise plus pitch quantisation
        (pitch²/12)."""
        return self.noise_std**2 + self.pitch**2 / 12.0

    def as_dict(self) -> dict:
        """Plain-JSON form."""
        return {
            "offset_m": self.offset,
            "length_m": self.length,
            "pitch_m": self.pitch,
            "noise_std_m": self.noise_std,
            "long_std_m": self.long_std,
            "sample_period_s": self.sample_period,
            "miss_rate": self.miss_rate,
            "false_rate_per_m": self.false_rate,
        }


def ruler_coordinates(
    pose: np.ndarray, marker_xy: np.ndarray, offset: float
) -> tuple[np.ndarray, np.ndarray]:
    """Longitudinal ℓ and lateral λ of markers in the ruler frame, m.

    Parameters
    ----------
    pose : numpy.ndarray, shape (B, 3)
        Chair poses ``(x, y, θ)``, m, m, rad.
    marker_xy : numpy.ndarray, shape (M, 2)
        Marker positions, m.
    offset : float
        d, ruler offset ahead of the axle, m.

    Returns
    -------
    tuple of numpy.ndarray, each (B, M)
        ``(ℓ, λ)``, see the module notes.
    """
    c = np.cos(pose[:, 2:3])
    s = np.sin(pose[:, 2:3])
    dx = marker_xy[None, :, 0] - pose[:, 0:1]
    dy = marker_xy[None, :, 1] - pose[:, 1:2]
    return c * dx + s * dy - offset, -s * dx + c * dy


@dataclass(frozen=True, eq=False)
class RulerReading:
    """What the ruler reports at one controller instant, for a batch of B chairs.

    Arrays have shape ``(B, K)`` with K the largest number of detections of any chair
    at this instant (K = 0: nothing detected); unused slots have ``valid`` False.

    Attributes
    ----------
    t : float
        Report time, s.
    lateral : numpy.ndarray
        Reported lateral position of the marker along the bar, m (NaN if not valid).
    age : numpy.ndarray
        Time from the ruler's detection sample to the report, s: the crossing happened
        between ``age`` and ``age + age_resolution`` before ``t``.
    age_resolution : float
        Width of that interval, s.
    valid : numpy.ndarray of bool
        Slot holds a detection.
    truth : numpy.ndarray of int
        Index of the marker that caused it, :data:`FALSE_MARKER` for a false one
        (ground truth, for bookkeeping only; −2 in unused slots).
    """

    t: float
    lateral: np.ndarray
    age: np.ndarray
    age_resolution: float
    valid: np.ndarray
    truth: np.ndarray

    @property
    def count(self) -> int:
        """Detections over the batch."""
        return int(self.valid.sum())


class MagneticRulerSensor:
    """Simulated magnetic sensing ruler over the markers actually on the floor.

    Parameters
    ----------
    ruler : MagneticRuler
        The sensor specification.
    markers : sequence of Marker
        Markers on the floor (the world; the estimator's map may differ).

    Attributes
    ----------
    missed : numpy.ndarray, (B,)
        Markers that passed under the bar and were not reported, per chair.
    dropped : list of (int, str)
        Each of those: the chair and the marker's name, in the order they happened.
    out_of_range : numpy.ndarray, (B,)
        Markers that crossed the bar's line just beyond its ends (length/2 < |λ| ≤
        length), so were not seen, per chair.
    false_reported : numpy.ndarray, (B,)
        False detections reported, per chair.
    """

    def __init__(self, ruler: MagneticRuler, markers: Sequence[Marker]) -> None:
        self.ruler = ruler
        self.markers = tuple(markers)
        self._xy = np.array([[m.x, m.y] for m in self.markers], dtype=float).reshape(-1, 2)
        self.reset(np.zeros((1, 3)))

    def reset(self, pose0: np.ndarray) -> None:
        """Start a new run at ``pose0`` (B, 3); the first :meth:`sense` only records.

        Parameters
        ----------
        pose0 : numpy.ndarray
            Initial poses (B, 3): x, y (m), θ (rad).
        """
        pose0 = np.asarray(pose0, dtype=float)
        if pose0.ndim != 2 or pose0.shape[1] != 3:
            raise ValueError(f"pose0 must have shape (B, 3), got {pose0.shape}")
        b = pose0.shape[0]
        self._prev: np.ndarray | None = None
        self._t_prev: float | None = None
        self.missed = np.zeros(b, dtype=int)
        self.dropped: list[tuple[int, str]] = []
        self.out_of_range = np.zeros(b, dtype=int)
        self.false_reported = np.zeros(b, dtype=int)

    def sense(self, t: float, true_pose: np.ndarray, rng: np.random.Generator) -> RulerReading:
        """The ruler's report at time ``t`` (s) for true poses ``true_pose`` (B, 3).

        Parameters
        ----------
        t : float
            Time, s.
        true_pose : numpy.ndarray
            True poses (B, 3) of the plant, m, m, rad.
        rng : numpy.random.Generator
            Source of the simulated sensor noise.
        """
        r = self.ruler
        pose = np.asarray(true_pose, dtype=float)
        b = pose.shape[0]
        prev, t_prev = self._prev, self._t_prev
        self._prev, self._t_prev = pose.copy(), float(t)
        res = min(r.sample_period, float(t) - t_prev) if t_prev is not None else r.sample_period
        if prev is None or not float(t) > t_prev:
            return _empty_reading(float(t), b, res)
        dt = float(t) - t_prev
        rows, laterals, fracs, truths = [], [], [], []
        if self._xy.shape[0]:
            l0, a0 = ruler_coordinates(prev, self._xy, r.offset)
            l1, a1 = ruler_coordinates(pose, self._xy, r.offset)
            crossed = (l0 > 0.0) & (l1 <= 0.0)
            f = np.where(crossed, l0 / np.where(crossed, l0 - l1, 1.0), 0.0)
            lat = a0 + f * (a1 - a0)
            seen = crossed & (np.abs(lat) <= r.half_length)
            self.out_of_range += (crossed & ~seen & (np.abs(lat) <= r.length)).sum(axis=1)
            run, idx = np.nonzero(seen)
            if run.size:
                miss = rng.random(run.size) < r.miss_rate
                np.add.at(self.missed, run[miss], 1)
                self.dropped += [(int(c), self.markers[k].name)
                                 for c, k in zip(run[miss], idx[miss], strict=True)]  # fmt: skip
                keep = ~miss
                rows.append(run[keep])
                laterals.append(lat[run[keep], idx[keep]])
                fracs.append(f[run[keep], idx[keep]])
                truths.append(idx[keep])
        if r.false_rate > 0.0:
            # distance travelled by the bar's centre over the period
            c0 = prev[:, :2] + r.offset * np.stack([np.cos(prev[:, 2]), np.sin(prev[:, 2])], 1)
            c1 = pose[:, :2] + r.offset * np.stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])], 1)
            n_false = rng.poisson(r.false_rate * np.hypot(*(c1 - c0).T))
            if n_false.any():
                run = np.repeat(np.arange(b), n_false)
                self.false_reported += n_false
                rows.append(run)
                laterals.append(rng.uniform(-r.half_length, r.half_length, run.size))
                fracs.append(rng.random(run.size))
                truths.append(np.full(run.size, FALSE_MARKER))
        if not rows:
            return _empty_reading(float(t), b, res)
        run = np.concatenate(rows)
        lat = np.concatenate(laterals)
        frac = np.concatenate(fracs)
        truth = np.concatenate(truths)
        meas = lat + r.noise_std * rng.standard_normal(run.size)
        if r.pitch > 0.0:
            meas = r.pitch * np.round(meas / r.pitch)
        meas = np.clip(meas, -r.half_length, r.half_length)
        age_true = (1.0 - frac) * dt
        age = res * np.floor(age_true / res + 1e-12)
        # earliest crossing first within each chair, then pack into (B, K) slots
        order = np.lexsort((-age_true, run))
        run, meas, age, truth = run[order], meas[order], age[order], truth[order]
        counts = np.bincount(run, minlength=b)
        k = int(counts.max())
        slot = np.arange(run.size) - np.repeat(np.cumsum(counts) - counts, counts)
        out = _empty_reading(float(t), b, res, k)
        out.lateral[run, slot] = meas
        out.age[run, slot] = age
        out.valid[run, slot] = True
        out.truth[run, slot] = truth
        return out


def _empty_reading(t: float, b: int, res: float, k: int = 0) -> RulerReading:
    return RulerReading(
        t=t,
        lateral=np.full((b, k), np.nan),
        age=np.zeros((b, k)),
        age_resolution=float(res),
        valid=np.zeros((b, k), dtype=bool),
        truth=np.full((b, k), -2, dtype=int),
    )


def place_markers(
    path: PathLike,
    spacing: float,
    *,
    first: float | None = None,
    lateral: float = 0.0,
    prefix: str = "M",
) -> tuple[Marker, ...]:
    """Markers along a path every ``spacing`` metres of arc length.

    Parameters
    ----------
    path : PathLike
        The planned path (e.g. ``trajectory.path``).
    spacing : float
        Arc length between markers, m (> 0).
    first : float, optional
        Arc length of the first marker, m; default ``spacing / 2``.
    lateral : float
        Offset of every marker to the left of the path, m.
    prefix : str
        Names are ``prefix1, prefix2, …``.

    Returns
    -------
    tuple of Marker
        In the order they are passed, the last no further than the path's end.
    """
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise ValueError(f"spacing must be positive, got {spacing!r}")
    first = 0.5 * spacing if first is None else float(first)
    if not 0.0 <= first <= path.length:
        raise ValueError(f"first marker at {first!r} m is outside the path [0, {path.length}]")
    s = np.arange(first, path.length + 1e-9, spacing)
    g = path.evaluate(s)
    x = np.asarray(g.x) - lateral * np.sin(g.theta)
    y = np.asarray(g.y) + lateral * np.cos(g.theta)
    return tuple(Marker(f"{prefix}{i + 1}", float(xi), float(yi)) for i, (xi, yi) in
                 enumerate(zip(x, y, strict=True)))  # fmt: skip
