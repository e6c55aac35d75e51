"""Minimum-time parameterisation under per-segment ISO 2631 a_w, solved with CasADi/IPOPT.

Formulation
-----------
The path is cut at fixed arc lengths ``s_0 = 0 < s_1 < ... < s_N = length`` (every
waypoint is a grid node, each segment is split uniformly). At node ``i`` the decision
variables are the speed ``v_i`` and the tangential acceleration ``a_i``; on interval
``i`` they are its *duration* ``h_i``. Within an interval the jerk is constant,
``j_i = (a_{i+1} − a_i) / h_i``, so the motion is the exact triple integrator

    v_{i+1} = v_i + h_i (a_i + a_{i+1}) / 2
    s_{i+1} − s_i = v_i h_i + h_i² (2 a_i + a_{i+1}) / 6

(two equality constraints per interval). Because the grid is fixed in *space*, the
curvature κ_i and κ'_i at the nodes are data, not functions of the unknowns, and every
waypoint segment is a fixed set of intervals — the per-segment a_w constraint is smooth:

    ∫_seg (a_t² + a_n²) dt  ≤  (aw_max / k)² · T_seg,

with ``∫a_t² dt`` exact for the piecewise-linear a_t (``h (a_i² + a_i a_{i+1} + a_{i+1}²)/3``)
and ``∫a_n² dt`` by the trapezoid rule on ``a_n = v² κ``. Unlike the classic
``b = ṡ²`` spatial formulation, a rest-to-rest start with bounded jerk is finite
here: the first interval lasts ``(6 Δs / j_max)^{1/3}``.

Constraints, as *bounds* where they are bounds:

* ``0 ≤ v_i ≤ min(v_max, sqrt(a_max/|κ_i|), wheel limit of eq. 14)`` — speed, lateral
  acceleration and wheel speed in one bound per node;
* ``|a_i| ≤ a_max``; ``v_0 = v_N = a_0 = a_N = 0`` (rest, zero acceleration);
* ``|a_{i+1} − a_i| ≤ j_max h_i`` — tangential jerk, linear;
* ``|2 v_i a_i κ_i + v_i³ κ'_i| ≤ j_max`` — lateral jerk ``d(v²κ)/dt`` at the nodes;
* the per-segment a_w inequality above.

Objective: total time ``Σ h_i``. IPOPT (exact Hessian, ``expand=True``) from a
forward–backward heuristic start. The NLP is built once per grid layout and cached;
route data enter as parameters, so re-planning the same route (e.g. an a_w sweep) or
any route with the same layout reuses the solver.

Pointwise limits hold at the nodes; between nodes the sampled trajectory can exceed
them by a little (κ changes along an interval). ``margin`` tightens every limit by a
relative amount so that the *sampled* trajectory meets the user's limits.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from .geometry import PathLike
from .limits import Limits
from .profile import TimeProfile
from .timing import PlanningError, register
from .trajectory import Trajectory

__all__ = ["CasadiTiming", "Grid"]

_OK_STATUS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}


@dataclass(frozen=True)
class Grid:
    """The spatial grid: node arc lengths and which intervals belong to which segment.

    Attributes
    ----------
    s : numpy.ndarray
        Node arc lengths, m, shape (N + 1,).
    counts : tuple of int
        Number of intervals in each waypoint segment (sums to N).
    """

    s: np.ndarray
    counts: tuple[int, ...]

    @classmethod
    def for_path(
        cls, path: PathLike, ds: float, min_per_segment: int = 4, grading: int = 5
    ) -> Grid:
        """Uniform spacing close to ``ds`` (m) within each segment, every waypoint a node.

        The first and last metres are graded geometrically (``grading`` extra nodes at
        ``ds/2, ds/4, ...`` from the ends): starting and stopping with bounded jerk covers
        only centimetres, and a uniform grid would force one constant jerk over the whole
        first interval, which converges slowly in the trip time.
        """
        bounds = np.asarray(path.segment_bounds, dtype=float)
        counts, nodes = [], [np.array([0.0])]
        for s0, s1 in zip(bounds[:-1], bounds[1:], strict=True):
            n = max(min_per_segment, int(np.ceil((s1 - s0) / ds)))
            counts.append(n)
            nodes.append(np.linspace(s0, s1, n + 1)[1:])
        s = np.concatenate(nodes)
        if grading > 0:
            fine = (s[1] - s[0]) * 0.5 ** np.arange(grading, 0, -1)
            tail = (s[-1] - s[-2]) * 0.5 ** np.arange(1, grading + 1)
            s = np.concatenate([[0.0], fine, s[1:-1], s[-1] - tail, [s[-1]]])
            counts[0] += grading
            counts[-1] += grading
        return cls(s, tuple(counts))


@lru_cache(maxsize=16)
def _build_solver(counts: tuple[int, ...], max_iter: int, tol: float):
    """The NLP for one grid layout. Parameters: Δs (N), κ (N+1), κ' (N+1), aw² bound, j_max."""
    n = int(sum(counts))
    v = ca.SX.sym("v", n + 1)
    a = ca.SX.sym("a", n + 1)
    h = ca.SX.sym("h", n)
    ds = ca.SX.sym("ds", n)
    kap = ca.SX.sym("kappa", n + 1)
    dkap = ca.SX.sym("dkappa", n + 1)
    aw2 = ca.SX.sym("aw2")  # (aw_max / k)²
    jmax = ca.SX.sym("jmax")

    v0, v1, a0, a1 = v[:-1], v[1:], a[:-1], a[1:]
    speed = v1 - v0 - h * (a0 + a1) / 2
    advance = v0 * h + h**2 * (2 * a0 + a1) / 6 - ds
    jerk_lo = a1 - a0 + jmax * h  # ≥ 0
    jerk_hi = jmax * h - (a1 - a0)  # ≥ 0
    an = v**2 * kap
    jerk_n = 2 * v * a * kap + v**3 * dkap
    at2 = h * (a0**2 + a0 * a1 + a1**2) / 3
    an2 = h * (an[:-1] ** 2 + an[1:] ** 2) / 2
    aw_rows = []
    start = 0
    for c in counts:
        sl = slice(start, start + c)
        aw_rows.append(aw2 * ca.sum1(h[sl]) - ca.sum1(at2[sl] + an2[sl]))  # ≥ 0
        start += c
    g = ca.vertcat(speed, advance, jerk_lo, jerk_hi, jerk_n, *aw_rows)
    x = ca.vertcat(v, a, h)
    p = ca.vertcat(ds, kap, dkap, aw2, jmax)
    nlp = {"x": x, "p": p, "f": ca.sum1(h), "g": g}
    opts = {
        "expand": True,
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": tol,
        "ipopt.mu_strategy": "adaptive",
    }
    solver = ca.nlpsol("comfort_time", "ipopt", nlp, opts)
    return solver, n


@register("casadi")
class CasadiTiming:
    """Minimum trip time under per-segment a_w, v, a, jerk and wheel-speed limits.

    Parameters
    ----------
    ds : float
        Target grid spacing along the path, m (each segment is split uniformly).
    min_per_segment : int
        Fewest intervals in a segment.
    margin : float
        Relative tightening applied to every limit inside the optimisation so the
        sampled trajectory meets the nominal limits between grid nodes.
    max_iter : int
        IPOPT iteration limit.
    tol : float
        IPOPT convergence tolerance.
    """

    name = "casadi"

    def __init__(
        self,
        ds: float = 0.25,
        min_per_segment: int = 4,
        margin: float = 0.01,
        max_iter: int = 3000,
        tol: float = 1e-8,
    ) -> None:
        if not ds > 0.0:
            raise ValueError(f"ds must be positive, got {ds!r}")
        if not 0.0 <= margin < 0.5:
            raise ValueError(f"margin must be in [0, 0.5), got {margin!r}")
        self.ds = float(ds)
        self.min_per_segment = int(min_per_segment)
        self.margin = float(margin)
        self.max_iter = int(max_iter)
        self.tol = float(tol)

    def parameterize(self, path: PathLike, limits: Limits) -> Trajectory:
        """Time the motion along ``path``; see the module docstring for the NLP.

        Raises
        ------
        PlanningError
            If IPOPT does not report success (the status is in ``error.status``).
        """
        t_start = time.perf_counter()
        grid = Grid.for_path(path, self.ds, self.min_per_segment)
        solver, n = _build_solver(grid.counts, self.max_iter, self.tol)
        geo = path.evaluate(grid.s)
        kappa, dkappa = np.asarray(geo.kappa, float), np.asarray(geo.dkappa, float)
        shrink = 1.0 - self.margin
        tight = Limits(
            aw_max=limits.aw_max * shrink,
            v_max=limits.v_max * shrink,
            a_max=limits.a_max * shrink,
            jerk_max=limits.jerk_max * shrink,
            k_factor=limits.k_factor,
            vehicle=limits.vehicle,
        )
        cap = tight.speed_cap(_local_max_abs(kappa))
        ds = np.diff(grid.s)

        lbv, ubv = np.zeros(n + 1), cap.copy()
        ubv[0] = ubv[-1] = 0.0
        lba, uba = np.full(n + 1, -tight.a_max), np.full(n + 1, tight.a_max)
        lba[0] = uba[0] = lba[-1] = uba[-1] = 0.0
        lbh, ubh = np.full(n, 1e-4), np.full(n, np.inf)
        n_seg = len(grid.counts)
        lbg = np.concatenate(
            [np.zeros(2 * n), np.zeros(2 * n), np.full(n + 1, -tight.jerk_max), np.zeros(n_seg)]
        )
        ubg = np.concatenate(
            [
                np.zeros(2 * n),
                np.full(2 * n, np.inf),
                np.full(n + 1, tight.jerk_max),
                np.full(n_seg, np.inf),
            ]
        )
        params = np.concatenate(
            [ds, kappa, dkappa, [(tight.aw_max / limits.k_factor) ** 2], [tight.jerk_max]]
        )
        x0 = _initial_guess(grid.s, cap, tight)
        sol = solver(
            x0=x0,
            p=params,
            lbx=np.concatenate([lbv, lba, lbh]),
            ubx=np.concatenate([ubv, uba, ubh]),
            lbg=lbg,
            ubg=ubg,
        )
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        if status not in _OK_STATUS:
            raise PlanningError(
                f"IPOPT did not converge ({status}) after {stats.get('iter_count', '?')} "
                f"iterations on a {n}-interval grid; try a coarser --ds or looser limits",
                status=status,
            )
        xs = np.asarray(sol["x"]).ravel()
        v, a, h = xs[: n + 1], xs[n + 1 : 2 * n + 2], xs[2 * n + 2 :]
        v = np.maximum(v, 0.0)
        t = np.concatenate([[0.0], np.cumsum(h)])
        jerk = np.diff(a) / h
        profile = TimeProfile.from_knots(t, grid.s, v, a, jerk)
        elapsed = time.perf_counter() - t_start
        info = {
            "solver": "ipopt",
            "status": status,
            "iterations": int(stats.get("iter_count", -1)),
            "intervals": n,
            "ds_m": self.ds,
            "margin": self.margin,
        }
        return Trajectory(
            path=path,
            profile=profile,
            limits=limits,
            method=self.name,
            planning_time_s=elapsed,
            info=info,
        )


def _local_max_abs(kappa: np.ndarray) -> np.ndarray:
    """|κ| at each node, raised to the larger neighbour so caps hold between nodes."""
    k = np.abs(kappa)
    out = k.copy()
    out[:-1] = np.maximum(out[:-1], k[1:])
    out[1:] = np.maximum(out[1:], k[:-1])
    return out


def _initial_guess(s: np.ndarray, cap: np.ndarray, limits: Limits) -> np.ndarray:
    """A gentle, roughly feasible start: forward–backward pass at a low acceleration.

    The acceleration used is a quarter of ``aw_max/k`` so the a_w rows start feasible;
    the optimiser then speeds things up.
    """
    a_lim = 0.25 * limits.aw_max / limits.k_factor
    ds = np.diff(s)
    v2 = np.minimum(cap, 0.9 * limits.v_max) ** 2
    v2[0] = v2[-1] = 0.0
    for i in range(1, v2.size):
        v2[i] = min(v2[i], v2[i - 1] + 2 * a_lim * ds[i - 1])
    for i in range(v2.size - 2, -1, -1):
        v2[i] = min(v2[i], v2[i + 1] + 2 * a_lim * ds[i])
    v = np.sqrt(v2)
    # Durations from the mean speed; never shorter than a jerk-limited start would allow.
    vm = 0.5 * (v[:-1] + v[1:])
    h = np.maximum(ds / np.maximum(vm, 1e-3), (6.0 * ds / limits.jerk_max) ** (1.0 / 3.0) * 0.5)
    a = np.zeros_like(v)
    a[1:-1] = (v[2:] - v[:-2]) / (h[1:] + h[:-1])
    return np.concatenate([v, a, h])
