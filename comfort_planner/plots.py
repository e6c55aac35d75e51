"""Figures of a plan: the path (Fig. 4), profiles (Fig. 5), per-segment a_w (Fig. 6).

Every function takes a :class:`matplotlib.axes.Axes` to draw into, so notebooks can
compose them; :func:`plan_figure` and :func:`comparison_figure` make the CLI's PNGs.
Import is headless-safe: the CLI selects the Agg backend before importing pyplot.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .comfort import SegmentComfort, segment_comfort
from .trajectory import Trajectory

__all__ = [
    "plot_path",
    "plot_profiles",
    "plot_segment_aw",
    "plan_figure",
    "comparison_figure",
]


def plot_path(ax, traj: Trajectory, waypoints=None, ds: float = 0.02) -> None:
    """Path in the plane with the waypoints as labelled circles (Fig. 4)."""
    s = np.arange(0.0, traj.length + ds, ds)
    g = traj.path.evaluate(np.minimum(s, traj.length))
    ax.plot(g.x, g.y, "-", lw=1.5, label="smooth path")
    if waypoints is not None:
        ax.plot(waypoints.xy[:, 0], waypoints.xy[:, 1], "o", ms=11, mfc="none", mec="C3")
        for name, (x, y) in zip(waypoints.names, waypoints.xy, strict=True):
            ax.annotate(name, (x, y), xytext=(6, 6), textcoords="offset points", color="C3")
    else:
        b = traj.path.evaluate(np.asarray(traj.path.segment_bounds))
        ax.plot(b.x, b.y, "o", ms=9, mfc="none", mec="C3")
    _mark_stops_on_path(ax, traj)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Path (cf. Fig. 4)")
    ax.grid(True, alpha=0.3)


def plot_profiles(ax_v, ax_a, traj: Trajectory, dt: float = 0.01, label: str = "") -> None:
    """v and ω on ``ax_v``, a_t and a_n on ``ax_a``, against time (Fig. 5)."""
    smp = traj.sample(dt)
    sfx = f" {label}" if label else ""
    ax_v.plot(smp.t, smp.v, label=f"v [m/s]{sfx}")
    ax_v.plot(smp.t, smp.omega, label=f"ω [rad/s]{sfx}")
    ax_a.plot(smp.t, smp.a_t, label=f"a_t [m/s²]{sfx}")
    ax_a.plot(smp.t, smp.a_n, label=f"a_n [m/s²]{sfx}")
    for ax, title in ((ax_v, "Velocities (cf. Fig. 5)"), (ax_a, "Accelerations (cf. Fig. 5)")):
        _mark_stops_in_time(ax, traj)
        ax.set_xlabel("t [s]")
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")


def _stop_places(traj: Trajectory) -> np.ndarray:
    """Arc lengths (m) of the designed stops and dwells of ``traj`` (boundary.py)."""
    dwell = [float(d["s"]) for d in traj.info.get("dwell", [])]
    return np.unique(np.asarray(list(getattr(traj, "stops", ())) + dwell, dtype=float))


def _mark_stops_on_path(ax, traj: Trajectory) -> None:
    s = _stop_places(traj)
    if s.size:
        g = traj.path.evaluate(s)
        ax.plot(g.x, g.y, "s", ms=8, color="k", label="stop (v = 0)")
        ax.legend(fontsize=8, loc="best")


def _mark_stops_in_time(ax, traj: Trajectory) -> None:
    """Shade each dwell and mark each stop instant."""
    s = _stop_places(traj)
    if not s.size:
        return
    dwell = {round(float(d["s"]), 9): float(d["dwell_s"]) for d in traj.info.get("dwell", [])}
    arrive = traj.profile.time_at(s)
    for si, ti in zip(s, arrive, strict=True):
        d = dwell.get(round(float(si), 9), 0.0)
        if d > 0.0:
            ax.axvspan(ti, ti + d, color="0.85", zorder=0)
        ax.axvline(ti, color="0.4", lw=0.8, ls=":")


def plot_segment_aw(
    ax,
    segments: Mapping[str, Sequence[SegmentComfort]],
    aw_max: float,
) -> None:
    """Per-segment a_w bars for one or more methods, with the bound (Fig. 6)."""
    names = [s.name for s in next(iter(segments.values()))]
    x = np.arange(len(names))
    width = 0.8 / len(segments)
    for i, (label, segs) in enumerate(segments.items()):
        ax.bar(x + (i - (len(segments) - 1) / 2) * width, [s.a_w for s in segs], width, label=label)
    ax.axhline(aw_max, color="k", ls="--", lw=1, label=f"bound {aw_max:g} m/s²")
    ax.set_xticks(x, names)
    ax.set_ylabel("a_w [m/s²]")
    ax.set_title("r.m.s. acceleration per segment (cf. Fig. 6)")
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)


def plan_figure(traj: Trajectory, waypoints=None):
    """One figure with Figs. 4–6 for a single plan."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 9), constrained_layout=True)
    plot_path(axes[0, 0], traj, waypoints)
    plot_segment_aw(axes[0, 1], {traj.method: segment_comfort(traj)}, traj.limits.aw_max)
    plot_profiles(axes[1, 0], axes[1, 1], traj)
    fig.suptitle(f"{traj.method}: {traj.duration:.2f} s over {traj.length:.2f} m")
    return fig


def comparison_figure(trajs: Mapping[str, Trajectory], waypoints=None):
    """Speed profiles and per-segment a_w of several methods on the same path."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(13, 9), constrained_layout=True)
    first = next(iter(trajs.values()))
    plot_path(axes[0, 0], first, waypoints)
    plot_segment_aw(
        axes[0, 1], {k: segment_comfort(t) for k, t in trajs.items()}, first.limits.aw_max
    )
    for name, traj in trajs.items():
        smp = traj.sample(0.01)
        axes[1, 0].plot(smp.s, smp.v, label=f"{name} ({traj.duration:.1f} s)")
        axes[1, 1].plot(smp.t, smp.jerk, label=name, lw=0.8)
    axes[1, 0].set_xlabel("s [m]")
    axes[1, 0].set_ylabel("v [m/s]")
    axes[1, 0].set_title("Speed along the path")
    axes[1, 1].set_xlabel("t [s]")
    axes[1, 1].set_ylabel("tangential jerk [m/s³]")
    axes[1, 1].set_title("Tangential jerk (toppra: acceleration jumps, not drawn)")
    for ax in axes[1]:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return fig
