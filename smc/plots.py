"""Figures of a tracking run, like the paper's Fig. 9 (errors) and Figs. 11–12 (velocities).

Rendered with matplotlib's Agg canvas through :class:`matplotlib.figure.Figure` (no
pyplot state, no display needed).
"""

from __future__ import annotations

import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .simulation import SimulationResult

__all__ = ["tracking_figure", "plot_tracking"]


def tracking_figure(result: SimulationResult, run: int = 0, title: str | None = None) -> Figure:
    """Four panels: path (desired / true / estimated), errors xe, ye, θe against time
    (Fig. 9), linear velocities v_d, v_c, v_r (Fig. 11) and angular ω_d, ω_c, ω_r (Fig. 12).

    Parameters
    ----------
    result : SimulationResult
        The batch.
    run : int
        Which run to draw.
    title : str, optional
        Figure title.
    """
    fig = Figure(figsize=(12, 8.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax_xy, ax_e, ax_v, ax_w = fig.subplots(2, 2).ravel()
    t = result.t - result.t[0]
    tf = result.t_fast - result.t_fast[0]

    ax_xy.plot(result.x_d[run], result.y_d[run], "k-", lw=1.2, label="desired")
    ax_xy.plot(result.x_true[run], result.y_true[run], "C0-", lw=1.0, label="real")
    ax_xy.plot(result.x_est[run], result.y_est[run], "C1--", lw=0.8, label="estimated")
    ax_xy.plot(result.x_true[run, 0], result.y_true[run, 0], "C0o", ms=5)
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    ax_xy.set_title("Path")
    ax_xy.legend(loc="best", fontsize=8)

    ax_e.plot(t, result.xe[run], label="$x_e$ [m]")
    ax_e.plot(t, result.ye[run], label="$y_e$ [m]")
    ax_e.plot(t, result.theta_e[run], label=r"$\theta_e$ [rad]")
    ax_e.axhline(0.0, color="k", lw=0.5)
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
    return fig


def plot_tracking(
    result: SimulationResult,
    path: str | os.PathLike,
    run: int = 0,
    title: str | None = None,
) -> None:
    """Write :func:`tracking_figure` as a PNG to ``path`` (format fixed to PNG, so a
    temporary file name without the extension works)."""
    fig = tracking_figure(result, run=run, title=title)
    fig.savefig(path, format="png", dpi=110)
