"""Comfort figures of a trajectory: per-segment ISO 2631 a_w (Fig. 6) and the report.

The per-segment r.m.s. values are integrals over the exact time profile (Gauss–Legendre
on every piece between knots and segment ends), not sums over output samples, so they
do not depend on ``--dt``. The frequency-weighted view filters the sampled a_t and a_n
with ISO 2631-1's Wd weighting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import iso2631
from .trajectory import Trajectory

__all__ = ["SegmentComfort", "Peaks", "segment_comfort", "peaks", "weighted_aw", "plan_report"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(6)


@dataclass(frozen=True)
class SegmentComfort:
    """ISO 2631 figures of one waypoint segment (SI units).

    Attributes
    ----------
    name : str
        Segment name, e.g. ``"AB"``.
    length_m, duration_s : float
        Arc length (m) and time spent in it (s).
    a_wx, a_wy : float
        r.m.s. of the longitudinal a_t and lateral a_n accelerations over the segment, m/s².
    a_w : float
        Overall value of eq. 15 with the trajectory's k factor, m/s².
    comfort : str
        ISO 2631-1 reaction label for ``a_w``.
    """

    name: str
    length_m: float
    duration_s: float
    a_wx: float
    a_wy: float
    a_w: float
    comfort: str

    def as_dict(self) -> dict:
        """Plain-JSON form (the report's ``segments`` entries)."""
        return {
            "name": self.name,
            "length_m": self.length_m,
            "duration_s": self.duration_s,
            "a_wx": self.a_wx,
            "a_wy": self.a_wy,
            "a_w": self.a_w,
            "comfort": self.comfort,
        }


@dataclass(frozen=True)
class Peaks:
    """Largest magnitudes along a sampled trajectory (SI units)."""

    v: float
    a_t: float
    a_n: float
    jerk_t: float
    jerk_n: float
    wheel_speed: float

    def as_dict(self) -> dict:
        """Plain-JSON form."""
        return {
            "v": self.v,
            "a_t": self.a_t,
            "a_n": self.a_n,
            "jerk_t": self.jerk_t,
            "jerk_n": self.jerk_n,
            "wheel_speed": self.wheel_speed,
        }


def _integrate_sq(traj: Trajectory, t0: float, t1: float) -> tuple[float, float]:
    """∫a_t² dt and ∫a_n² dt over [t0, t1], exact up to Gauss–Legendre on each piece."""
    knots = traj.profile.t
    cuts = np.concatenate([[t0], knots[(knots > t0) & (knots < t1)], [t1]])
    lo, hi = cuts[:-1], cuts[1:]
    half = 0.5 * (hi - lo)
    # Evaluate just inside each piece so a jump of a at a knot takes the right side.
    tt = (0.5 * (hi + lo))[:, None] + half[:, None] * _GL_X[None, :]
    smp = traj.at(tt.ravel())
    w = (half[:, None] * _GL_W[None, :]).ravel()
    return float(np.sum(w * smp.a_t**2)), float(np.sum(w * smp.a_n**2))


def segment_comfort(traj: Trajectory) -> tuple[SegmentComfort, ...]:
    """ISO 2631 a_w of every waypoint segment of ``traj`` (Fig. 6)."""
    bounds = np.asarray(traj.path.segment_bounds, dtype=float)
    times = traj.profile.time_at(bounds)
    times[0], times[-1] = traj.profile.start_time, traj.profile.end_time
    out = []
    k = traj.limits.k_factor
    for name, s0, s1, t0, t1 in zip(
        traj.path.segment_names, bounds[:-1], bounds[1:], times[:-1], times[1:], strict=True
    ):
        dur = float(t1 - t0)
        if dur > 0:
            it, inn = _integrate_sq(traj, float(t0), float(t1))
            a_wx, a_wy = np.sqrt(it / dur), np.sqrt(inn / dur)
        else:
            a_wx = a_wy = 0.0
        a_w = iso2631.overall_aw(a_wx, a_wy, k=k)
        out.append(
            SegmentComfort(
                name=name,
                length_m=float(s1 - s0),
                duration_s=dur,
                a_wx=float(a_wx),
                a_wy=float(a_wy),
                a_w=float(a_w),
                comfort=iso2631.comfort_class(a_w).label,
            )
        )
    return tuple(out)


def peaks(traj: Trajectory, dt: float = 0.01) -> Peaks:
    """Peak speed, accelerations, jerks and wheel speed of ``traj`` sampled at ``dt``."""
    smp = traj.sample(dt)
    w_r, w_l = traj.limits.vehicle.wheel_speeds(smp.v, smp.omega)
    return Peaks(
        v=float(np.max(np.abs(smp.v))),
        a_t=float(np.max(np.abs(smp.a_t))),
        a_n=float(np.max(np.abs(smp.a_n))),
        jerk_t=float(np.max(np.abs(smp.jerk))),
        jerk_n=float(np.max(np.abs(smp.jerk_n))),
        wheel_speed=float(np.max(np.maximum(np.abs(w_r), np.abs(w_l)))),
    )


def weighted_aw(traj: Trajectory, fs_hz: float = 100.0) -> dict:
    """Frequency-weighted (Wd) view of the whole trip: per-axis r.m.s., a_w, MTVV, VDV.

    Sampled at ``fs_hz``; the weighting filter starts from rest, which the trajectory
    does too, so there is no start transient to discard.
    """
    # Uniform samples only: the filter assumes a fixed rate (no appended final instant).
    n = int(np.floor(traj.duration * fs_hz)) + 1
    smp = traj.at(traj.profile.start_time + np.arange(n) / fs_hz)
    fig = iso2631.weighted_figures(smp.a_t, smp.a_n, None, fs_hz, k=traj.limits.k_factor)
    return fig.as_dict()


def plan_report(traj: Trajectory, verification=None, dt: float = 0.01) -> dict:
    """The JSON report of one planned trajectory.

    Keys: ``method``, ``duration_s``, ``length_m``, ``planning_time_s``, ``limits``,
    ``segments`` (list of :meth:`SegmentComfort.as_dict`), ``worst_segment_a_w``,
    ``frequency_weighted``, ``peaks``, ``solver`` (method diagnostics) and, if given,
    ``verification``.
    """
    segs = segment_comfort(traj)
    rep = {
        "method": traj.method,
        "duration_s": traj.duration,
        "length_m": traj.length,
        "planning_time_s": traj.planning_time_s,
        "limits": traj.limits.as_dict(),
        "segments": [s.as_dict() for s in segs],
        "worst_segment_a_w": max(s.a_w for s in segs),
        "frequency_weighted": weighted_aw(traj),
        "peaks": peaks(traj, dt).as_dict(),
        "solver": dict(traj.info),
    }
    if verification is not None:
        rep["verification"] = verification.as_dict()
    return rep
