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
* ``|a_i| ≤ a_max``; ``v_0 = v_N = a_0 = a_N = 0`` (rest, zero acceleration);
  ``v ≥ 0.05 m/s`` at interior waypoints (no stop there);
* ``|a_{i+1} − a_i| ≤ j_max h_i`` — tangential jerk, linear;
* ``|2 v_i a_i κ + v_i³ κ'| ≤ j_max`` — lateral jerk ``d(v²κ)/dt`` — at every node on a
  curve (straights have none) for the four corners of the range of (κ, κ') over the
  two adjacent intervals (the expression is linear in κ and κ', so its extremes over
  that box are at corners);
* the per-segment a_w inequality above.

Objective: total time ``Σ h_i``. IPOPT (exact Hessian, ``expand=True``) from a
forward–backward heuristic start. The NLP is built once per grid layout and cached;
route data enter as parameters, so re-planning the same route (e.g. an a_w sweep) or
any route with the same layout reuses the solver.

Pointwise limits hold at the nodes; between nodes the trajectory can exceed them by a
little (κ changes along an interval). Every limit is therefore tightened by a relative
``margin``; after the solve the exact trajectory is checked densely against the
nominal limits, and if anything is over, the margin grows by the excess and the NLP is
re-solved from the previous solution.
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

#: Lowest speed allowed at an interior waypoint, m/s: the chair never stops there.
INTERIOR_SPEED_FLOOR = 0.05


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
def _build_solver(counts: tuple[int, ...], curved: tuple[int, ...], max_iter: int, tol: float):
    """The NLP for one grid layout; route data enter as parameters.

    Parameters of the NLP: Δs (N), κ at the nodes (N+1) and at the interval midpoints
    (N) for a_n, the four corners (κ, κ') of the curvature envelope around every node
    in ``curved`` (4 × 2 per node) for the lateral jerk, (aw_max/k)² and j_max. Nodes
    where the envelope is identically zero (straights) get no lateral-jerk rows: there
    the lateral jerk is exactly 0.
    """
    n = int(sum(counts))
    v = ca.SX.sym("v", n + 1)
    a = ca.SX.sym("a", n + 1)
    h = ca.SX.sym("h", n)
    ds = ca.SX.sym("ds", n)
    kap = ca.SX.sym("kappa", n + 1)
    kap_mid = ca.SX.sym("kappa_mid", n)  # at the arc-length midpoint of each interval
    m = len(curved)
    corners = [(ca.SX.sym(f"k{c}", m), ca.SX.sym(f"dk{c}", m)) for c in range(4)]
    aw2 = ca.SX.sym("aw2")  # (aw_max / k)²
    jmax = ca.SX.sym("jmax")

    v0, v1, a0, a1 = v[:-1], v[1:], a[:-1], a[1:]
    speed = v1 - v0 - h * (a0 + a1) / 2
    advance = v0 * h + h**2 * (2 * a0 + a1) / 6 - ds
    jerk_lo = a1 - a0 + jmax * h  # ≥ 0
    jerk_hi = jmax * h - (a1 - a0)  # ≥ 0
    # Lateral jerk 2 v a κ + v³ κ' is linear in (κ, κ'): bounding it at the four corners
    # of the envelope of (κ, κ') around the node bounds it for every path point there.
    idx = list(curved)
    vc, ac = v[idx], a[idx]
    jerk_n = [2 * vc * ac * k + vc**3 * dk for k, dk in corners]
    v_mid = v0 + h * (3 * a0 + a1) / 8  # speed half-way through each interval
    an = v**2 * kap
    at2 = h * (a0**2 + a0 * a1 + a1**2) / 3
    an_mid = v_mid**2 * kap_mid
    an2 = h * (an[:-1] ** 2 + 4 * an_mid**2 + an[1:] ** 2) / 6  # Simpson
    aw_rows = []
    start = 0
    for c in counts:
        sl = slice(start, start + c)
        aw_rows.append(aw2 * ca.sum1(h[sl]) - ca.sum1(at2[sl] + an2[sl]))  # ≥ 0
        start += c
    g = ca.vertcat(speed, advance, jerk_lo, jerk_hi, *jerk_n, v_mid, *aw_rows)
    x = ca.vertcat(v, a, h)
    p = ca.vertcat(ds, kap, kap_mid, *[ca.vertcat(k, dk) for k, dk in corners], aw2, jmax)
    nlp = {"x": x, "p": p, "f": ca.sum1(h), "g": g}
    opts = {
        "expand": True,
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": tol,
        "ipopt.mu_strategy": "monotone",  # fewer linear solves per iteration than adaptive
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
        Initial relative tightening of every limit inside the optimisation; grown
        automatically if the exact trajectory exceeds a nominal limit between nodes.
    max_iter : int
        IPOPT iteration limit.
    tol : float
        IPOPT convergence tolerance.
    max_rounds : int
        Most solves (first plus re-solves with a larger margin).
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
        self.max_rounds = int(max_rounds)

    def parameterize(self, path: PathLike, limits: Limits) -> Trajectory:
        """Time the motion along ``path``; see the module docstring for the NLP.

        The NLP bounds hold at the grid nodes. After each solve the exact trajectory is
        checked densely against the *nominal* limits; if any is exceeded (between nodes,
        or by the solver's tolerance) the margin grows by the excess and the NLP is
        solved again from the previous solution, up to ``max_rounds`` times.

        Parameters
        ----------
        path : PathLike
            Arc-length parameterised path (m, rad).
        limits : Limits
            Comfort and actuator limits to respect.

        Raises
        ------
        PlanningError
            If IPOPT does not report success (the status is in ``error.status``), or
            if the limits are still exceeded after the last round.
        """
        t_start = time.perf_counter()
        grid = Grid.for_path(path, self.ds, self.min_per_segment)
        kappa = np.asarray(path.evaluate(grid.s).kappa, dtype=float)
        env = _Envelope.around_nodes(path, grid.s)
        solver, n = _build_solver(grid.counts, env.curved, self.max_iter, self.tol)
        margin, x0, iterations = self.margin, None, 0
        for rounds in range(1, self.max_rounds + 1):  # noqa: B007 (reported in info)
            tight = _shrunk(limits, margin)
            cap = tight.speed_cap(env.abs_kappa)
            if x0 is None:
                x0 = _initial_guess(grid.s, cap, tight)
            xs, status, iters = _solve(solver, n, grid, kappa, env, tight, cap, x0, limits)
            iterations += iters
            traj = _trajectory(path, grid, xs, n, limits, self.name)
            excess = _excess(traj, limits)
            if excess <= 1.0 + 1e-9:
                break
            # Over-correct: the optimiser reshapes the profile, so a margin of exactly the
            # excess would leave it riding the new bound with the same overshoot.
            margin = min(margin + 2.0 * (excess - 1.0) + 1e-4, 0.25)
            x0 = xs
        else:
            raise PlanningError(
                f"limits still exceeded by {100 * (excess - 1):.2f} % after {self.max_rounds} "
                f"rounds of tightening; try a finer --ds",
                status="limits_exceeded",
            )
        info = {
            "solver": "ipopt",
            "status": status,
            "iterations": iterations,
            "rounds": rounds,
            "intervals": n,
            "ds_m": self.ds,
            "margin": margin,
            "jerk_bounded": True,
        }
        return Trajectory(
            path=path,
            profile=traj.profile,
            limits=limits,
            method=self.name,
            planning_time_s=time.perf_counter() - t_start,
            info=info,
        )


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


def _solve(solver, n, grid, kappa, env, tight, cap, x0, limits):
    """One IPOPT solve; returns (x, status, iterations) or raises PlanningError."""
    lbv, ubv = np.zeros(n + 1), cap.copy()
    # No stop at interior waypoints: a small speed floor there (bounds as bounds).
    interior = np.cumsum(grid.counts)[:-1]
    lbv[interior] = np.minimum(INTERIOR_SPEED_FLOOR, 0.5 * cap[interior])
    ubv[0] = ubv[-1] = 0.0
    lba, uba = np.full(n + 1, -tight.a_max), np.full(n + 1, tight.a_max)
    lba[0] = uba[0] = lba[-1] = uba[-1] = 0.0
    lbh, ubh = np.full(n, 1e-4), np.full(n, np.inf)
    n_seg = len(grid.counts)
    zero_n, jn = np.zeros(n), np.full(4 * len(env.curved), tight.jerk_max)
    cap_mid = tight.speed_cap(env.abs_kappa_interval)
    lbg = np.concatenate([zero_n, zero_n, zero_n, zero_n, -jn, zero_n, np.zeros(n_seg)])
    ubg = np.concatenate(
        [zero_n, zero_n, np.full(2 * n, np.inf), jn, cap_mid, np.full(n_seg, np.inf)]
    )
    params = np.concatenate(
        [
            np.diff(grid.s),
            kappa,
            env.kappa_mid,
            *env.corners(),
            [(tight.aw_max / limits.k_factor) ** 2],
            [tight.jerk_max],
        ]
    )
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
    return np.asarray(sol["x"]).ravel(), status, int(stats.get("iter_count", -1))


def _trajectory(path, grid, xs, n, limits, name) -> Trajectory:
    v, a, h = xs[: n + 1], xs[n + 1 : 2 * n + 2], xs[2 * n + 2 :]
    t = np.concatenate([[0.0], np.cumsum(h)])
    profile = TimeProfile.from_knots(t, grid.s, np.maximum(v, 0.0), a, np.diff(a) / h)
    return Trajectory(path=path, profile=profile, limits=limits, method=name)


def _excess(traj: Trajectory, limits: Limits, per_interval: int = 8) -> float:
    """Largest ratio of an exact peak (dense samples) or segment a_w to its nominal limit."""
    from .comfort import segment_comfort

    knots = traj.profile.t
    u = np.linspace(0.0, 1.0, per_interval, endpoint=False)
    t = np.append((knots[:-1, None] + np.diff(knots)[:, None] * u).ravel(), knots[-1])
    smp = traj.at(t)
    w_r, w_l = limits.vehicle.wheel_speeds(smp.v, smp.omega)
    ratios = [
        np.max(smp.v) / limits.v_max,
        np.max(np.abs(smp.a_t)) / limits.a_max,
        np.max(np.abs(smp.a_n)) / limits.a_max,
        np.max(np.abs(traj.profile.jerk)) / limits.jerk_max,
        np.max(np.abs(smp.jerk_n)) / limits.jerk_max,
        np.max(np.maximum(np.abs(w_r), np.abs(w_l))) / limits.vehicle.wheel_speed_max,
        max(sc.a_w for sc in segment_comfort(traj)) / limits.aw_max,
    ]
    return float(max(ratios))


@dataclass(frozen=True)
class _Envelope:
    """Range of κ and κ' (dense samples) over each interval and around each node.

    A bound enforced at a node with the worst curvature of its two adjacent intervals
    holds between the nodes too, up to the small change of v and a along an interval.
    """

    k_lo: np.ndarray  # per node, min κ over the adjacent intervals
    k_hi: np.ndarray
    dk_lo: np.ndarray
    dk_hi: np.ndarray
    abs_kappa_interval: np.ndarray  # per interval, max |κ|
    kappa_mid: np.ndarray  # per interval, κ at the arc-length midpoint

    @classmethod
    def around_nodes(cls, path: PathLike, s: np.ndarray, per_interval: int = 8) -> _Envelope:
        u = np.linspace(0.0, 1.0, per_interval + 1)
        pts = s[:-1, None] + np.diff(s)[:, None] * u[None, :]
        g = path.evaluate(pts.ravel())
        k = np.asarray(g.kappa, dtype=float).reshape(pts.shape)
        dk = np.asarray(g.dkappa, dtype=float).reshape(pts.shape)

        def node(stat, arr):
            per = stat(arr, axis=1)
            out = np.empty(s.size)
            out[0], out[-1] = per[0], per[-1]
            out[1:-1] = stat(np.stack([per[:-1], per[1:]]), axis=0)
            return out

        return cls(
            node(np.min, k),
            node(np.max, k),
            node(np.min, dk),
            node(np.max, dk),
            np.abs(k).max(axis=1),
            k[:, per_interval // 2],
        )

    @property
    def abs_kappa(self) -> np.ndarray:
        """Per node, max |κ| over the adjacent intervals."""
        return np.maximum(np.abs(self.k_lo), np.abs(self.k_hi))

    @property
    def curved(self) -> tuple[int, ...]:
        """Nodes whose envelope of κ or κ' is not identically zero."""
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
