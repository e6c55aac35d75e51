"""Figures of a tracking run, like the paper's Fig. 9 (errors) and Figs. 11–12 (velocities),
and of marker navigation: Fig. 10 (paths with the markers), Fig. 13 (longitudinal and
lateral errors with the correction jumps at detections) and odometry drift against the EKF.

Rendered with matplotlib's Agg canvas through :class:`matplotlib.figure.Figure` (no
pyplot state, no display needed).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from smc.ekf import MarkerEKF
from smc.metrics import position_error
from smc.simulation import SimulationResult
from smc.track import TrackResult

__all__ = [
    "tracking_figure",
    "plot_tracking",
    "markers_paths_figure",
    "marker_errors_figure",
    "drift_figure",
]


def _ekf(result) -> MarkerEKF | None:
    est = getattr(result, "estimator", None)
    return est if isinstance(est, MarkerEKF) else None


def _draw_markers(ax, ekf: MarkerEKF, run: int = 0, label: bool = True) -> None:
    xy = np.array([[m.x, m.y] for m in ekf.markers])
    ax.plot(xy[:, 0], xy[:, 1], "o", mfc="none", mec="C3", ms=9, mew=1.2,
            label="markers" if label else None)  # fmt: skip
    log = ekf.log
    rej = (log.run == run) & ~log.accepted
    if rej.any():
        # where the rejected detection was, as the filter saw it: ruler centre + lateral
        pose = log.pose_before[rej]
        d = ekf.ruler.offset
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        x = pose[:, 0] + d * c - log.lateral[rej] * s
        y = pose[:, 1] + d * s + log.lateral[rej] * c
        ax.plot(x, y, "x", color="C3", ms=6, label="rejected detections" if label else None)


def _detection_times(ekf: MarkerEKF, run: int, accepted: bool) -> np.ndarray:
    log = ekf.log
    return log.t[(log.run == run) & (log.accepted == accepted)]


def _nav_intervals(ekf: MarkerEKF, run: int, t_end: float) -> list[tuple[float, float, str]]:
    """(start, end, state) of the intervals the navigation was not ``ok`` (issue 24)."""
    out, start, state = [], None, "ok"
    for e in ekf.integrity_events:
        if e.run != run or e.state.label == state:
            continue
        if start is not None:
            out.append((start, e.t, state))
        start, state = (e.t, e.state.label) if e.state.label != "ok" else (None, "ok")
    if start is not None:
        out.append((start, t_end, state))
    return out


def _draw_navigation(ax, ekf: MarkerEKF, run: int, t0: float, t_end: float) -> None:
    """Shade the degraded (orange) and lost (red) intervals and mark the integrity
    decisions (gyro re-estimate, excluded marker) on an axis against time."""
    colours = {"degraded": "C1", "lost": "C3"}
    seen = set()
    for a, b, state in _nav_intervals(ekf, run, t_end):
        ax.axvspan(a - t0, b - t0, color=colours[state], alpha=0.15, lw=0,
                   label=None if state in seen else f"navigation {state}")  # fmt: skip
        seen.add(state)
    for e in ekf.integrity_events:
        if e.run == run and e.code in ("gyro-fault", "marker-excluded"):
            ax.axvline(e.t - t0, color="C1", lw=1.0, ls="--")
            ax.annotate(e.code, (e.t - t0, 1.0), xycoords=("data", "axes fraction"),
                        rotation=90, va="top", ha="right", fontsize=7, color="C1")  # fmt: skip


def tracking_figure(
    result: SimulationResult | TrackResult, run: int = 0, title: str | None = None
) -> Figure:
    """Four panels: path (desired / true / estimated), errors xe, ye, θe against time
    (Fig. 9), linear velocities v_d, v_c, v_r (Fig. 11) and angular ω_d, ω_c, ω_r (Fig. 12);
    for a :class:`~smc.track.TrackResult` a fifth: the a_w of every waypoint segment,
    planned (bars) beside tracked (markers: the chair's true 5 ms accelerations over the
    segment's planned window), the bound drawn, the recovery segments hatched
    (:func:`comfort_planner.plots.plan.plot_segment_aw`).

    Parameters
    ----------
    result : SimulationResult or TrackResult
        The batch; a :class:`~smc.track.TrackResult` of marker navigation also shows
        the markers, the instants of accepted detections and, with the integrity
        monitor, the intervals its navigation was degraded (orange) or lost (red) and
        its decisions (gyro re-estimate, marker excluded) on the error panel.
    run : int
        Which run to draw.
    title : str, optional
        Figure title.
    """
    ekf = _ekf(result)
    track = result if isinstance(result, TrackResult) and result.segments else None
    ekf_run = run  # the run in the estimator's batch (a TrackResult is one of a batch)
    if isinstance(result, TrackResult):
        ekf_run = result.run
        result = result.simulation
    fig = Figure(figsize=(12, 12 if track is not None else 8.5), layout="constrained")
    FigureCanvasAgg(fig)
    if track is None:
        ax_xy, ax_e, ax_v, ax_w = fig.subplots(2, 2).ravel()
    else:
        grid = fig.add_gridspec(3, 2, height_ratios=(1.0, 1.0, 0.8))
        ax_xy, ax_e = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
        ax_v, ax_w = fig.add_subplot(grid[1, 0]), fig.add_subplot(grid[1, 1])
        _segment_panel(fig.add_subplot(grid[2, :]), track)
    t = result.t - result.t[0]
    tf = result.t_fast - result.t_fast[0]

    ax_xy.plot(result.x_d[run], result.y_d[run], "k-", lw=1.2, label="desired")
    ax_xy.plot(result.x_true[run], result.y_true[run], "C0-", lw=1.0, label="real")
    ax_xy.plot(result.x_est[run], result.y_est[run], "C1--", lw=0.8, label="estimated")
    ax_xy.plot(result.x_true[run, 0], result.y_true[run, 0], "C0o", ms=5)
    if ekf is not None:
        _draw_markers(ax_xy, ekf, ekf_run)
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    ax_xy.set_title("Path")
    ax_xy.legend(loc="best", fontsize=8)

    ax_e.plot(t, result.xe[run], label="$x_e$ [m]")
    ax_e.plot(t, result.ye[run], label="$y_e$ [m]")
    ax_e.plot(t, result.theta_e[run], label=r"$\theta_e$ [rad]")
    ax_e.axhline(0.0, color="k", lw=0.5)
    if ekf is not None:
        for td in _detection_times(ekf, ekf_run, True):
            ax_e.axvline(td - result.t[0], color="C3", lw=0.5, ls=":")
        _draw_navigation(ax_e, ekf, ekf_run, float(result.t[0]), float(result.t[-1]))
    ax_e.set_xlabel("t [s]")
    ax_e.set_title("Tracking errors (cf. Fig. 9)")
    ax_e.legend(loc="best", fontsize=8)

    ax_v.plot(t, result.v_d[run], "k-", label="$v_d$")
    ax_v.step(t, result.v_c[run], "C1-", where="post", lw=0.8, label="$v_c$")
    ax_v.plot(tf, result.v_fast[run], "C0-", lw=0.8, label="$v_r$")
    ax_v.set_xlabel("t [s]")
    ax_v.set_ylabel("[m/s]")
    ax_v.set_title("Linear velocity (cf. Fig. 11)")
    ax_v.legend(loc="best", fontsize=8)

    ax_w.plot(t, result.omega_d[run], "k-", label=r"$\omega_d$")
    ax_w.step(t, result.omega_c[run], "C1-", where="post", lw=0.8, label=r"$\omega_c$")
    ax_w.plot(tf, result.omega_fast[run], "C0-", lw=0.8, label=r"$\omega_r$")
    ax_w.set_xlabel("t [s]")
    ax_w.set_ylabel("[rad/s]")
    ax_w.set_title("Angular velocity (cf. Fig. 12)")
    ax_w.legend(loc="best", fontsize=8)
    for ax in (ax_e, ax_v, ax_w):
        ax.grid(True, lw=0.3)
        ax.set_xlim(0.0, float(t[-1]) if t.size > 1 else 1.0)
    e0 = np.asarray(result.init_error[run])
    fig.suptitle(
        title or f"{result.controller}: initial error ({e0[0]:g} m, {e0[1]:g} m, {e0[2]:g} rad)"
    )
    if track is not None:
        from comfort_planner.plots.layout import declutter

        declutter(fig)  # the segment names, thinned if they would touch
    return fig


def _segment_panel(ax, track: TrackResult) -> None:
    """Planned against tracked a_w per segment (Fig. 6's bars with the run's markers)."""
    from comfort_planner.comfort.iso2631 import comfort_class
    from comfort_planner.comfort.segments import SegmentComfort
    from comfort_planner.plots.plan import plot_segment_aw

    segs = track.segments
    k = track.k_factor
    planned = [
        SegmentComfort(
            name=sg.name,
            length_m=float("nan"),
            duration_s=sg.t1_s - sg.t0_s,
            a_wx=float("nan"),
            a_wy=float("nan"),
            a_w=sg.planned_a_w,
            comfort=comfort_class(sg.planned_a_w).label,
            k_factor=k,
        )  # fmt: skip
        for sg in segs
    ]
    bound = next((sg.bound for sg in segs if sg.bound is not None), None)
    plot_segment_aw(
        ax,
        {"planned": planned},
        bound if bound is not None else float(max(sg.planned_a_w for sg in segs)),
        tracked={f"tracked (true 5 ms motion, k = {k:g})": [sg.a_w for sg in segs]},
    )
    recovery = [i for i, sg in enumerate(segs) if not sg.judged]
    if recovery and ax.containers:
        bars = ax.containers[0]
        for i in recovery:
            bars[i].set_hatch("//")
            bars[i].set_alpha(0.5)
    over = sum(1 for sg in segs if not sg.ok)
    judged = sum(1 for sg in segs if sg.judged)
    ax.set_title(
        f"a_w per segment: planned bars, tracked markers; {over} of {judged} judged "
        "segments above the bound" + ("; hatched: recovery, not judged" if recovery else ""),
        fontsize=10,
    )


def plot_tracking(
    result: SimulationResult | TrackResult,
    path: str | os.PathLike,
    run: int = 0,
    title: str | None = None,
    format: str = "png",  # noqa: A002 (matplotlib's name)
) -> None:
    """Write :func:`tracking_figure` to ``path`` in ``format`` (given explicitly, so a
    temporary file name without the extension works).

    Parameters
    ----------
    result : SimulationResult or TrackResult
        The run.
    path : str or os.PathLike
        Destination file.
    run : int
        Which run of the batch.
    title : str, optional
        Figure title.
    format : str
        ``"png"``, ``"svg"`` or ``"pdf"`` (see :func:`comfort_planner.plots.plan.figure_format`).
    """
    import matplotlib.pyplot as plt

    fig = tracking_figure(result, run=run, title=title)
    fig.savefig(path, format=format, dpi=110)
    plt.close(fig)


def _titles(results, titles):
    if titles is None:
        return [None] * len(results)
    if len(titles) != len(results):
        raise ValueError("one title per result")
    return list(titles)


def markers_paths_figure(
    results: Sequence[TrackResult], titles: Sequence[str] | None = None
) -> Figure:
    """Fig. 10: one panel per run with the desired, real (true) and estimated paths, the
    markers (circles) and the rejected detections (crosses).

    Parameters
    ----------
    results : sequence of TrackResult
        Marker-navigation runs, one panel each.
    titles : sequence of str, optional
        Panel titles.
    """
    fig = Figure(figsize=(7.5, 3.6 * len(results)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(len(results), 1))
    for ax, res, title in zip(axes, results, _titles(results, titles), strict=True):
        sim = res.simulation
        ax.plot(sim.x_d[0], sim.y_d[0], "k-", lw=1.2, label="desired")
        ax.plot(sim.x_true[0], sim.y_true[0], "C0-", lw=1.0, label="real")
        ax.plot(sim.x_est[0], sim.y_est[0], "C1--", lw=0.8, label="estimated")
        ekf = _ekf(res)
        if ekf is not None:
            _draw_markers(ax, ekf)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=7)
        if title:
            ax.set_title(title)
    return fig


def marker_errors_figure(
    results: Sequence[TrackResult], titles: Sequence[str] | None = None, truth: bool = True
) -> Figure:
    """Fig. 13: longitudinal x_e and lateral y_e (the controller's, from the estimated
    pose) against time, one panel per run; dotted lines mark accepted detections (the
    correction jumps), dashed curves the true-pose errors if ``truth``.

    Parameters
    ----------
    results : sequence of TrackResult
        Marker-navigation runs, one panel each.
    titles : sequence of str, optional
        Panel titles.
    truth : bool
        Also draw the true-pose errors.
    """
    fig = Figure(figsize=(9, 3.2 * len(results)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(len(results), 1))
    for ax, res, title in zip(axes, results, _titles(results, titles), strict=True):
        sim = res.simulation
        t = sim.t - sim.t[0]
        ax.plot(t, sim.xe[0], "C0-", lw=1.0, label="$x_e$ (longitudinal)")
        ax.plot(t, sim.ye[0], "C1-", lw=1.0, label="$y_e$ (lateral)")
        if truth:
            ax.plot(t, sim.xe_true[0], "C0--", lw=0.6, alpha=0.7, label="$x_e$ true")
            ax.plot(t, sim.ye_true[0], "C1--", lw=0.6, alpha=0.7, label="$y_e$ true")
        ekf = _ekf(res)
        if ekf is not None:
            for i, td in enumerate(_detection_times(ekf, 0, True)):
                ax.axvline(td - sim.t[0], color="C3", lw=0.6, ls=":",
                           label="marker detection" if i == 0 else None)  # fmt: skip
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("[m]")
        ax.set_xlim(0.0, float(t[-1]))
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=7, ncol=3)
        if title:
            ax.set_title(title)
    return fig


def drift_figure(results: Mapping[str, TrackResult], title: str | None = None) -> Figure:
    """‖true − estimated position‖ against the distance driven, one curve per labelled
    run (e.g. ``{"odometry": r1, "markers (EKF)": r2}``): dead-reckoning drift against
    the bounded error of the marker EKF.

    Parameters
    ----------
    results : Mapping[str, TrackResult]
        Label to run.
    title : str, optional
        Figure title.
    """
    fig = Figure(figsize=(8, 4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for label, res in results.items():
        sim = res.simulation
        dist = np.concatenate(
            [[0.0], np.cumsum(np.hypot(np.diff(sim.x_true[0]), np.diff(sim.y_true[0])))]
        )
        ax.plot(dist, np.maximum(position_error(sim)[0], 1e-4), lw=1.0, label=label)
    ax.set_xlabel("distance driven [m]")
    ax.set_ylabel("|true − estimated position| [m]")
    ax.set_yscale("log")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    return fig
