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
  :class:`~comfort_planner.trajectory.states.PathState` (rest by default; a free end only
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

The same NLP written stage-wise
-------------------------------
``CasadiTiming(nlp=Formulation.STAGEWISE)`` writes the per-segment a_w bound as a running
state instead: the segment's remaining a_w budget ``w`` is a third state next to ``v`` and
``a`` (reset at each segment start, ``w ≥ 0`` at each segment end, the re-planning prior
its initial value), the jerk a control, so every constraint couples neighbouring nodes
only (:mod:`comfort_planner.timing.casadi_ocp` has the formulation). Same feasible set,
same optimum (trips equal to ~1e-9 relative, tested to 1e-6). It is what a stage-wise
solver needs: ``solver=NLPSolver.FATROP`` hands it to fatrop (CasADi's Riccati-based
interior-point method), up to
:data:`~comfort_planner.timing.casadi_ocp.FATROP_MAX_INTERVALS` grid intervals, with
IPOPT on the same NLP for a round fatrop does not solve. Measured (results.md,
"Planner"): fatrop's repeat call is faster (×1.35–1.45 on A–L, path1, path2), its
first call 3–5× slower (CasADi builds its SX derivatives and sets up its interface in
superlinear time), and IPOPT on the stage-wise NLP is 0.8–0.9× as fast as on the
structured one — so IPOPT on the structured NLP stays the default, and fatrop pays only
where one layout is solved many times (a campaign's cases on one route, an a_w sweep).
Per-segment bounds (``parameterize(..., segment_aw_max=...)``) work in every formulation.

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

import time
from enum import Enum

import numpy as np

from comfort_planner.errors import PlanningError
from comfort_planner.io import sizing as _sizing
from comfort_planner.limits import Limits
from comfort_planner.paths.geometry import PathLike
from comfort_planner.timing.boundary import require_feasible
from comfort_planner.timing.casadi_grid import _CurvatureSamples, _Envelope, _excess
from comfort_planner.timing.casadi_nlp import (
    Grid,
    _bounds,
    _build_solver,
    _end_bounds,
    _ipopt_options,
    _Layout,
    _one_thread_for_the_kkt_solves,
    _params,
    _segment_aw2,
)
from comfort_planner.timing.registry import register
from comfort_planner.trajectory.profile import TimeProfile
from comfort_planner.trajectory.states import REST, PathState
from comfort_planner.trajectory.trajectory import Trajectory

__all__ = [
    "CasadiTiming",
    "Formulation",
    "KNOWN_LINEAR_SOLVERS",
    "NLPSolver",
]

_OK_STATUS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}


#: IPOPT linear solvers that may be named. MUMPS is in every IPOPT build; whether the
#: installed IPOPT can load another is probed (once, with a 1-variable problem) when it
#: is first asked for.
KNOWN_LINEAR_SOLVERS = ("mumps", "ma27", "ma57", "ma77", "ma86", "ma97", "pardiso", "spral")


class Formulation(Enum):
    """How the NLP is written (the same feasible set and optimum either way)."""

    #: Node variables (v, a), interval durations; one a_w row per segment summing over
    #: its intervals; derivatives assembled from kernels (:mod:`.casadi_nlp`).
    STRUCTURED = "structured"
    #: A stage per node with the segment's a_w budget as a running state, every row
    #: coupling neighbouring nodes only (:mod:`.casadi_ocp`).
    STAGEWISE = "stagewise"


class NLPSolver(Enum):
    """The solver the NLP is handed to."""

    #: IPOPT with MUMPS (either formulation).
    IPOPT = "ipopt"
    #: fatrop, a stage-wise interior-point method (the stage-wise formulation only), up
    #: to :data:`~comfort_planner.timing.casadi_ocp.FATROP_MAX_INTERVALS` intervals; IPOPT
    #: beyond that and whenever fatrop does not converge.
    FATROP = "fatrop"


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


#: The probe of :func:`_linear_solver_available`, run in a child process: loading some
#: HSL solvers crashes the process (observed with CasADi 3.8.2's IPOPT and ``ma97``: a
#: segmentation fault, exit 139), and a crash must not take the caller with it.
_PROBE = """
import json
import sys
import casadi as ca
x = ca.SX.sym("x")
opts = json.loads(sys.argv[1])
solver = ca.nlpsol("probe", "ipopt", {"x": x, "f": (x - 1) ** 2}, opts)
try:
    solver(x0=0.0)
except RuntimeError:
    sys.exit(3)
print(solver.stats().get("return_status"))
"""

#: Longest the probe may take, s (it needs about 0.3 s: casadi's import and one solve).
PROBE_TIMEOUT_S = 60.0

_PROBED: dict[str, tuple[bool, str]] = {}  # definite answers only, per process


def _linear_solver_available(name: str) -> bool:
    """Whether this IPOPT build can load the linear solver ``name``
    (:func:`_probe_linear_solver`)."""
    return _probe_linear_solver(name)[0]


def _probe_linear_solver(name: str) -> tuple[bool, str]:
    """``(available, why not)`` for the IPOPT linear solver ``name``: a 1-variable solve
    in a child process (:data:`_PROBE`) running this interpreter with this ``sys.path``,
    so that a solver library that crashes on loading reads as unavailable. Definite
    answers are remembered for the process; a timeout or a child that could not start is
    reported and asked again next time. In a frozen application (``sys.frozen``, or no
    ``sys.executable``) there is no interpreter to start: the probe runs in this process,
    where such a crash cannot be caught."""
    if name in _PROBED:
        return _PROBED[name]
    import json
    import os
    import subprocess
    import sys

    _one_thread_for_the_kkt_solves()  # the child inherits the environment
    opts = {**_ipopt_options(5, 1e-8, name), "ipopt.print_level": 0}
    if getattr(sys, "frozen", False) or not sys.executable:
        return _remember(name, *_probe_here(opts))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    try:
        done = subprocess.run(
            [sys.executable, "-P", "-c", _PROBE, json.dumps(opts)],
            capture_output=True,
            text=True,
            timeout=PROBE_TIMEOUT_S,
            env=env,
            check=False,
            creationflags=getattr(subprocess, "CREATE_NO_WINDOW", 0),  # Windows: no console
        )
    except subprocess.TimeoutExpired:
        return False, f"its probe did not finish in {PROBE_TIMEOUT_S:g} s"
    except OSError as exc:
        return False, f"its probe could not start ({exc.strerror or exc})"
    status = done.stdout.strip().splitlines()[-1:] if done.returncode == 0 else []
    if status and status[0] in _OK_STATUS:
        return _remember(name, True, "")
    if done.returncode < 0:  # killed by a signal: the library crashed IPOPT on loading
        return _remember(name, False, f"loading it crashed IPOPT (signal {-done.returncode})")
    return _remember(name, False, "its library cannot be loaded")


def _probe_here(opts: dict) -> tuple[bool, str]:
    """The probe in this process (frozen applications)."""
    import casadi as ca

    x = ca.SX.sym("x")
    solver = ca.nlpsol("probe", "ipopt", {"x": x, "f": (x - 1) ** 2}, opts)
    try:
        solver(x0=0.0)
    except RuntimeError:
        return False, "its library cannot be loaded"
    ok = str(solver.stats().get("return_status")) in _OK_STATUS
    return ok, "" if ok else "its library cannot be loaded"


def _remember(name: str, ok: bool, why: str) -> tuple[bool, str]:
    _PROBED[name] = (ok, why)
    return ok, why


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
    nlp : Formulation, optional
        How the NLP is written: :attr:`Formulation.STRUCTURED` (one a_w row per segment)
        or :attr:`Formulation.STAGEWISE` (the a_w budget as a running state). Default:
        the one the solver needs — structured for IPOPT, stage-wise for fatrop.
    solver : NLPSolver
        :attr:`NLPSolver.IPOPT` (default) or :attr:`NLPSolver.FATROP` (stage-wise only;
        up to :data:`~comfort_planner.timing.casadi_ocp.FATROP_MAX_INTERVALS` grid
        intervals, the structured NLP with IPOPT beyond; a round fatrop does not solve
        is solved again by IPOPT from the same start; ``info["fallbacks"]`` says so).
        The default is IPOPT on the structured NLP, the fastest measured call on every
        route size (docs/sphinx/results.md, "Planner").
    _legacy_nlp : bool
        Build the NLP the original way (CasADi differentiates the whole expanded graph)
        instead of from structured kernels. Same NLP, same optimum; for the tests and
        the benchmark that compare the two.

    Raises
    ------
    ValueError
        If ``ds``, ``margin`` or ``linear_solver`` is out of range, or ``solver`` is
        fatrop with the structured NLP.
    TypeError
        If ``nlp`` or ``solver`` is not a :class:`Formulation` / :class:`NLPSolver`.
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
        nlp: Formulation | None = None,
        solver: NLPSolver = NLPSolver.IPOPT,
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
        if not isinstance(solver, NLPSolver):
            raise TypeError(f"solver must be an NLPSolver, got {type(solver).__name__}")
        if nlp is not None and not isinstance(nlp, Formulation):
            raise TypeError(f"nlp must be a Formulation or None, got {type(nlp).__name__}")
        if nlp is None:
            nlp = Formulation.STAGEWISE if solver is NLPSolver.FATROP else Formulation.STRUCTURED
        if solver is NLPSolver.FATROP and nlp is not Formulation.STAGEWISE:
            raise ValueError("the fatrop solver needs the stage-wise NLP (nlp=STAGEWISE)")
        if self._legacy and nlp is not Formulation.STRUCTURED:
            raise ValueError("_legacy_nlp is the structured NLP built the original way")
        self.nlp = nlp
        self.solver = solver

    def parameterize(
        self,
        path: PathLike,
        limits: Limits,
        start: PathState = REST,
        end: PathState | None = REST,
        *,
        guess=None,
        aw_prior: tuple[float, float] = (0.0, 0.0),
        segment_aw_max=None,
    ) -> Trajectory:
        """Time the motion along ``path``; see the module docstring for the NLP.

        ``start`` and ``end`` (:class:`~comfort_planner.trajectory.states.PathState`, default
        rest) fix v and a at the first and last node exactly, as bounds; ``end=None``
        leaves them free (within the speed cap and ±a_max). ``guess`` (optional) maps
        the grid's node arc lengths (m) to a starting point ``[v, a, h]`` for IPOPT (a
        warm start from a previous plan). ``aw_prior = (T0, E0)``: time (s) and
        ∫(a_t² + a_n²)dt (m²/s³) already driven in the first segment before this motion
        starts (a re-plan mid-segment); the first segment's a_w constraint then covers
        the whole segment, driven part included. Such a tail is not certified on its own
        (its first segment's a_w only holds with the driven part): verify the spliced
        motion (:func:`comfort_planner.timing.replanning.splice`).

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
        segment_aw_max : sequence of float, optional
            An a_w bound per segment of ``path.segment_names`` (m/s²), each in
            (0, ``limits.aw_max``]; recorded in ``info["segment_aw_max"]``. The
            verification still checks ``limits.aw_max``: a tighter bound only makes a
            plan safer. Default: ``limits.aw_max`` for every segment.

        Raises
        ------
        ValueError
            If ``segment_aw_max`` does not give one bound in (0, aw_max] per segment.
        PlanningError
            If IPOPT does not report success (the status is in ``error.status``), if
            the linear solver is not available, if a limit is still exceeded after
            the last round or fails the independent verification (the message names it),
            or (status ``"infeasible_boundary"``) if ``start``/``end`` cannot be met.
        comfort_planner.errors.SizeError
            If the grid would exceed :data:`~comfort_planner.io.sizing.MAX_GRID_INTERVALS`.
        """
        t_start = time.perf_counter()
        n_seg = len(path.segment_names)
        if segment_aw_max is None:
            seg_aw = np.full(n_seg, limits.aw_max)
        else:
            seg_aw = np.asarray(segment_aw_max, dtype=float)
            if seg_aw.shape != (n_seg,):
                raise ValueError(
                    f"segment_aw_max needs one bound per segment ({n_seg}), got {seg_aw.shape}"
                )
            if not np.all((seg_aw > 0.0) & (seg_aw <= limits.aw_max)):
                raise ValueError(f"segment_aw_max must lie in (0, aw_max = {limits.aw_max:g}] m/s²")
        if self.linear_solver != "mumps":
            available, why = _probe_linear_solver(self.linear_solver)
            if not available:
                raise PlanningError(
                    f"IPOPT linear solver {self.linear_solver!r} is not available in this "
                    f"installation ({why}); 'mumps' always is",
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
        backend = _Backend.choose(self, grid.counts, env.curved, warm)
        layout = _Layout(grid.counts, env.curved)
        duals = self._duals.setdefault(backend.key, {}) if warm else None
        margin, x0, iterations, fallbacks = self.margin, None, 0, []
        for rounds in range(1, self.max_rounds + 1):  # noqa: B007 (reported in info)
            tight = _shrunk(limits, margin)
            ends = _end_bounds(start, end, env, tight)
            if x0 is None and guess is not None:  # warm start (replanning.py)
                x0 = guess(grid.s)
            if x0 is None:
                x0 = _initial_guess(grid.s, tight.speed_cap(env.abs_kappa), tight, ends)
            bounds = _bounds(layout, grid, env, tight, limits, ends, aw_prior, seg_aw)
            xs, status, iters = backend.solve(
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
                seg_aw,
                fallbacks,
            )
            iterations += iters
            profile = _profile(grid, layout, xs)
            worst, excess = _excess(path, profile, grid, curv, limits, aw_prior, seg_aw)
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
                "try a finer grid (CasadiTiming(ds=...))",
                status="limits_exceeded",
            )
        info = {
            "solver": backend.last_solver,
            "status": status,
            "iterations": iterations,
            "rounds": rounds,
            "intervals": layout.n,
            "ds_m": self.ds,
            "margin": margin,
            "jerk_bounded": True,
            "linear_solver": self.linear_solver,
            "nlp": "legacy" if self._legacy else backend.nlp.value,
            "start": start.as_dict(),
            "end": None if end is None else end.as_dict(),
        }
        if backend.size_fallback or fallbacks:
            info["fallbacks"] = ([backend.size_fallback] if backend.size_fallback else []) + [
                *fallbacks
            ]
        if segment_aw_max is not None:
            info["segment_aw_max"] = [float(b) for b in seg_aw]
        info["verified"] = self._certifies(aw_prior)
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
        if info["verified"]:
            self._certify(traj)
        return traj

    def _certifies(self, aw_prior: tuple[float, float]) -> bool:
        """Whether the result is certified here: asked for, and not a re-planned tail
        (whose first segment's a_w holds only with the part already driven)."""
        return self.certify and aw_prior == (0.0, 0.0)

    def _certify(self, traj: Trajectory) -> None:
        """The independent verification of the result, or :class:`PlanningError`."""
        from comfort_planner.verification.checks import certify as certify_or_raise

        certify_or_raise(traj)


def _shrunk(limits: Limits, margin: float) -> Limits:
    """``limits`` with every bound tightened by the relative ``margin`` (below the
    documented minima if need be: a planner's inner bound, see :meth:`Limits.tightened`)."""
    return limits.tightened(margin)


def _solve(
    solver, layout, grid, kappa, env, tight, limits, x0, attempt, margin, bounds, ends, duals,
    seg_aw,
):  # fmt: skip
    """One IPOPT solve; returns (x, status, iterations) or raises PlanningError.

    The figures of a failure are this solve's own (its status and iteration count),
    with the attempt number and margin it was solved with. ``duals`` (a dict, or None)
    holds the multipliers of the previous solve of this layout for a warm start and
    receives this solve's.
    """
    warm = {} if not duals else {"lam_x0": duals["lam_x"], "lam_g0": duals["lam_g"]}
    sol = solver(x0=x0, p=_params(grid, kappa, env, tight, limits, seg_aw), **bounds, **warm)
    status, iters = _ipopt_status(solver.stats())
    if status not in _OK_STATUS:
        _raise_ipopt_failure(status, iters, layout, attempt, margin, ends)
    if duals is not None:  # kept for the next warm start of this layout
        duals["lam_x"], duals["lam_g"] = sol["lam_x"], sol["lam_g"]
    return np.asarray(sol["x"]).ravel(), status, iters


def _ipopt_status(stats: dict) -> tuple[str, int]:
    """IPOPT's return status and iteration count from ``solver.stats()``."""
    status = str(stats.get("return_status", "unknown"))
    # IPOPT leaves iter_count uninitialised when it stops before iterating (e.g.
    # Invalid_Option); the per-iteration record exists only when it did iterate.
    iters = int(stats.get("iter_count", 0)) if "iterations" in stats else 0
    return status, iters


def _raise_ipopt_failure(status, iters, layout, attempt, margin, ends):
    """The PlanningError of an IPOPT solve that did not converge (always raises)."""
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
        "try a coarser grid (CasadiTiming(ds=...)) or looser limits",
        status=status,
    )


class _Backend:
    """The formulation and solver of one call, chosen once from the method's options and
    the grid size; :meth:`solve` runs one round."""

    def __init__(self, method, counts, curved, warm: bool, nlp, solver, size_fallback=None):
        self.method, self.counts, self.curved, self.warm = method, counts, curved, warm
        self.nlp, self.solver, self.size_fallback = nlp, solver, size_fallback
        self.last_solver = solver.value
        self.key = (counts, curved, nlp.value)

    @classmethod
    def choose(cls, method, counts, curved, warm: bool) -> _Backend:
        from comfort_planner.timing.casadi_ocp import FATROP_MAX_INTERVALS

        nlp, solver = method.nlp, method.solver
        n = int(sum(counts))
        if solver is NLPSolver.FATROP and n > FATROP_MAX_INTERVALS:
            # CasADi's fatrop interface sets up in O(N²): the structured NLP with IPOPT,
            # the fastest at this size, instead.
            reason = {"round": 0, "from": "fatrop", "reason": "size", "intervals": n}
            return cls(
                method, counts, curved, warm, Formulation.STRUCTURED, NLPSolver.IPOPT, reason
            )
        return cls(method, counts, curved, warm, nlp, solver)

    def _solver(self, solver: NLPSolver):
        m = self.method
        if self.nlp is Formulation.STRUCTURED:
            built, _ = _build_solver(
                self.counts, self.curved, m.max_iter, m.tol, m.linear_solver, m._legacy, self.warm
            )
            return built, None
        from comfort_planner.timing.casadi_ocp import _build_stage_solver

        return _build_stage_solver(
            self.counts, self.curved, m.max_iter, m.tol, m.linear_solver, solver.value, self.warm
        )

    def solve(
        self, layout, grid, kappa, env, tight, limits, x0, attempt, margin, bounds, ends, duals,
        seg_aw, fallbacks,
    ):  # fmt: skip
        """One round: ``(x = [v, a, h], status, iterations)`` or :class:`PlanningError`.

        fatrop's failures (any flag but success or the acceptable level, or an exception
        from its interface) are solved again by IPOPT on the same stage-wise NLP from the
        same start; ``fallbacks`` receives a record of each.
        """
        solver, stage = self._solver(self.solver)
        if stage is None:
            self.last_solver = NLPSolver.IPOPT.value
            return _solve(
                solver, layout, grid, kappa, env, tight, limits, x0, attempt, margin, bounds,
                ends, duals, seg_aw,
            )  # fmt: skip
        from comfort_planner.timing import casadi_ocp as ocp

        seg = np.repeat(np.arange(len(self.counts)), self.counts)
        params = ocp._stage_params(
            stage, grid, kappa, env, _segment_aw2(seg_aw, tight, limits)[seg]
        )
        sb = ocp._stage_bounds(stage, layout, bounds, tight.jerk_max)
        z0 = ocp._stage_start(
            stage, np.asarray(x0, dtype=float), params, sb["lbx"][stage.var("w")[0]]
        )
        if self.solver is NLPSolver.FATROP:
            try:
                sol = solver(x0=z0, p=params, **sb)
                stats = solver.stats()
                flag = _fatrop_flag(stats.get("return_status"))
                iters = int(stats.get("iter_count", 0))
            except RuntimeError as exc:  # fatrop's interface raises on a failed step
                flag, iters, sol = (
                    None,
                    0,
                    f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}",
                )
            if flag is not None and flag.ok:
                self.last_solver = NLPSolver.FATROP.value
                return ocp._to_vah(stage, np.asarray(sol["x"]).ravel()), flag.name, iters
            fallbacks.append(
                {
                    "round": attempt,
                    "from": "fatrop",
                    "reason": flag.name if flag is not None else sol,
                    "iterations": iters,
                }
            )
            solver, stage = self._solver(NLPSolver.IPOPT)
        self.last_solver = NLPSolver.IPOPT.value
        warm = {} if not duals else {"lam_x0": duals["lam_x"], "lam_g0": duals["lam_g"]}
        sol = solver(x0=z0, p=params, **sb, **warm)
        status, iters = _ipopt_status(solver.stats())
        if status not in _OK_STATUS:
            _raise_ipopt_failure(status, iters, layout, attempt, margin, ends)
        if duals is not None:  # IPOPT warm start of this layout (re-planning)
            duals["lam_x"], duals["lam_g"] = sol["lam_x"], sol["lam_g"]
        return ocp._to_vah(stage, np.asarray(sol["x"]).ravel()), status, iters


def _fatrop_flag(value):
    """The :class:`~comfort_planner.timing.casadi_ocp.FatropFlag` of a return status
    (None if it is not one)."""
    from comfort_planner.timing.casadi_ocp import FatropFlag

    try:
        return FatropFlag(int(value))
    except (TypeError, ValueError):
        return None


def _profile(grid: Grid, layout: _Layout, xs: np.ndarray) -> TimeProfile:
    v, a, h = layout.split(xs)
    t = np.concatenate([[0.0], np.cumsum(h)])
    return TimeProfile.from_knots(t, grid.s, np.maximum(v, 0.0), a, np.diff(a) / h)


# --------------------------------------------------------------------------- curvature


# --------------------------------------------------------------------------- check


def _initial_guess(s: np.ndarray, cap: np.ndarray, limits: Limits, ends) -> np.ndarray:
    """A gentle, roughly feasible start: forward–backward pass at a low acceleration.

    The acceleration used is a quarter of ``aw_max/k`` so the a_w rows start feasible;
    the optimiser then speeds things up.
    """
    a_lim = 0.25 * limits.aw_max / limits.k_factor
    ds = np.diff(s)
    v2 = np.minimum(cap, 0.9 * limits.v_max) ** 2
    v2[0], v2[-1] = min(v2[0], ends[0].guess_v ** 2), min(v2[-1], ends[1].guess_v ** 2)
    # Forward then backward: v2_i = min(v2_i, v2_{i−1} + 2 a Δs), whose solution is the
    # running minimum of v2_k + 2 a (s_i − s_k) over k ≤ i (and mirrored backwards).
    reach = np.concatenate([[0.0], np.cumsum(2 * a_lim * ds)])
    v2 = np.minimum.accumulate(v2 - reach) + reach
    back = reach[-1] - reach
    v2 = (np.minimum.accumulate((v2 - back)[::-1]) + back[::-1])[::-1]
    v = np.sqrt(np.maximum(v2, 0.0))
    # Durations from the mean speed; never shorter than a jerk-limited start would allow.
    vm = 0.5 * (v[:-1] + v[1:])
    h = np.maximum(ds / np.maximum(vm, 1e-3), (6.0 * ds / limits.jerk_max) ** (1.0 / 3.0) * 0.5)
    a = np.zeros_like(v)
    a[1:-1] = (v[2:] - v[:-2]) / (h[1:] + h[:-1])
    a[0], a[-1] = ends[0].a_lo, 0.5 * (ends[1].a_lo + ends[1].a_hi)
    return np.concatenate([v, a, h])
