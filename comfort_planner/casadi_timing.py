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
and ``∫a_n² dt`` by Simpson's rule on ``a_n = v² κ`` (mid-interval speed exact, κ at the
arc-length midpoint). Unlike the classic
``b = ṡ²`` spatial formulation, a rest-to-rest start with bounded jerk is finite
here: the first interval lasts ``(6 Δs / j_max)^{1/3}``.

Constraints, as *bounds* where they are bounds:

* ``0 ≤ v_i ≤ min(v_max, sqrt(a_max/|κ|), wheel limit of eq. 14)`` with the largest |κ|
  of the adjacent intervals — speed, lateral acceleration and wheel speed, one bound;
* the same speed cap half-way through each interval, where the speed of an
  interval that turns from accelerating to braking peaks;
* ``|a_i| ≤ a_max``; ``(v_0, a_0)`` and ``(v_N, a_N)`` fixed to the start and end
  :class:`~comfort_planner.boundary.PathState` (rest by default; a free end only
  bounded), as bounds on those node variables;
  ``v ≥ 0.05 m/s`` at interior waypoints (no stop there);
* ``|a_{i+1} − a_i| ≤ j_max h_i`` — tangential jerk, linear;
* ``|2 v_i a_i κ + v_i³ κ'| ≤ j_max`` — lateral jerk ``d(v²κ)/dt`` — at every node on a
  curve (straights have none) for the four corners of the range of (κ, κ') over the
  two adjacent intervals (the expression is linear in κ and κ', so its extremes over
  that box are at corners);
* the per-segment a_w inequality above.

Objective: total time ``Σ h_i``. IPOPT (exact Hessian) from a forward–backward
heuristic start. The NLP is built once per grid layout and cached; route data enter as
parameters, so re-planning the same route (e.g. an a_w sweep) or any route with the
same layout reuses the solver.

Structured derivatives
----------------------
Every constraint row belongs to one grid interval (its five variables ``v_i, v_{i+1},
a_i, a_{i+1}, h_i``), to one curved node (``v_i, a_i``) or is a per-segment sum of
interval terms (a_w). So only two small kernels are differentiated symbolically: the
six outputs of one interval and the four lateral-jerk corners of one node, with their
dense Jacobians and the upper triangles of the Hessians of ``λ·kernel``. They are
evaluated over all intervals / curved nodes with ``Function.map`` and the global
constraint Jacobian and Hessian of the Lagrangian are assembled from the kernels'
nonzeros by one constant sparse scatter (duplicates — shared nodes, a_w sums — add
up), then handed to IPOPT through nlpsol's ``grad_f``, ``jac_g`` and ``hess_lag``. The
NLP, its optimum and IPOPT's iterates are the same as with CasADi differentiating the
whole expanded graph (still reachable as ``CasadiTiming(_legacy_nlp=True)`` for tests
and the benchmark); building it is an order of magnitude cheaper and its memory grows
linearly with the route.

Pointwise limits hold at the nodes; between nodes the trajectory can exceed them by a
little (κ changes along an interval). Every limit is therefore tightened by a relative
``margin``; after the solve the exact trajectory is checked against the nominal limits,
and if anything is over, the margin grows by the excess and the NLP is re-solved from
the previous solution.

The curvature data (κ, κ' envelopes per interval, and the points where lateral
acceleration, lateral jerk and wheel speed are checked after the solve) come from an
*adaptive* sampling of the path: 8 samples per grid interval, and every sub-interval
bisected again where κ' is not resolved (the midpoint's κ' differs from the mean of
its ends, or its κ from the cubic Hermite interpolant of the ends), down to µm. A
κ' spike of a few millimetres near a waypoint therefore enters both the NLP's
lateral-jerk bounds and the after-solve check. Speed, tangential acceleration and jerk
are checked exactly (closed form per knot interval), the per-segment a_w by
Gauss–Legendre on every knot interval. Finally the trajectory is passed through the
independent :func:`comfort_planner.verify` (finite differences of sampled positions);
a trajectory it rejects is not returned — :class:`PlanningError` names the limit.

Solver settings
---------------
IPOPT runs with ``fast_step_computation`` (it trusts MUMPS's solution of the KKT
system instead of recomputing its residual every iteration) and MUMPS with the AMF
fill-reducing ordering (``mumps_pivot_order = 2``) instead of its automatic choice:
on 120 random and hostile routes each kept the outcomes, the iteration counts and the
trip times (to 2e-14) of the default, at 0.82× the CPU time each (AMF: 0.8× at 200 and
800 waypoints, unchanged on A–L). The IPOPT in the casadi wheel links its
own OpenBLAS and OpenMP runtime, which otherwise start one spinning thread per core for
KKT systems far too small to gain from them (same wall time, up to twice the CPU on
2 cores, and oversubscribed cores when a campaign runs one planner per core). So before
the first solver is built, ``OMP_NUM_THREADS`` and ``OPENBLAS_NUM_THREADS`` are set to 1
*unless they are already set* — set them before the first plan to choose otherwise.
"""

from __future__ import annotations

import os
import time
import weakref
from dataclasses import dataclass
from functools import cache, lru_cache

import numpy as np

from . import sizing as _sizing
from ._tuning import state_at_arc_length
from .boundary import REST, EndBounds, PathState, require_feasible, start_zone
from .geometry import PathLike
from .limits import Limits
from .profile import TimeProfile
from .timing import PlanningError, register
from .trajectory import Trajectory

__all__ = ["CasadiTiming", "Grid", "KNOWN_LINEAR_SOLVERS"]

_OK_STATUS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}

#: Lowest speed allowed at an interior waypoint, m/s: the chair never stops there.
INTERIOR_SPEED_FLOOR = 0.05

#: IPOPT linear solvers that may be named. MUMPS is in every IPOPT build; whether the
#: installed IPOPT can load another is probed (once, with a 1-variable problem) when it
#: is first asked for.
KNOWN_LINEAR_SOLVERS = ("mumps", "ma27", "ma57", "ma77", "ma86", "ma97", "pardiso", "spral")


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
        cls,
        path: PathLike,
        ds: float,
        min_per_segment: int = 4,
        grading: int = 5,
        per_segment: int | None = None,
        graded: tuple[bool, bool] = (True, True),
    ) -> Grid:
        """Uniform spacing close to ``ds`` (m) within each segment, every waypoint a node.

        The first and last metres are graded geometrically (``grading`` extra nodes at
        ``ds/2, ds/4, ...`` from the ends): starting and stopping with bounded jerk covers
        only centimetres, and a uniform grid would force one constant jerk over the whole
        first interval, which converges slowly in the trip time.

        Parameters
        ----------
        path : PathLike
            The path.
        ds : float
            Target spacing, m.
        min_per_segment : int
            Fewest intervals in any segment.
        grading : int
            Extra geometrically graded nodes at each end.
        per_segment : int, optional
            Fixes the number of intervals of every segment instead (a layout that does
            not depend on the segment lengths, for re-planning horizons).
        graded : tuple of bool
            Which ends are graded (a rest end, and an end near a jerk-limited dip
            towards rest, see :func:`_dips_towards_rest`; a cruising end would get
            intervals too short to cross).
        """
        bounds = np.asarray(path.segment_bounds, dtype=float)
        counts, nodes = [], [np.array([0.0])]
        for s0, s1 in zip(bounds[:-1], bounds[1:], strict=True):
            # A length within rounding of a multiple of ds (a 12 m straight at 0.25 m)
            # must not gain an interval from its last bit.
            n = per_segment or max(min_per_segment, int(np.ceil((s1 - s0) / ds - 1e-9)))
            counts.append(n)
            nodes.append(np.linspace(s0, s1, n + 1)[1:])
        s = np.concatenate(nodes)
        g0, g1 = (grading if graded[0] else 0), (grading if graded[1] else 0)
        if g0 + g1 > 0:
            fine = (s[1] - s[0]) * 0.5 ** np.arange(g0, 0, -1)
            tail = (s[-1] - s[-2]) * 0.5 ** np.arange(1, g1 + 1)
            s = np.concatenate([[0.0], fine, s[1:-1], s[-1] - tail, [s[-1]]])
            counts[0] += g0
            counts[-1] += g1
        return cls(s, tuple(counts))

    @property
    def waypoint_nodes(self) -> np.ndarray:
        """Node index of every waypoint (first 0, last N)."""
        return np.concatenate([[0], np.cumsum(self.counts)])


# --------------------------------------------------------------------------- layout


@dataclass(frozen=True)
class _Layout:
    """Where every variable, parameter and constraint row of the NLP lives.

    Variables ``x = [v_0..v_N, a_0..a_N, h_0..h_{N-1}]`` (node speeds m/s, node
    accelerations m/s², interval durations s). Constraint rows, in this order: speed
    continuity (N), advance (N), jerk lower/upper (N + N), lateral jerk at the four
    corners of every curved node (4 × m, corner-major), mid-interval speed (N), a_w per
    segment. Parameters: Δs (N), κ at the nodes (N + 1) and interval midpoints (N), the
    corners (κ, κ') of every curved node (4 × [κ (m), κ' (m)]), (aw_max/k)², j_max.
    """

    counts: tuple[int, ...]
    curved: tuple[int, ...]

    @property
    def n(self) -> int:
        return int(sum(self.counts))

    @property
    def m(self) -> int:
        return len(self.curved)

    @property
    def nx(self) -> int:
        return 3 * self.n + 2

    @property
    def ng(self) -> int:
        return 5 * self.n + 4 * self.m + len(self.counts)

    @property
    def np(self) -> int:
        return 3 * self.n + 1 + 8 * self.m + 2

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(v, a, h)`` views of a solution vector."""
        n = self.n
        return x[: n + 1], x[n + 1 : 2 * n + 2], x[2 * n + 2 :]

    def interval_vars(self) -> np.ndarray:
        """(5, N) variable indices of each interval's ``v_i, v_{i+1}, a_i, a_{i+1}, h_i``."""
        n, i = self.n, np.arange(self.n)
        return np.stack([i, i + 1, n + 1 + i, n + 2 + i, 2 * n + 2 + i])

    def interval_rows(self) -> np.ndarray:
        """(6, N) constraint rows of each interval kernel output (a_w: its segment's row)."""
        n, m, i = self.n, self.m, np.arange(self.n)
        seg = np.repeat(np.arange(len(self.counts)), self.counts)
        return np.stack([i, n + i, 2 * n + i, 3 * n + i, 4 * n + 4 * m + i, 5 * n + 4 * m + seg])

    def interval_params(self) -> np.ndarray:
        """(4, N) parameter indices of each interval's Δs, κ_i, κ_{i+1}, κ_mid."""
        n, i = self.n, np.arange(self.n)
        return np.stack([i, n + i, n + 1 + i, 2 * n + 1 + i])

    def node_vars(self) -> np.ndarray:
        """(2, m) variable indices of each curved node's ``v, a``."""
        c = np.asarray(self.curved, dtype=int)
        return np.stack([c, self.n + 1 + c])

    def node_rows(self) -> np.ndarray:
        """(4, m) lateral-jerk rows of each curved node, one per corner."""
        j = np.arange(self.m)
        return np.stack([4 * self.n + c * self.m + j for c in range(4)])

    def node_params(self) -> np.ndarray:
        """(8, m) parameter indices of each curved node's (κ, κ') at the four corners."""
        p0, m, j = 3 * self.n + 1, self.m, np.arange(self.m)
        return np.stack([p0 + 2 * m * c + off + j for c in range(4) for off in (0, m)])

    def global_params(self) -> list[int]:
        """Parameter indices of (aw_max/k)² and j_max."""
        p0 = 3 * self.n + 1 + 8 * self.m
        return [p0, p0 + 1]


def _end_bounds(start, end, env: _Envelope, tight: Limits) -> tuple[EndBounds, EndBounds]:
    """The boundary states as bounds on node 0 and node N (boundary.py)."""
    cap = tight.speed_cap(env.abs_kappa)
    return (
        EndBounds.for_state(start, cap[0], tight.a_max),
        EndBounds.for_state(end, cap[-1], tight.a_max),
    )


def _bounds(
    layout: _Layout,
    grid: Grid,
    env: _Envelope,
    tight: Limits,
    limits: Limits,
    ends: tuple[EndBounds, EndBounds],
    aw_prior: tuple[float, float] = (0.0, 0.0),
) -> dict:
    """``lbx, ubx, lbg, ubg`` of one solve: every bound of the NLP in one place.

    Node speeds: ``0 ≤ v ≤ cap(κ)`` (speed, lateral acceleration, wheel speed),
    ``v ≥ min(0.05, cap/2)`` at interior waypoints (no stop there). Node accelerations
    ``|a| ≤ a_max``. Both ends fixed to their boundary states (``ends``; a free end only
    bounded). Near a moving start the limits blend from nominal to tightened
    (:func:`~comfort_planner.boundary.start_zone`). Durations ``h ≥ min(1e-4, Δs/2v_max)``
    s. ``aw_prior = (T0, E0)``: time and ∫(a_t² + a_n²)dt already driven in the first
    segment (a re-plan mid-segment), which the first segment's a_w row accounts for.
    """
    n = layout.n
    cap = tight.speed_cap(env.abs_kappa)
    lbv, ubv = np.zeros(n + 1), cap.copy()
    interior = grid.waypoint_nodes[1:-1]
    lbv[interior] = np.minimum(INTERIOR_SPEED_FLOOR, 0.5 * cap[interior])
    lba, uba = np.full(n + 1, -tight.a_max), np.full(n + 1, tight.a_max)
    zone = start_zone(grid.s, PathState(ends[0].v_lo, ends[0].a_lo))  # boundary.py
    ubv = np.maximum(ubv, cap + zone * (limits.speed_cap(env.abs_kappa) - cap))
    lba -= zone * (limits.a_max - tight.a_max)
    uba += zone * (limits.a_max - tight.a_max)
    ends[0].apply(lbv, ubv, lba, uba, 0)  # start state (boundary.py)
    ends[1].apply(lbv, ubv, lba, uba, n)  # end state, or free
    # No interval is crossed faster than at top speed (a tiny interval after a cut).
    lbh, ubh = np.minimum(1e-4, 0.5 * np.diff(grid.s) / limits.v_max), np.full(n, np.inf)
    n_seg = len(grid.counts)
    m = layout.m
    jerk_node = tight.jerk_max + zone * (limits.jerk_max - tight.jerk_max)
    zero_n, jn = np.zeros(n), np.tile(jerk_node[list(layout.curved)], 4)
    cap_mid = tight.speed_cap(env.abs_kappa_interval)
    cap_mid += zone[:-1] * (limits.speed_cap(env.abs_kappa_interval) - cap_mid)
    lbg = np.concatenate([zero_n, zero_n, zero_n, zero_n, -jn, zero_n, np.zeros(n_seg)])
    ubg = np.concatenate(
        [zero_n, zero_n, np.full(2 * n, np.inf), jn, cap_mid, np.full(n_seg, np.inf)]
    )
    # A re-plan mid-segment (replanning.py): the first segment's row may use the
    # nominal a_w budget the driven part of that segment left, aw2·T0 − E0.
    lbg[-n_seg] = -((limits.aw_max / limits.k_factor) ** 2 * aw_prior[0] - aw_prior[1])
    # A fixed moving end state (boundary.py) is the chair's own: the rows at that node
    # depend on it alone, and their envelope over the adjacent interval is wider than
    # the state's own κ; they are left to the dense check after the solve.
    for node, fixed in ((0, ends[0]), (n, ends[1])):
        if fixed.v_lo == fixed.v_hi and fixed.v_hi > 0.0 and node in layout.curved:
            pos = layout.curved.index(node)
            rows = 4 * n + np.arange(4) * m + pos
            lbg[rows], ubg[rows] = -np.inf, np.inf
    if ends[0].v_lo == ends[0].v_hi > 0.0:
        first_mid = 4 * n + 4 * m  # the first interval's mid-interval speed row
        ubg[first_mid] = max(ubg[first_mid], limits.speed_cap(env.abs_kappa_interval[0]))
    return {
        "lbx": np.concatenate([lbv, lba, lbh]),
        "ubx": np.concatenate([ubv, uba, ubh]),
        "lbg": lbg,
        "ubg": ubg,
    }


def _params(grid: Grid, kappa: np.ndarray, env: _Envelope, tight: Limits, limits: Limits):
    """The NLP parameter vector (layout in :class:`_Layout`)."""
    return np.concatenate(
        [
            np.diff(grid.s),
            kappa,
            env.kappa_mid,
            *env.corners(),
            [(tight.aw_max / limits.k_factor) ** 2],
            [tight.jerk_max],
        ]
    )


# --------------------------------------------------------------------------- NLP


def _ipopt_options(max_iter: int, tol: float, linear_solver: str, warm: bool = False) -> dict:
    opts = {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": tol,
        "ipopt.mu_strategy": "monotone",  # fewer linear solves per iteration than adaptive
        "ipopt.linear_solver": linear_solver,
        "ipopt.fast_step_computation": "yes",  # measured: same iterates, 0.82× CPU
        "ipopt.mumps_pivot_order": 2,  # AMF ordering; measured: same iterates, 0.8× CPU
        # No MUMPS scaling or maximum-transversal permutation: the KKT matrix of this
        # NLP is well scaled (SI units, O(1) entries), and both cost a pass per
        # factorisation. Measured on 120 random and hostile routes: same outcomes, one
        # route 36 instead of 37 iterations (trip 5e-9 relative), the rest identical;
        # A–L repeat 0.87×, 200 / 800 waypoints 0.86× / 0.88× CPU.
        "ipopt.mumps_permuting_scaling": 0,
        "ipopt.mumps_scaling": 0,
    }
    if warm:  # re-planning (replanning.py): start from the previous primal-dual point
        opts.update(
            {
                "ipopt.warm_start_init_point": "yes",
                "ipopt.mu_init": 1e-4,
                "ipopt.warm_start_bound_push": 1e-6,
                "ipopt.warm_start_mult_bound_push": 1e-6,
            }
        )
    return opts


def _interval_kernel(ca):
    """Symbols and outputs of one grid interval (see the module docstring)."""
    z = ca.SX.sym("z", 5)  # v_i, v_{i+1}, a_i, a_{i+1}, h_i
    q = ca.SX.sym("q", 4)  # Δs, κ_i, κ_{i+1}, κ at the arc-length midpoint
    glob = ca.SX.sym("glob", 2)  # (aw_max/k)², j_max
    v0, v1, a0, a1, h = (z[k] for k in range(5))
    ds, k0, k1, km = (q[k] for k in range(4))
    aw2, jmax = glob[0], glob[1]
    v_mid = v0 + h * (3 * a0 + a1) / 8  # speed half-way through the interval
    at2 = h * (a0**2 + a0 * a1 + a1**2) / 3
    an2 = h * ((v0**2 * k0) ** 2 + 4 * (v_mid**2 * km) ** 2 + (v1**2 * k1) ** 2) / 6  # Simpson
    out = ca.vertcat(
        v1 - v0 - h * (a0 + a1) / 2,  # speed continuity = 0
        v0 * h + h**2 * (2 * a0 + a1) / 6 - ds,  # advance = 0
        a1 - a0 + jmax * h,  # jerk ≥ −j_max: ≥ 0
        jmax * h - (a1 - a0),  # jerk ≤ j_max: ≥ 0
        v_mid,  # ≤ cap at the midpoint
        aw2 * h - (at2 + an2),  # summed over the segment: ≥ 0
    )
    return z, [q, glob], out


def _node_kernel(ca):
    """Symbols and outputs of one curved node: 2 v a κ + v³ κ' at the four corners."""
    w = ca.SX.sym("w", 2)  # v, a
    c = ca.SX.sym("c", 8)  # κ, κ' of corner 0, κ, κ' of corner 1, ...
    v, a = w[0], w[1]
    out = ca.vertcat(*[2 * v * a * c[2 * k] + v**3 * c[2 * k + 1] for k in range(4)])
    return w, [c], out


def _differentiated(ca, name: str, z, params, out):
    """Value, Jacobian-nonzero and Hessian-nonzero functions of a kernel, and patterns.

    The Jacobian function returns the value too (``jac_g`` gives IPOPT both: one pass
    over the kernel's shared subexpressions instead of two; measured ≈ 1 ms less per
    A–L solve).

    The Hessian is the upper triangle of ∇²(λ·out) with respect to the kernel's
    variables; the patterns are (row, col) of each returned nonzero, local indices.
    """
    lam = ca.SX.sym("lam", out.numel())
    jac = ca.jacobian(out, z)
    hess = ca.triu(ca.hessian(ca.dot(lam, out), z)[0])
    f_val = ca.Function(f"{name}_g", [z, *params], [out])
    f_jac = ca.Function(f"{name}_jac", [z, *params], [out, ca.vertcat(*jac.nonzeros())])
    f_hess = ca.Function(f"{name}_hess", [z, *params, lam], [ca.vertcat(*hess.nonzeros())])
    jr, jc = jac.sparsity().get_triplet()
    hr, hc = hess.sparsity().get_triplet()
    return f_val, f_jac, f_hess, (np.array(jr), np.array(jc)), (np.array(hr), np.array(hc))


def _scatter(ca, parts, rows, cols, nrow: int, ncol: int):
    """Sparse MX from kernel nonzeros ``parts`` at global ``(rows, cols)``; duplicates add."""
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    key = cols.astype(np.int64) * nrow + rows  # column-major = CasADi's nonzero order
    uniq, inv = np.unique(key, return_inverse=True)
    sp = ca.Sparsity.triplet(nrow, ncol, (uniq % nrow).tolist(), (uniq // nrow).tolist())
    k = int(inv.size)
    gather = ca.DM(ca.Sparsity.triplet(sp.nnz(), k, inv.tolist(), list(range(k))), 1.0)
    return ca.MX(sp, ca.mtimes(gather, ca.vertcat(*parts)))


def _structured_nlp(layout: _Layout, opts: dict):
    """nlpsol with the assembled derivatives of the kernels (module docstring)."""
    import casadi as ca

    n, m = layout.n, layout.m
    x = ca.MX.sym("x", layout.nx)
    p = ca.MX.sym("p", layout.np)
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", layout.ng)

    def take(sym, idx):
        return ca.reshape(sym[idx.ravel(order="F").tolist()], idx.shape[0], idx.shape[1])

    zvar, erow = layout.interval_vars(), layout.interval_rows()
    f_val, f_jac, f_hess, (jr, jc), (hr, hc) = _differentiated(
        ca, "interval", *_interval_kernel(ca)
    )
    args = [take(x, zvar), take(p, layout.interval_params())]
    args.append(ca.repmat(p[layout.global_params()], 1, n))
    lam = take(lam_g, erow)
    g_parts, g_rows = [ca.vec(f_val.map(n)(*args))], [erow.ravel(order="F")]
    gj, jv = f_jac.map(n)(*args)
    gj_parts, j_parts = [ca.vec(gj)], [ca.vec(jv)]
    j_rows, j_cols = [erow[jr].ravel(order="F")], [zvar[jc].ravel(order="F")]
    h_parts = [ca.vec(f_hess.map(n)(*args, lam))]
    h_rows, h_cols = [zvar[hr].ravel(order="F")], [zvar[hc].ravel(order="F")]
    if m:
        wvar, crow = layout.node_vars(), layout.node_rows()
        n_val, n_jac, n_hess, (njr, njc), (nhr, nhc) = _differentiated(
            ca, "node", *_node_kernel(ca)
        )
        nargs = [take(x, wvar), take(p, layout.node_params())]
        g_parts.append(ca.vec(n_val.map(m)(*nargs)))
        g_rows.append(crow.ravel(order="F"))
        ngj, njv = n_jac.map(m)(*nargs)
        gj_parts.append(ca.vec(ngj))
        j_parts.append(ca.vec(njv))
        j_rows.append(crow[njr].ravel(order="F"))
        j_cols.append(wvar[njc].ravel(order="F"))
        h_parts.append(ca.vec(n_hess.map(m)(*nargs, take(lam_g, crow))))
        h_rows.append(wvar[nhr].ravel(order="F"))
        h_cols.append(wvar[nhc].ravel(order="F"))
    gr = np.concatenate(g_rows)
    k = int(gr.size)
    gsum = ca.DM(ca.Sparsity.triplet(layout.ng, k, gr.tolist(), list(range(k))), 1.0)
    g = ca.densify(ca.mtimes(gsum, ca.vertcat(*g_parts)))
    g_j = ca.densify(ca.mtimes(gsum, ca.vertcat(*gj_parts)))
    jac = _scatter(ca, j_parts, j_rows, j_cols, layout.ng, layout.nx)
    hess = _scatter(ca, h_parts, h_rows, h_cols, layout.nx, layout.nx)  # upper triangle
    f = ca.sum1(x[2 * n + 2 :])
    grad = ca.MX(ca.DM(np.concatenate([np.zeros(2 * n + 2), np.ones(n)])))
    derivatives = {
        "grad_f": ca.Function("grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f"]),
        "jac_g": ca.Function("jac_g", [x, p], [g_j, jac], ["x", "p"], ["g", "jac_g"]),
        "hess_lag": ca.Function(
            "hess_lag", [x, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["hess"]
        ),
    }
    nlp = {"x": x, "p": p, "f": f, "g": g}
    # No Lagrangian gradient (it only feeds lam_p, which nothing here reads). Not
    # expanded: expanding the mapped kernels to one SX graph costs ~10x the build (1 s
    # at 3000 intervals) and made no iteration faster when measured.
    full = {**opts, **derivatives, "calc_lam_p": False, "no_nlp_grad": True}
    return ca.nlpsol("comfort_time", "ipopt", nlp, full)


def _legacy_nlp(layout: _Layout, opts: dict):
    """The NLP as one expanded SX graph that CasADi differentiates whole (the original).

    Kept for the tests and the benchmark that compare it with :func:`_structured_nlp`.
    """
    import casadi as ca

    counts, curved = layout.counts, layout.curved
    n = layout.n
    v = ca.SX.sym("v", n + 1)
    a = ca.SX.sym("a", n + 1)
    h = ca.SX.sym("h", n)
    ds = ca.SX.sym("ds", n)
    kap = ca.SX.sym("kappa", n + 1)
    kap_mid = ca.SX.sym("kappa_mid", n)
    m = len(curved)
    corners = [(ca.SX.sym(f"k{c}", m), ca.SX.sym(f"dk{c}", m)) for c in range(4)]
    aw2 = ca.SX.sym("aw2")
    jmax = ca.SX.sym("jmax")
    v0, v1, a0, a1 = v[:-1], v[1:], a[:-1], a[1:]
    speed = v1 - v0 - h * (a0 + a1) / 2
    advance = v0 * h + h**2 * (2 * a0 + a1) / 6 - ds
    jerk_lo = a1 - a0 + jmax * h
    jerk_hi = jmax * h - (a1 - a0)
    idx = list(curved)
    vc, ac = v[idx], a[idx]
    jerk_n = [2 * vc * ac * k + vc**3 * dk for k, dk in corners]
    v_mid = v0 + h * (3 * a0 + a1) / 8
    an = v**2 * kap
    at2 = h * (a0**2 + a0 * a1 + a1**2) / 3
    an_mid = v_mid**2 * kap_mid
    an2 = h * (an[:-1] ** 2 + 4 * an_mid**2 + an[1:] ** 2) / 6
    aw_rows = []
    start = 0
    for c in counts:
        sl = slice(start, start + c)
        aw_rows.append(aw2 * ca.sum1(h[sl]) - ca.sum1(at2[sl] + an2[sl]))
        start += c
    g = ca.vertcat(speed, advance, jerk_lo, jerk_hi, *jerk_n, v_mid, *aw_rows)
    x = ca.vertcat(v, a, h)
    p = ca.vertcat(ds, kap, kap_mid, *[ca.vertcat(k, dk) for k, dk in corners], aw2, jmax)
    nlp = {"x": x, "p": p, "f": ca.sum1(h), "g": g}
    return ca.nlpsol("comfort_time", "ipopt", nlp, {**opts, "expand": True})


@lru_cache(maxsize=16)
def _build_solver(
    counts: tuple[int, ...],
    curved: tuple[int, ...],
    max_iter: int,
    tol: float,
    linear_solver: str = "mumps",
    legacy: bool = False,
    warm: bool = False,
):
    """The NLP for one grid layout (cached); route data enter as parameters."""
    _one_thread_for_the_kkt_solves()
    layout = _Layout(counts, curved)
    opts = _ipopt_options(max_iter, tol, linear_solver, warm)
    build = _legacy_nlp if legacy else _structured_nlp
    return build(layout, opts), layout


def _one_thread_for_the_kkt_solves() -> None:
    """One OpenBLAS / OpenMP thread for IPOPT's linear algebra unless the user chose
    (read by those libraries when IPOPT's plugin loads; see "Solver settings")."""
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(name, "1")


#: Speed (m/s) below which an end's jerk-limited dip gets the graded grid (Grid.for_path).
DIP_GRADING_SPEED = 0.25


def _dips_towards_rest(state: PathState, sign: float, limits: Limits) -> bool:
    """Whether the speed near an end dips below :data:`DIP_GRADING_SPEED` (m/s).

    ``sign = -1`` for a start (braking, a < 0, reaches its lowest speed after it),
    ``+1`` for an end (accelerating, a > 0, had its lowest speed before): with the jerk
    at its limit that speed is ``v − a²/(2 j_max)``.
    """
    if state.v == 0.0 or sign * state.a <= 0.0:
        return False
    return state.v - state.a**2 / (2.0 * limits.jerk_max) < DIP_GRADING_SPEED


@cache
def _linear_solver_available(name: str) -> bool:
    """Whether this IPOPT build can load the linear solver ``name`` (a 1-variable probe)."""
    import casadi as ca

    _one_thread_for_the_kkt_solves()
    x = ca.SX.sym("x")
    solver = ca.nlpsol(
        "probe",
        "ipopt",
        {"x": x, "f": (x - 1) ** 2},
        {**_ipopt_options(5, 1e-8, name), "ipopt.print_level": 0},
    )
    try:
        solver(x0=0.0)
    except RuntimeError:
        return False
    return str(solver.stats().get("return_status")) in _OK_STATUS


# --------------------------------------------------------------------------- method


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
        Initial relative tightening of every limit inside the optimisation; grown
        automatically if the exact trajectory exceeds a nominal limit between nodes.
    max_iter : int
        IPOPT iteration limit.
    tol : float
        IPOPT convergence tolerance.
    max_rounds : int
        Most solves (first plus re-solves with a larger margin).
    linear_solver : str
        IPOPT's linear solver: ``"mumps"`` (in every build) or one of
        :data:`KNOWN_LINEAR_SOLVERS` if the installed IPOPT can load it (HSL's
        ``ma27`` … need a separately installed library; asking for one that cannot be
        loaded raises :class:`PlanningError` before any work).
    certify : bool
        Pass the result through :func:`comfort_planner.verify` before returning it and
        raise :class:`PlanningError` if it fails (default). ``False`` returns it after the
        planner's own (exact/adaptive) check only, with ``info["verified"] = False``.
    fixed_layout : int, optional
        Re-planning (replanning.py): this many intervals per segment, end grading only
        for a rest end, lateral-jerk rows at every node, so the NLP layout depends only
        on the number of segments and is reused from one horizon to the next.
    warm_start : bool
        With a ``guess``, each solve of a layout starts from the multipliers of the
        previous solve of that layout (IPOPT warm start).
    _legacy_nlp : bool
        Build the NLP the original way (CasADi differentiates the whole expanded graph)
        instead of from structured kernels. Same NLP, same optimum; for the tests and
        the benchmark that compare the two.
    """

    name = "casadi"

    def __init__(
        self,
        ds: float = 0.25,
        min_per_segment: int = 4,
        margin: float = 0.004,
        max_iter: int = 3000,
        tol: float = 1e-8,
        max_rounds: int = 4,
        linear_solver: str = "mumps",
        certify: bool = True,
        fixed_layout: int | None = None,
        warm_start: bool = False,
        _legacy_nlp: bool = False,
    ) -> None:
        if not ds > 0.0:
            raise ValueError(f"ds must be positive, got {ds!r}")
        if not 0.0 <= margin < 0.5:
            raise ValueError(f"margin must be in [0, 0.5), got {margin!r}")
        if linear_solver not in KNOWN_LINEAR_SOLVERS:
            raise ValueError(
                f"unknown linear solver {linear_solver!r}; known: {', '.join(KNOWN_LINEAR_SOLVERS)}"
            )
        self.ds = float(ds)
        self.min_per_segment = int(min_per_segment)
        self.margin = float(margin)
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.max_rounds = int(max_rounds)
        self.linear_solver = linear_solver
        self.certify = bool(certify)
        self.fixed_layout = None if fixed_layout is None else int(fixed_layout)
        self.warm_start = bool(warm_start)
        self._duals: dict = {}
        self._legacy = bool(_legacy_nlp)

    def parameterize(
        self,
        path: PathLike,
        limits: Limits,
        start: PathState = REST,
        end: PathState | None = REST,
        *,
        guess=None,
        aw_prior: tuple[float, float] = (0.0, 0.0),
    ) -> Trajectory:
        """Time the motion along ``path``; see the module docstring for the NLP.

        ``start`` and ``end`` (:class:`~comfort_planner.boundary.PathState`, default
        rest) fix v and a at the first and last node exactly, as bounds; ``end=None``
        leaves them free (within the speed cap and ±a_max). ``guess`` (optional) maps
        the grid's node arc lengths (m) to a starting point ``[v, a, h]`` for IPOPT (a
        warm start from a previous plan). ``aw_prior = (T0, E0)``: time (s) and
        ∫(a_t² + a_n²)dt (m²/s³) already driven in the first segment before this motion
        starts (a re-plan mid-segment); the first segment's a_w constraint then covers
        the whole segment, driven part included. Such a tail is not certified on its own
        (its first segment's a_w only holds with the driven part): verify the spliced
        motion (:func:`comfort_planner.replanning.splice`).

        The NLP bounds hold at the grid nodes. After each solve the exact trajectory is
        checked against the *nominal* limits (closed form, adaptive curvature samples);
        if any is exceeded (between nodes, or by the solver's tolerance) the margin
        grows by the excess and the NLP is solved again from the previous solution, up
        to ``max_rounds`` times. The accepted trajectory is then verified independently.

        Parameters
        ----------
        path : PathLike
            Arc-length parameterised path (m, rad).
        limits : Limits
            Comfort and actuator limits to respect.
        start : PathState
            Speed (m/s) and tangential acceleration (m/s²) at the start (default rest).
        end : PathState or None
            The same at the end (default rest); ``None`` leaves them free.
        guess : callable, optional
            Maps node arc lengths (m) to a starting point ``[v, a, h]`` for IPOPT.
        aw_prior : tuple of float
            ``(T0, E0)``: time (s) and ∫(a_t² + a_n²)dt (m²/s³) already driven in the
            first segment.

        Raises
        ------
        PlanningError
            If IPOPT does not report success (the status is in ``error.status``), if
            the linear solver is not available, if a limit is still exceeded after
            the last round or fails the independent verification (the message names it),
            or (status ``"infeasible_boundary"``) if ``start``/``end`` cannot be met.
        comfort_planner.sizing.SizeError
            If the grid would exceed :data:`~comfort_planner.sizing.MAX_GRID_INTERVALS`.
        """
        t_start = time.perf_counter()
        if self.linear_solver != "mumps" and not _linear_solver_available(self.linear_solver):
            raise PlanningError(
                f"IPOPT linear solver {self.linear_solver!r} is not available in this "
                f"installation (its library cannot be loaded); 'mumps' always is",
                status="linear_solver_unavailable",
            )
        _sizing.check_grid(float(path.length), self.ds)  # SizeError beyond the maximum
        require_feasible(path, limits, start, end)  # boundary states (boundary.py)
        # Graded: a rest end, and an end near a jerk-limited dip towards v = 0 (a slow
        # start that brakes, a slow end reached accelerating): the dip is centimetres
        # long, v ≥ 0 is held at nodes and mid-intervals only, and a coarse interval
        # there lets v go negative inside it, which certification refuses. Not a
        # cruising end (graded intervals too short to cross at speed make it
        # infeasible), nor a re-planning horizon (fixed layout): one layout keeps its
        # warm start; alternating layouts cost its 20 Hz loop +7 % median CPU.
        free = self.fixed_layout is None
        graded = (
            start.v == 0.0 or (free and _dips_towards_rest(start, -1.0, limits)),
            end is not None and (end.v == 0.0 or (free and _dips_towards_rest(end, 1.0, limits))),
        )
        grid = Grid.for_path(
            path, self.ds, self.min_per_segment, per_segment=self.fixed_layout, graded=graded
        )
        curv = _CurvatureSamples.cached(path, grid.s)
        env = _Envelope.from_samples(curv, grid.s, all_curved=self.fixed_layout is not None)
        warm = self.warm_start and guess is not None
        solver, layout = _build_solver(
            grid.counts,
            env.curved,
            self.max_iter,
            self.tol,
            self.linear_solver,
            self._legacy,
            warm,
        )
        duals = self._duals.setdefault((grid.counts, env.curved), {}) if warm else None
        margin, x0, iterations = self.margin, None, 0
        for rounds in range(1, self.max_rounds + 1):  # noqa: B007 (reported in info)
            tight = _shrunk(limits, margin)
            ends = _end_bounds(start, end, env, tight)
            if x0 is None and guess is not None:  # warm start (replanning.py)
                x0 = guess(grid.s)
            if x0 is None:
                x0 = _initial_guess(grid.s, tight.speed_cap(env.abs_kappa), tight, ends)
            bounds = _bounds(layout, grid, env, tight, limits, ends, aw_prior)
            xs, status, iters = _solve(
                solver,
                layout,
                grid,
                curv.node_kappa,
                env,
                tight,
                limits,
                x0,
                rounds,
                margin,
                bounds,
                ends,
                duals,
            )
            iterations += iters
            profile = _profile(grid, layout, xs)
            worst, excess = _excess(path, profile, grid, curv, limits, aw_prior)
            if excess <= 1.0 + 1e-9:
                break
            # Over-correct: the optimiser reshapes the profile, so a margin of exactly the
            # excess would leave it riding the new bound with the same overshoot.
            margin = min(margin + 2.0 * (excess - 1.0) + 1e-4, 0.25)
            x0 = xs
        else:
            raise PlanningError(
                f"{worst} still exceeds its limit by {100 * (excess - 1):.2f} % after "
                f"{self.max_rounds} rounds of tightening (margin {margin:.4f}); "
                f"try a finer --ds",
                status="limits_exceeded",
            )
        info = {
            "solver": "ipopt",
            "status": status,
            "iterations": iterations,
            "rounds": rounds,
            "intervals": layout.n,
            "ds_m": self.ds,
            "margin": margin,
            "jerk_bounded": True,
            "linear_solver": self.linear_solver,
            "nlp": "legacy" if self._legacy else "structured",
            "start": start.as_dict(),
            "end": None if end is None else end.as_dict(),
        }
        certify = self.certify and aw_prior == (0.0, 0.0)
        info["verified"] = certify
        traj = Trajectory(
            path=path,
            profile=profile,
            limits=limits,
            method=self.name,
            planning_time_s=time.perf_counter() - t_start,
            info=info,
            start=start,
            end=end,
        )
        if certify:
            from .verification import certify as certify_or_raise

            certify_or_raise(traj)
        return traj


def _shrunk(limits: Limits, margin: float) -> Limits:
    """``limits`` with every bound tightened by the relative ``margin``."""
    shrink = 1.0 - margin
    return Limits(
        aw_max=limits.aw_max * shrink,
        v_max=limits.v_max * shrink,
        a_max=limits.a_max * shrink,
        jerk_max=limits.jerk_max * shrink,
        k_factor=limits.k_factor,
        vehicle=limits.vehicle,
    )


def _solve(
    solver, layout, grid, kappa, env, tight, limits, x0, attempt, margin, bounds, ends, duals
):
    """One IPOPT solve; returns (x, status, iterations) or raises PlanningError.

    The figures of a failure are this solve's own (its status and iteration count),
    with the attempt number and margin it was solved with. ``duals`` (a dict, or None)
    holds the multipliers of the previous solve of this layout for a warm start and
    receives this solve's.
    """
    warm = {} if not duals else {"lam_x0": duals["lam_x"], "lam_g0": duals["lam_g"]}
    sol = solver(x0=x0, p=_params(grid, kappa, env, tight, limits), **bounds, **warm)
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    # IPOPT leaves iter_count uninitialised when it stops before iterating (e.g.
    # Invalid_Option); the per-iteration record exists only when it did iterate.
    iters = int(stats.get("iter_count", 0)) if "iterations" in stats else 0
    if status not in _OK_STATUS:
        if status == "Infeasible_Problem_Detected" and not (ends[0].v_hi == 0 == ends[1].v_hi):
            raise PlanningError(
                f"IPOPT found the boundary states infeasible under the limits (start v = "
                f"{ends[0].v_lo:g} m/s, a = {ends[0].a_lo:g} m/s²); the a_w, jerk or speed "
                "bounds leave no motion between them",
                status="infeasible_boundary",
            )
        raise PlanningError(
            f"IPOPT did not converge ({status}) after {iters} iterations on a "
            f"{layout.n}-interval grid (attempt {attempt}, margin {margin:.4f}); "
            f"try a coarser --ds or looser limits",
            status=status,
        )
    if duals is not None:  # kept for the next warm start of this layout
        duals["lam_x"], duals["lam_g"] = sol["lam_x"], sol["lam_g"]
    return np.asarray(sol["x"]).ravel(), status, iters


def _profile(grid: Grid, layout: _Layout, xs: np.ndarray) -> TimeProfile:
    v, a, h = layout.split(xs)
    t = np.concatenate([[0.0], np.cumsum(h)])
    return TimeProfile.from_knots(t, grid.s, np.maximum(v, 0.0), a, np.diff(a) / h)


# --------------------------------------------------------------------------- curvature


#: Base curvature samples per grid interval (then refined where κ' is not resolved).
_PER_INTERVAL = 8
#: Refinement tolerance on κ' (1/m²): a uniform sub-interval is bisected if its chord
#: slope of κ differs from the mean κ' of its ends by more than this, and then every
#: half again while its midpoint's κ' differs from the mean of its ends, or its κ from
#: the Hermite interpolant of the ends (scaled by the width), by more than this.
_DK_TOL = 2e-3
#: Deepest bisection of a base sub-interval (3 cm / 2^16 ≈ 0.5 µm at the default grid).
_MAX_DEPTH = 16
#: Most refined curvature samples, as a multiple of the uniform ones (a spike next to
#: every waypoint takes a few dozen; a path whose κ' never resolves is refused instead of
#: doubling its samples at every depth).
_MAX_REFINED = 64

_CURVATURE_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@dataclass(frozen=True, eq=False)
class _CurvatureSamples:
    """κ and κ' of a path sampled adaptively over a grid (SI units).

    ``base_*`` are the uniform samples, shape (N, 9) (both ends of every interval
    included); ``s, kappa, dkappa, interval`` are all samples, base and refined, sorted
    by interval then arc length (node samples appear in both adjacent intervals).
    """

    base_s: np.ndarray
    base_kappa: np.ndarray
    base_index: np.ndarray  # where each uniform sample sits in the sorted arrays
    s: np.ndarray
    kappa: np.ndarray
    dkappa: np.ndarray
    interval: np.ndarray
    starts: np.ndarray  # first sample of every interval in the sorted arrays

    @property
    def node_kappa(self) -> np.ndarray:
        """κ at every grid node, shape (N + 1,)."""
        return np.append(self.base_kappa[:, 0], self.base_kappa[-1, -1])

    @classmethod
    def cached(cls, path: PathLike, s: np.ndarray) -> _CurvatureSamples:
        """:meth:`build`, remembered per path object and grid (geometry only)."""
        key = np.asarray(s, dtype=float).tobytes()
        try:
            per_path = _CURVATURE_CACHE.setdefault(path, {})
        except TypeError:  # a path that cannot be weakly referenced or hashed
            return cls.build(path, s)
        if key not in per_path:
            if len(per_path) >= 4:
                per_path.pop(next(iter(per_path)))
            per_path[key] = cls.build(path, s)
        return per_path[key]

    @classmethod
    def build(cls, path: PathLike, s: np.ndarray) -> _CurvatureSamples:
        """Uniform samples, then bisection wherever κ' is not resolved."""
        u = np.linspace(0.0, 1.0, _PER_INTERVAL + 1)
        base = s[:-1, None] + np.diff(s)[:, None] * u[None, :]
        g = path.evaluate(base.ravel())
        k = np.asarray(g.kappa, dtype=float).reshape(base.shape)
        dk = np.asarray(g.dkappa, dtype=float).reshape(base.shape)
        iv = np.repeat(np.arange(base.shape[0]), _PER_INTERVAL)
        lo, hi = base[:, :-1].ravel(), base[:, 1:].ravel()
        klo, khi = k[:, :-1].ravel(), k[:, 1:].ravel()
        dlo, dhi = dk[:, :-1].ravel(), dk[:, 1:].ravel()
        extra_s, extra_k, extra_dk, extra_iv = [], [], [], []
        # Screen the uniform sub-intervals without new evaluations: where κ' is resolved,
        # the chord slope (κ_b − κ_a)/(b − a) equals the mean of the end slopes to second
        # order; a narrow κ' spike in between shows as the jump of κ it causes.
        chord = (khi - klo) / (hi - lo)
        keep = np.abs(chord - 0.5 * (dlo + dhi)) > _DK_TOL
        lo, hi, klo, khi, dlo, dhi, iv = (a[keep] for a in (lo, hi, klo, khi, dlo, dhi, iv))
        budget, added = _MAX_REFINED * base.size, 0
        for _ in range(_MAX_DEPTH):
            if lo.size == 0:
                break
            added += lo.size
            if added > budget:  # sized before it is evaluated: a path κ' never resolves
                raise PlanningError(
                    f"the path's curvature derivative κ' is not resolved by {budget} refined "
                    f"samples ({_MAX_REFINED}× the {base.size} uniform ones): it oscillates "
                    "faster than the grid can follow; smooth the path or use a finer --ds",
                    status="curvature_unresolved",
                )
            width = hi - lo
            mid = 0.5 * (lo + hi)
            gm = path.evaluate(mid)
            km = np.asarray(gm.kappa, dtype=float)
            dkm = np.asarray(gm.dkappa, dtype=float)
            extra_s.append(mid)
            extra_k.append(km)
            extra_dk.append(dkm)
            extra_iv.append(iv)
            hermite = 0.5 * (klo + khi) + width * (dlo - dhi) / 8.0
            bad = (np.abs(dkm - 0.5 * (dlo + dhi)) > _DK_TOL) | (
                np.abs(km - hermite) > _DK_TOL * width
            )
            bad &= width > 1e-6
            if not bad.any():
                break
            lo, hi, mid = lo[bad], hi[bad], mid[bad]
            klo, khi, km = klo[bad], khi[bad], km[bad]
            dlo, dhi, dkm = dlo[bad], dhi[bad], dkm[bad]
            iv = iv[bad]
            lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
            klo, khi = np.concatenate([klo, km]), np.concatenate([km, khi])
            dlo, dhi = np.concatenate([dlo, dkm]), np.concatenate([dkm, dhi])
            iv = np.concatenate([iv, iv])
        all_s = np.concatenate([base.ravel(), *extra_s])
        all_iv = np.concatenate([np.repeat(np.arange(base.shape[0]), u.size), *extra_iv])
        order = np.lexsort((all_s, all_iv))
        all_iv = all_iv[order]
        rank = np.empty_like(order)
        rank[order] = np.arange(order.size)
        return cls(
            base_s=base,
            base_kappa=k,
            base_index=rank[: base.size].reshape(base.shape),
            s=all_s[order],
            kappa=np.concatenate([k.ravel(), *extra_k])[order],
            dkappa=np.concatenate([dk.ravel(), *extra_dk])[order],
            interval=all_iv,
            starts=np.searchsorted(all_iv, np.arange(base.shape[0])),
        )


@dataclass(frozen=True)
class _Envelope:
    """Range of κ and κ' (adaptive samples) over each interval and around each node.

    A bound enforced at a node with the worst curvature of its two adjacent intervals
    holds between the nodes too, up to the small change of v and a along an interval.
    """

    k_lo: np.ndarray  # per node, min κ over the adjacent intervals
    k_hi: np.ndarray
    dk_lo: np.ndarray
    dk_hi: np.ndarray
    abs_kappa_interval: np.ndarray  # per interval, max |κ|
    kappa_mid: np.ndarray  # per interval, κ at the arc-length midpoint
    all_curved: bool = False  # lateral-jerk rows at every node (a fixed layout)

    @classmethod
    def from_samples(
        cls, curv: _CurvatureSamples, s: np.ndarray, all_curved: bool = False
    ) -> _Envelope:
        def around(per_lo, per_hi):
            lo, hi = np.empty(s.size), np.empty(s.size)
            lo[0], lo[-1], hi[0], hi[-1] = per_lo[0], per_lo[-1], per_hi[0], per_hi[-1]
            lo[1:-1] = np.minimum(per_lo[:-1], per_lo[1:])
            hi[1:-1] = np.maximum(per_hi[:-1], per_hi[1:])
            return lo, hi

        st = curv.starts
        k_lo, k_hi = around(
            np.minimum.reduceat(curv.kappa, st), np.maximum.reduceat(curv.kappa, st)
        )
        dk_lo, dk_hi = around(
            np.minimum.reduceat(curv.dkappa, st), np.maximum.reduceat(curv.dkappa, st)
        )
        return cls(
            k_lo,
            k_hi,
            dk_lo,
            dk_hi,
            np.maximum.reduceat(np.abs(curv.kappa), st),
            curv.base_kappa[:, _PER_INTERVAL // 2],
            all_curved,
        )

    @property
    def abs_kappa(self) -> np.ndarray:
        """Per node, max |κ| over the adjacent intervals."""
        return np.maximum(np.abs(self.k_lo), np.abs(self.k_hi))

    @property
    def curved(self) -> tuple[int, ...]:
        """Nodes whose envelope of κ or κ' is not identically zero (every node with
        ``all_curved``)."""
        if self.all_curved:
            return tuple(range(self.k_lo.size))
        box = np.stack([self.k_lo, self.k_hi, self.dk_lo, self.dk_hi])
        return tuple(int(i) for i in np.flatnonzero(np.any(box != 0.0, axis=0)))

    def corners(self) -> list[np.ndarray]:
        """(κ, κ') at the four corners of each curved node's box, as the NLP expects them."""
        c = list(self.curved)
        return [
            np.concatenate([k[c], dk[c]])
            for k in (self.k_lo, self.k_hi)
            for dk in (self.dk_lo, self.dk_hi)
        ]


# --------------------------------------------------------------------------- check


def _excess(
    path: PathLike,
    profile: TimeProfile,
    grid: Grid,
    curv: _CurvatureSamples,
    limits: Limits,
    prior: tuple[float, float] = (0.0, 0.0),
) -> tuple[str, float]:
    """The worst ratio of a peak or segment a_w to its nominal limit, and its name.

    Speed, |a_t| and the tangential jerk are exact (closed form per knot interval: the
    knots are the grid nodes). |a_n|, the lateral jerk and the wheel speed are taken at
    the adaptive curvature samples, with the exact speed and acceleration there. The
    per-segment a_w integrates a_t² exactly and a_n² dt = v³ κ² ds by Simpson's rule on
    the uniform samples of every interval; the first segment's includes the driven
    part ``prior = (T0, E0)`` of a re-plan mid-segment.
    """
    h = np.diff(profile.t)
    j = profile.jerk
    a_end = profile.a + j * h
    v_end = profile.v + profile.a * h + j * h**2 / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(j != 0.0, -profile.a / j, -1.0)
    inner = (tau > 0.0) & (tau < h)
    v_in = (profile.v + profile.a * tau + j * tau**2 / 2)[inner]
    v_peak = max(np.max(profile.v), np.max(v_end), np.max(v_in, initial=0.0))
    a_peak = max(np.max(np.abs(profile.a)), np.max(np.abs(a_end)))
    v, a = state_at_arc_length(profile, curv.s, curv.interval)
    veh = limits.vehicle
    wheel = v * (1.0 + 0.5 * veh.track_m * np.abs(curv.kappa)) / veh.wheel_radius_m
    # a_w: ∫a_t² dt exact; ∫a_n² dt = ∫ v³ κ² ds, Simpson on the 9 uniform samples.
    vb = v[curv.base_index]
    f = np.maximum(vb, 0.0) ** 3 * curv.base_kappa**2
    w = np.ones(_PER_INTERVAL + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    step = np.diff(grid.s) / _PER_INTERVAL
    an2 = (f @ w) * step / 3.0
    at2 = h * (profile.a**2 + profile.a * a_end + a_end**2) / 3.0
    starts = grid.waypoint_nodes[:-1]
    dur = np.add.reduceat(h, starts)
    energy = np.add.reduceat(at2 + an2, starts)
    dur[0] += prior[0]
    energy[0] += prior[1]
    aw = limits.k_factor * np.sqrt(energy / dur)
    ratios = {
        "peak speed": v_peak / limits.v_max,
        "peak |a_t|": a_peak / limits.a_max,
        "peak |a_n|": np.max(v**2 * np.abs(curv.kappa)) / limits.a_max,
        "peak tangential jerk": np.max(np.abs(j)) / limits.jerk_max,
        "peak lateral jerk": np.max(np.abs(2 * v * a * curv.kappa + v**3 * curv.dkappa))
        / limits.jerk_max,
        "peak wheel speed": np.max(wheel) / veh.wheel_speed_max,
    }
    worst_seg = int(np.argmax(aw))
    ratios[f"a_w {path.segment_names[worst_seg]}"] = aw[worst_seg] / limits.aw_max
    name = max(ratios, key=ratios.get)
    return name, float(ratios[name])


def _initial_guess(s: np.ndarray, cap: np.ndarray, limits: Limits, ends) -> np.ndarray:
    """A gentle, roughly feasible start: forward–backward pass at a low acceleration.

    The acceleration used is a quarter of ``aw_max/k`` so the a_w rows start feasible;
    the optimiser then speeds things up.
    """
    a_lim = 0.25 * limits.aw_max / limits.k_factor
    ds = np.diff(s)
    v2 = np.minimum(cap, 0.9 * limits.v_max) ** 2
    v2[0], v2[-1] = min(v2[0], ends[0].guess_v ** 2), min(v2[-1], ends[1].guess_v ** 2)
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
    a[0], a[-1] = ends[0].a_lo, 0.5 * (ends[1].a_lo + ends[1].a_hi)
    return np.concatenate([v, a, h])
