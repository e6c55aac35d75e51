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

from . import sizing as _sizing
from .boundary import REST, EndBounds, PathState, require_feasible, start_zone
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
            Which ends are graded (only a rest end needs it: a moving end would get
            intervals too short to cross).
        """
        bounds = np.asarray(path.segment_bounds, dtype=float)
        counts, nodes = [], [np.array([0.0])]
        for s0, s1 in zip(bounds[:-1], bounds[1:], strict=True):
            n = per_segment or max(min_per_segment, int(np.ceil((s1 - s0) / ds)))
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


@lru_cache(maxsize=16)
def _build_solver(
    counts: tuple[int, ...], curved: tuple[int, ...], max_iter: int, tol: float, warm: bool = False
):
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
    if warm:  # re-planning (replanning.py): start from the previous primal-dual point
        opts.update(
            {
                "ipopt.warm_start_init_point": "yes",
                "ipopt.mu_init": 1e-4,
                "ipopt.warm_start_bound_push": 1e-6,
                "ipopt.warm_start_mult_bound_push": 1e-6,
            }
        )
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
        fixed_layout: int | None = None,
        warm_start: bool = False,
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
        # Re-planning (replanning.py): this many intervals per segment, end grading only
        # for a rest end, lateral-jerk rows at every node, so the NLP layout depends
        # only on the number of segments and is reused from one horizon to the next.
        self.fixed_layout = None if fixed_layout is None else int(fixed_layout)
        # ... and with ``warm_start`` each solve of a layout starts from the multipliers of
        # the previous solve of that layout (IPOPT warm start, with a ``guess`` primal).
        self.warm_start = bool(warm_start)
        self._duals: dict = {}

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

        ``guess`` (optional) maps the grid's node arc lengths (m) to a starting point
        ``[v, a, h]`` for IPOPT (a warm start from a previous plan). ``aw_prior`` =
        ``(T0, E0)``: time (s) and ∫(a_t² + a_n²)dt (m²/s³) already driven in the first
        segment before this motion starts (a re-plan mid-segment); the first segment's
        a_w constraint then covers the whole segment, driven part included.

        ``start`` and ``end`` (:class:`~comfort_planner.boundary.PathState`, default
        rest) fix v and a at the first and last node exactly, as bounds; ``end=None``
        leaves them free (within the speed cap and ±a_max).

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
            if the limits are still exceeded after the last round, or (status
            ``"infeasible_boundary"``) if ``start``/``end`` cannot be met.
        """
        t_start = time.perf_counter()
        _sizing.check_grid(float(path.length), self.ds)  # SizeError beyond 20,000 intervals
        require_feasible(path, limits, start, end)  # boundary states (boundary.py)
        graded = (start.v == 0.0, end is not None and end.v == 0.0)  # rest ends only
        grid = Grid.for_path(
            path, self.ds, self.min_per_segment, per_segment=self.fixed_layout, graded=graded
        )
        kappa = np.asarray(path.evaluate(grid.s).kappa, dtype=float)
        env = _Envelope.around_nodes(path, grid.s, all_curved=self.fixed_layout is not None)
        warm = self.warm_start and guess is not None
        solver, n = _build_solver(grid.counts, env.curved, self.max_iter, self.tol, warm)
        duals = self._duals.setdefault((grid.counts, env.curved), {}) if warm else None
        margin, x0, iterations = self.margin, None, 0
        for rounds in range(1, self.max_rounds + 1):  # noqa: B007 (reported in info)
            tight = _shrunk(limits, margin)
            cap = tight.speed_cap(env.abs_kappa)
            ends = (  # boundary states as bounds on node 0 and node N (boundary.py)
                EndBounds.for_state(start, cap[0], tight.a_max),
                EndBounds.for_state(end, cap[-1], tight.a_max),
            )
            if x0 is None and guess is not None:  # warm start (replanning.py)
                x0 = guess(grid.s)
            if x0 is None:
                x0 = _initial_guess(grid.s, cap, tight, ends)
            xs, status, iters = _solve(
                solver, n, grid, kappa, env, tight, cap, x0, limits, ends, aw_prior, duals
            )
            iterations += iters
            traj = _trajectory(path, grid, xs, n, limits, self.name)
            excess = _excess(traj, limits, prior=aw_prior)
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
            "start": start.as_dict(),
            "end": None if end is None else end.as_dict(),
        }
        return Trajectory(
            path=path,
            profile=traj.profile,
            limits=limits,
            method=self.name,
            planning_time_s=time.perf_counter() - t_start,
            info=info,
            start=start,
            end=end,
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


def _solve(
    solver, n, grid, kappa, env, tight, cap, x0, limits, ends, aw_prior=(0.0, 0.0), duals=None
):
    """One IPOPT solve; returns (x, status, iterations) or raises PlanningError."""
    lbv, ubv = np.zeros(n + 1), cap.copy()
    # No stop at interior waypoints: a small speed floor there (bounds as bounds).
    interior = np.cumsum(grid.counts)[:-1]
    lbv[interior] = np.minimum(INTERIOR_SPEED_FLOOR, 0.5 * cap[interior])
    lba, uba = np.full(n + 1, -tight.a_max), np.full(n + 1, tight.a_max)
    zone = start_zone(grid.s, PathState(ends[0].v_lo, ends[0].a_lo))  # boundary.py
    nominal = limits.speed_cap(env.abs_kappa)
    ubv = np.maximum(ubv, cap + zone * (nominal - cap))
    lba -= zone * (limits.a_max - tight.a_max)
    uba += zone * (limits.a_max - tight.a_max)
    ends[0].apply(lbv, ubv, lba, uba, 0)  # start state (boundary.py)
    ends[1].apply(lbv, ubv, lba, uba, n)  # end state, or free
    # No interval is crossed faster than at top speed (a tiny interval after a cut).
    lbh, ubh = np.minimum(1e-4, 0.5 * np.diff(grid.s) / limits.v_max), np.full(n, np.inf)
    n_seg = len(grid.counts)
    jerk_node = tight.jerk_max + zone * (limits.jerk_max - tight.jerk_max)
    zero_n, jn = np.zeros(n), np.tile(jerk_node[list(env.curved)], 4)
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
    m = len(env.curved)
    for node, fixed in ((0, ends[0]), (n, ends[1])):
        if fixed.v_lo == fixed.v_hi and fixed.v_hi > 0.0 and node in env.curved:
            pos = env.curved.index(node)
            rows = 4 * n + np.arange(4) * m + pos
            lbg[rows], ubg[rows] = -np.inf, np.inf
    if ends[0].v_lo == ends[0].v_hi > 0.0:
        ubg[4 * n + 4 * m] = max(ubg[4 * n + 4 * m], limits.speed_cap(env.abs_kappa_interval[0]))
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
    warm = {} if not duals else {"lam_x0": duals["lam_x"], "lam_g0": duals["lam_g"]}
    sol = solver(
        x0=x0,
        p=params,
        lbx=np.concatenate([lbv, lba, lbh]),
        ubx=np.concatenate([ubv, uba, ubh]),
        lbg=lbg,
        ubg=ubg,
        **warm,
    )
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    if status not in _OK_STATUS:
        if status == "Infeasible_Problem_Detected" and not (ends[0].v_hi == 0 == ends[1].v_hi):
            raise PlanningError(
                f"IPOPT found the boundary states infeasible under the limits (start v = "
                f"{ends[0].v_lo:g} m/s, a = {ends[0].a_lo:g} m/s²); the a_w, jerk or speed "
                "bounds leave no motion between them",
                status="infeasible_boundary",
            )
        raise PlanningError(
            f"IPOPT did not converge ({status}) after {stats.get('iter_count', '?')} "
            f"iterations on a {n}-interval grid; try a coarser --ds or looser limits",
            status=status,
        )
    if duals is not None:  # kept for the next warm start of this layout
        duals["lam_x"], duals["lam_g"] = sol["lam_x"], sol["lam_g"]
    return np.asarray(sol["x"]).ravel(), status, int(stats.get("iter_count", -1))


def _trajectory(path, grid, xs, n, limits, name) -> Trajectory:
    v, a, h = xs[: n + 1], xs[n + 1 : 2 * n + 2], xs[2 * n + 2 :]
    t = np.concatenate([[0.0], np.cumsum(h)])
    profile = TimeProfile.from_knots(t, grid.s, np.maximum(v, 0.0), a, np.diff(a) / h)
    return Trajectory(path=path, profile=profile, limits=limits, method=name)


def _excess(traj: Trajectory, limits: Limits, per_interval: int = 8, prior=(0.0, 0.0)) -> float:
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
        max(_with_prior(segment_comfort(traj), prior, limits.k_factor)) / limits.aw_max,
    ]
    return float(max(ratios))


def _with_prior(segments, prior, k_factor: float) -> list[float]:
    """Segment a_w values, the first one including the driven part ``prior = (T0, E0)``."""
    aw = [sc.a_w for sc in segments]
    t0, e0 = prior
    if t0 > 0.0:
        first = segments[0]
        energy = (first.a_wx**2 + first.a_wy**2) * first.duration_s + e0
        aw[0] = k_factor * float(np.sqrt(energy / (first.duration_s + t0)))
    return aw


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
    all_curved: bool = False  # lateral-jerk rows at every node (a fixed layout)

    @classmethod
    def around_nodes(
        cls, path: PathLike, s: np.ndarray, per_interval: int = 8, all_curved: bool = False
    ) -> _Envelope:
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
            all_curved,
        )

    @property
    def abs_kappa(self) -> np.ndarray:
        """Per node, max |κ| over the adjacent intervals."""
        return np.maximum(np.abs(self.k_lo), np.abs(self.k_hi))

    @property
    def curved(self) -> tuple[int, ...]:
        """Nodes whose envelope of κ or κ' is not identically zero."""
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
