"""Independent verification of a trajectory from its sampled positions and times only.

Nothing here reads a planner's internal variables, its time profile or the path's
curvature: speed, heading, tangential and lateral acceleration, both jerks, wheel
speeds and the per-segment ISO 2631 a_w are recomputed from ``t, x, y`` by
finite differences (:func:`numpy.gradient`, which handles the uneven last step). The
``segment`` column is used only to split the record into waypoint segments.

Finite differences smooth a jump of acceleration over one sample, so a trajectory
whose acceleration jumps (toppra's constant-acceleration output) shows a jerk of
about ``jump / dt`` here: the honest reading of "unbounded jerk" at that resolution.

Reversing. Samples may declare a direction of travel (``direction``, +1 forward, -1
reverse). The heading is then judged *with the sign*, chord by chord
(:func:`direction_checks`): a chord between two samples declared forward must point
along the chair's heading θ, one declared reverse against it; a chord that moves the
other way is a check of its own ("motion against the declared direction", m/s). Nothing
is differenced at rest: a chair that does not move has no chord, and its heading is the
file's θ. Reverse samples are checked against the reverse limits
(:meth:`~comfort_planner.limits.Limits.for_direction`) in checks of their own
("peak reverse speed", "peak reverse |a_t|", "peak reverse |a_n|").

At rest. From rest under |jerk| ≤ J a chair covers at most Jτ³/6 in τ, so the mean
speed over a first step dt is at most J·dt²/6: "at rest" can only be resolved that well
by samples dt apart, and the boundary-state checks allow exactly that offset.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from comfort_planner.errors import PlanningError
from comfort_planner.limits import Limits

__all__ = [
    "MOTION_AGAINST",
    "HEADING",
    "direction_checks",
    "Check",
    "Verification",
    "Kinematics",
    "recompute",
    "verify_samples",
    "verify",
    "certify",
    "Boundary",
    "ACCELERATION_JUMP_CHECKS",
]

#: Check name: largest |da_t/dt| recomputed from the samples, against ``jerk_max``.
PEAK_TANGENTIAL_JERK = "peak tangential jerk"
#: Check names: speed at the first and the last sample, against 0 (at rest).
SPEED_AT_START, SPEED_AT_END = "speed at start", "speed at end"
#: Check name: the smallest speed where the record passes from one segment to the next.
MIN_INTERIOR_SPEED = "min speed at interior waypoints"
#: Check names: |a_t| at the first and the last sample, against 0.
A_T_AT_START, A_T_AT_END = "|a_t| at start", "|a_t| at end"
#: Check name: the largest speed (m/s) of a chord moving against its declared direction.
MOTION_AGAINST = "motion against the declared direction"
#: Check name: the chair's heading θ against the direction of each chord (rad).
HEADING = "heading vs travel direction"
#: Largest angle (rad) by which a chord's direction may lie outside the headings of its
#: two samples.
HEADING_TOL = 1e-2
#: Speeds (m/s) below which a chord is "at rest" and not judged for its direction.
_V_EPS = 1e-3
#: The checks an acceleration jump necessarily breaks (toppra's constant-acceleration
#: output: a jump shows as a jerk of about ``jump / dt``, and the jumps from and to rest
#: leave the end speeds and accelerations off zero at the sampling resolution).
ACCELERATION_JUMP_CHECKS: frozenset[str] = frozenset(
    {PEAK_TANGENTIAL_JERK, SPEED_AT_START, SPEED_AT_END, A_T_AT_START, A_T_AT_END}
)


@dataclass(frozen=True)
class Check:
    """One verified limit.

    Attributes
    ----------
    name : str
        What was checked, e.g. ``"a_w AB"`` or ``"peak lateral jerk"``.
    value : float
        The recomputed worst value (SI units).
    limit : float
        The bound it was compared with.
    ok : bool
        ``value <= limit * (1 + rtol) + atol`` for the check's tolerances (for the one
        lower bound, "min speed at interior waypoints", ``value >= limit``).
    segment : str or None
        The waypoint segment where the worst value occurs (for the per-segment a_w, the
        segment itself); ``None`` when the check has no place (an empty record).
    time : float or None
        The sample time of the worst value, s (``None`` for a per-segment figure).
    """

    name: str
    value: float
    limit: float
    ok: bool
    segment: str | None = None
    time: float | None = None

    def describe(self) -> str:
        """One line: ``"peak lateral jerk 1.03 > 0.939 (segment CD, t = 12.30 s)"``."""
        op = "<" if self.name == MIN_INTERIOR_SPEED else ">"
        where = []
        if self.segment is not None and not self.name.endswith(f" {self.segment}"):
            where.append(f"segment {self.segment}")
        if self.time is not None:
            where.append(f"t = {self.time:.2f} s")
        tail = f" ({', '.join(where)})" if where else ""
        return f"{self.name} {self.value:.4g} {op} {self.limit:.4g}{tail}"


@dataclass(frozen=True, eq=False)
class Kinematics:
    """Quantities recomputed from sampled positions (arrays like ``t``; SI units).

    Attributes
    ----------
    v : numpy.ndarray
        Speed |ṗ|, m/s.
    heading : numpy.ndarray
        Direction of travel atan2(ẏ, ẋ), rad, unwrapped (NaN where v is ~0).
    omega : numpy.ndarray
        Yaw rate of the travel direction, (ẋÿ − ẏẍ)/v², rad/s (0 where v is ~0).
    a_t, a_n : numpy.ndarray
        Tangential dv/dt and lateral (ẋÿ − ẏẍ)/v accelerations, m/s².
    jerk_t, jerk_n : numpy.ndarray
        Their time derivatives, m/s³.
    """

    v: np.ndarray
    heading: np.ndarray
    omega: np.ndarray
    a_t: np.ndarray
    a_n: np.ndarray
    jerk_t: np.ndarray
    jerk_n: np.ndarray


@dataclass(frozen=True)
class Verification:
    """The outcome of :func:`verify_samples`.

    Attributes
    ----------
    checks : tuple of Check
        Every limit, in a fixed order.
    stride : int
        The checks were judged on every ``stride``-th sample (and the last): 1 unless
        the samples are finer than their float or decimal resolution can carry (see
        :func:`verify_samples`).
    """

    checks: tuple[Check, ...]
    stride: int = 1

    @property
    def ok(self) -> bool:
        """True when every check holds."""
        return all(c.ok for c in self.checks)

    def failures(self) -> tuple[Check, ...]:
        """The checks that do not hold."""
        return tuple(c for c in self.checks if not c.ok)

    def describe(self) -> str:
        """One line naming every failed check with its value, limit and place."""
        bad = self.failures()
        if not bad:
            return "every limit holds"
        return "; ".join(c.describe() for c in bad)

    def get(self, name: str) -> Check:
        """The check called ``name``.

        Parameters
        ----------
        name : str
            Check name, e.g. ``"peak speed"`` or ``"a_w AB"``.
        """
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def as_dict(self) -> dict:
        """Plain-JSON form for reports."""
        return {
            "ok": self.ok,
            "stride": self.stride,
            "checks": [
                {
                    "name": c.name,
                    "value": c.value,
                    "limit": c.limit,
                    "ok": c.ok,
                    "segment": c.segment,
                    "time_s": c.time,
                }
                for c in self.checks
            ],
        }


def recompute(t, x, y, v_eps: float = 1e-3) -> Kinematics:
    """Speed, heading, accelerations and jerks from sampled ``t`` (s), ``x``, ``y`` (m).

    Positions are taken relative to the first sample (a far-away origin costs no
    accuracy in the differences) and the arithmetic never warns: a quantity the samples
    cannot carry comes out non-finite, and :func:`verify_samples` refuses it.

    Parameters
    ----------
    t, x, y : array_like
        Strictly increasing times and the positions at those times (at least 3).
    v_eps : float
        Below this speed (m/s) the travel direction is undefined: heading is NaN and
        ω, a_n are set to 0 there.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    with np.errstate(all="ignore"):
        return _recompute(t, x - x[0], y - y[0], v_eps)


def _recompute(t: np.ndarray, x: np.ndarray, y: np.ndarray, v_eps: float) -> Kinematics:
    # Tangential quantities are divided differences of the travelled distance (sum of
    # chords): the k-th divided difference times k! is a positive-kernel average of the
    # k-th derivative over its k + 1 samples, for any spacing, so it can never exceed
    # the true peak. Each is placed at the centre of its samples and interpolated back.
    chord = np.hypot(np.diff(x), np.diff(y))
    v = _divided_difference(t, chord, 1)
    a_t = _divided_difference(t, chord, 2)
    jerk_t = _divided_difference(t, chord, 3)
    # Second-order one-sided differences at the ends: a trajectory may start or end
    # moving (boundary states), where first-order ones leave an O(v·dt) artefact in a_n.
    e2 = 2 if t.size > 2 else 1
    dx = np.gradient(x, t, edge_order=e2)
    dy = np.gradient(y, t, edge_order=e2)
    ddx = np.gradient(dx, t, edge_order=e2)
    ddy = np.gradient(dy, t, edge_order=e2)
    speed = np.hypot(dx, dy)
    moving = speed > v_eps
    safe = np.where(moving, speed, 1.0)
    cross = dx * ddy - dy * ddx
    a_n = np.where(moving, cross / safe, 0.0)
    omega = np.where(moving, cross / safe**2, 0.0)
    heading = np.full_like(v, np.nan)
    if moving.any():
        heading[moving] = np.unwrap(np.arctan2(dy[moving], dx[moving]))
    return Kinematics(
        v=v,
        heading=heading,
        omega=omega,
        a_t=a_t,
        a_n=a_n,
        jerk_t=jerk_t,
        jerk_n=np.gradient(a_n, t, edge_order=e2),
    )


def _divided_difference(t: np.ndarray, chord: np.ndarray, order: int) -> np.ndarray:
    """``order! · d[t_i, …, t_{i+order}]`` of the travelled distance ``d`` (the running sum
    of the ``chord`` lengths) at the centre of each window, resampled to ``t``.

    Started from the chords themselves (``d[t_i, t_{i+1}] = chord_i / h_i``), so a long
    record or a far-away sample never costs the precision of a large running sum.
    """
    d = chord / np.diff(t)
    for k in range(2, order + 1):
        d = np.diff(d) / (t[k:] - t[:-k])
    centre = 0.5 * (t[:-order] + t[order:])
    return np.interp(t, centre, d * math.factorial(order))


def _divided_bound(t: np.ndarray, chord_err: np.ndarray, order: int) -> np.ndarray:
    """Bound on the rounding error of :func:`_divided_difference` of the travelled
    distance, given a bound on the error of every chord (m): the same recursion on
    absolute values, resampled to ``t`` the same way."""
    b = chord_err / np.diff(t)
    for k in range(2, order + 1):
        b = (b[1:] + b[:-1]) / (t[k:] - t[:-k])
    centre = 0.5 * (t[:-order] + t[order:])
    return np.interp(t, centre, b * math.factorial(order))


def _gradient_bound(t: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Bound on the error of ``numpy.gradient(f, t, edge_order=2)`` when every ``f[i]`` is
    off by at most ``err[i]``: the absolute values of its weights (numpy's formulas for
    uneven spacing) applied to ``err``. Needs at least 3 samples."""
    h = np.diff(t)
    out = np.empty_like(err)
    h1, h2 = h[:-1], h[1:]
    out[1:-1] = (
        np.abs(h2 / (h1 * (h1 + h2))) * err[:-2]
        + np.abs((h2 - h1) / (h1 * h2)) * err[1:-1]
        + np.abs(h1 / (h2 * (h1 + h2))) * err[2:]
    )
    h1, h2 = h[0], h[1]
    out[0] = (
        (2 * h1 + h2) / (h1 * (h1 + h2)) * err[0]
        + (h1 + h2) / (h1 * h2) * err[1]
        + h1 / (h2 * (h1 + h2)) * err[2]
    )
    h1, h2 = h[-2], h[-1]
    out[-1] = (
        h2 / (h1 * (h1 + h2)) * err[-3]
        + (h1 + h2) / (h1 * h2) * err[-2]
        + (2 * h2 + h1) / (h2 * (h1 + h2)) * err[-1]
    )
    return out


@dataclass(frozen=True, eq=False)
class _Rounding:
    """Bounds on the rounding error of every recomputed array (same units as the values)."""

    position: np.ndarray  # per coordinate, m
    chord: np.ndarray  # per chord (n - 1), m
    v: np.ndarray
    a_t: np.ndarray
    jerk_t: np.ndarray
    a_n: np.ndarray
    omega: np.ndarray
    jerk_n: np.ndarray


def _rounding(t, x, y, rel_x, rel_y, kin: Kinematics) -> _Rounding:
    """How far float rounding can move each recomputed figure.

    A sampled coordinate carries the rounding of its own magnitude (a few units in the
    last place of ``|x|``, ``|y|``: the arithmetic that produced them), half the decimal
    step it was written with (a file of 6 decimals: 5e-7 m; see
    :func:`_decimal_quantum`), and the float rounding of its time stamp times the local
    speed. Every derivative is
    a linear combination of positions, so the bound follows the same formulas with
    absolute weights (first order in the error for the lateral figures).
    """
    ulp = 4.0 * np.maximum(np.spacing(np.abs(x)), np.spacing(np.abs(y)))
    ulp += 0.5 * max(_decimal_quantum(x), _decimal_quantum(y))  # written with few digits
    h = np.diff(t)
    chord_len = np.hypot(np.diff(rel_x), np.diff(rel_y))
    chord_speed = chord_len / h
    local = np.maximum(np.append(chord_speed, 0.0), np.insert(chord_speed, 0, 0.0))
    # Times on a decimal grid (k·dt) are the sampling instants themselves, not rounded
    # ones: only their float rounding counts.
    pos = ulp + local * 4.0 * np.spacing(np.abs(t))
    chord = math.sqrt(2.0) * (pos[1:] + pos[:-1])
    v = _divided_bound(t, chord, 1)
    a_t = _divided_bound(t, chord, 2)
    jerk_t = _divided_bound(t, chord, 3)
    nv = _gradient_bound(t, pos)  # per velocity component
    na = _gradient_bound(t, nv)  # per acceleration component
    dx = np.gradient(rel_x, t, edge_order=2)
    dy = np.gradient(rel_y, t, edge_order=2)
    acc = np.hypot(np.gradient(dx, t, edge_order=2), np.gradient(dy, t, edge_order=2))
    speed = np.hypot(dx, dy)
    moving = kin.omega != 0.0
    safe = np.where(moving, speed, 1.0)
    dv, da = math.sqrt(2.0) * nv, math.sqrt(2.0) * na
    a_n = np.where(moving, da + 2.0 * acc * dv / safe, 0.0)
    omega = np.where(moving, (da + 3.0 * acc * dv / safe) / safe, 0.0)

    def bound(a: np.ndarray) -> np.ndarray:  # never negative; unknown (NaN) is unbounded
        return np.where(np.isfinite(a), np.abs(a), np.inf)

    return _Rounding(
        position=bound(pos),
        chord=bound(chord),
        v=bound(v),
        a_t=bound(a_t),
        jerk_t=bound(jerk_t),
        a_n=bound(a_n),
        omega=bound(omega),
        jerk_n=bound(_gradient_bound(t, a_n)),
    )


#: A figure whose rounding bound at the typical sample step exceeds this fraction of
#: its limit cannot be judged at that step: :func:`verify_samples` judges every k-th
#: sample instead (the smallest k that resolves every figure), or refuses the samples.
MAX_ROUNDING_FRACTION = 0.1


def _decimal_quantum(a: np.ndarray) -> float:
    """The decimal step ``10^-k`` (k = 0 … 9) every value of ``a`` is a multiple of, as
    a file of positions written with ``k`` decimals gives; 0 when there is none (full
    precision, or steps finer than the 1e-9 m the project resolves) or when ``a`` does
    not vary (a constant is exact)."""
    peak = float(np.max(np.abs(a))) if a.size else 0.0
    if not a.size or float(np.max(a)) == float(np.min(a)):
        return 0.0
    for k in range(10):
        scale = 10.0**k
        if peak * scale >= 2.0**52:  # beyond, every float is an integer multiple
            return 0.0
        r = a * scale
        if np.all(np.abs(r - np.round(r)) <= 1e-6):
            return 1.0 / scale
    return 0.0


def _real_array(name: str, value, n: int | None = None) -> np.ndarray:
    """``value`` as a 1-D float array of finite numbers, or TypeError/SampleError."""
    from comfort_planner.errors import SampleError
    from comfort_planner.io.sizing import MAX_SAMPLES

    accepted = "a 1-D array of real numbers (numpy array, list or tuple)"
    if value is None or isinstance(value, (str, bytes, dict)):
        raise TypeError(f"{name} must be {accepted}, got {type(value).__name__}")
    size = getattr(value, "size", None)
    if size is None:
        try:
            size = len(value)
        except TypeError:
            raise TypeError(f"{name} must be {accepted}, got {type(value).__name__}") from None
    if size > MAX_SAMPLES:
        raise SampleError(f"{name} has {size} samples, more than the maximum {MAX_SAMPLES}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be {accepted} (not ragged)") from None
    if arr.dtype.kind == "c":
        raise TypeError(f"{name} must be real numbers, got complex values ({arr.dtype})")
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be {accepted}, got values of dtype {arr.dtype}")
    if arr.ndim != 1:
        raise SampleError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise SampleError(f"{name} has {arr.size} samples, t has {n}")
    arr = arr.astype(float)
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise SampleError(f"{name}[{int(bad[0])}] is not finite ({float(arr[bad[0]])!r})")
    return arr


def _segment_labels(segment, n: int, names) -> np.ndarray:
    """0-based, non-decreasing integer segment labels of ``n`` samples (see
    :func:`verify_samples`), or TypeError/SampleError naming the first bad one."""
    from comfort_planner.errors import SampleError
    from comfort_planner.io.sizing import MAX_WAYPOINTS

    if segment is None:
        return np.zeros(n, dtype=np.int64)
    if isinstance(segment, (str, bytes, dict)):
        raise TypeError(f"segment must be an array of integers, got {type(segment).__name__}")
    try:
        arr = np.asarray(segment)
    except (TypeError, ValueError):
        raise TypeError("segment must be an array of integers (not ragged)") from None
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"segment must be an array of integers, got values of dtype {arr.dtype}")
    if arr.shape != (n,):
        raise SampleError(f"segment must have one label per sample ({n}), got shape {arr.shape}")
    if arr.dtype.kind == "f":
        bad = np.flatnonzero(~np.isfinite(arr) | (arr != np.round(arr)))
        if bad.size:
            i = int(bad[0])
            raise SampleError(f"segment[{i}] = {float(arr[i])!r} is not an integer label")
    most = len(names) if names is not None else MAX_WAYPOINTS - 1
    bad = np.flatnonzero((arr < 0) | (arr >= most))
    if bad.size:
        i = int(bad[0])
        value = arr[i].item()
        if value < 0:
            why = "labels are 0-based segment indices"
        elif names is not None:
            why = f"only {len(names)} segment_names were given (labels 0 to {len(names) - 1})"
        else:
            why = f"more than the maximum {MAX_WAYPOINTS - 1} segments"
        raise SampleError(f"segment[{i}] = {value!r} is not a segment: {why}")
    labels = arr.astype(np.int64)
    back = np.flatnonzero(np.diff(labels) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise SampleError(
            f"segment[{i}] = {labels[i]} after {labels[i - 1]}: labels must not decrease "
            "(each segment is one run of samples, in order)"
        )
    if names is not None and (labels[0] != 0 or labels[-1] != len(names) - 1):
        raise SampleError(
            f"the samples run from segment {labels[0]} to {labels[-1]}, but "
            f"{len(names)} segment_names were given (0 to {len(names) - 1})"
        )
    return labels


def _pair(name: str, value) -> tuple[float, float]:
    """(speed m/s, acceleration m/s²) from a pair or a PathState-like object."""
    import numbers

    if hasattr(value, "v") and hasattr(value, "a"):
        value = (value.v, value.a)
    try:
        v, a = value
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a (speed m/s, acceleration m/s²) pair or a PathState, got "
            f"{type(value).__name__}"
        ) from None
    for part, what in ((v, "speed"), (a, "acceleration")):
        if isinstance(part, bool) or not isinstance(part, numbers.Real):
            raise TypeError(f"{name} {what} must be a real number, got {type(part).__name__}")
        if not math.isfinite(part):
            raise ValueError(f"{name} {what} must be finite, got {float(part)!r}")
    if v < 0.0:
        raise ValueError(f"{name} speed must be >= 0 (forward only), got {float(v)!r}")
    return float(v), float(a)


def _end_windows(t: np.ndarray, step: float) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
    """Samples (i0, i1, i2) for the first and the last divided differences of the record:
    neighbours at least ``step / 2`` apart, so that a final step much shorter than the
    others (the trip's last instant) does not make them ill-conditioned."""
    n = t.size
    gap = 0.5 * step

    def forward(i: int) -> int:
        j = int(np.searchsorted(t, t[i] + gap, side="left"))
        return min(max(j, i + 1), n - 1)

    def backward(i: int) -> int:
        j = int(np.searchsorted(t, t[i] - gap, side="right")) - 1
        return max(min(j, i - 1), 0)

    a1 = forward(0)
    a2 = forward(a1) if a1 < n - 1 else n - 1
    if a2 <= a1:
        a1, a2 = 1, 2
    b1 = backward(n - 1)
    b0 = backward(b1) if b1 > 0 else 0
    if b0 >= b1:
        b1, b0 = n - 2, n - 3
    return (0, a1, a2), (n - 1, b1, b0)


def direction_checks(t, x, y, theta, direction=None, v_eps: float = _V_EPS):
    """The chair's heading against its motion, chord by chord, with the declared sign.

    For every pair of consecutive samples declared in the same direction d (+1/-1) whose
    chord c = p_{i+1} − p_i is longer than ``v_eps·Δt`` (the chair moves):

    * the speed against the declared direction, max(−d·c·u, 0)/Δt with u the unit
      heading at the mean of the two θ (m/s): a chord that moves backwards on a forward
      leg (or forwards on a reverse one);
    * for a chord moving the declared way (or exactly sideways: a chair cannot slide, so
      that chord is judged too), how far the chord's direction (+π in reverse)
      lies outside the headings θ_i … θ_{i+1} (rad): between two samples the path has a
      tangent parallel to the chord (the mean-value theorem), and the chair's heading is
      that tangent (+π in reverse), so the chord's direction lies within the headings it
      passes, exactly, whatever the curvature.

    A chord across a change of declared direction (a cusp between the samples) and a
    chord at rest are not judged: at rest the heading is θ as given, never a finite
    difference.

    Parameters
    ----------
    t, x, y : array_like
        Times (s, increasing) and positions (m).
    theta : array_like
        The chair's heading per sample, rad (unwrapped here).
    direction : array_like of int, optional
        +1/-1 per sample (default all +1).
    v_eps : float
        Chord mean speed (m/s) below which the chair is taken at rest.

    Returns
    -------
    tuple of numpy.ndarray
        Per sample (the chord that starts there; 0 at the last sample and on chords not
        judged): the speed against the declared direction (m/s) and the heading offset
        (rad).
    """
    t, x, y = (np.asarray(a, dtype=float) for a in (t, x, y))
    n = t.size
    d = np.ones(n, dtype=int) if direction is None else np.where(np.asarray(direction) < 0, -1, 1)
    moving = np.hypot(np.diff(x), np.diff(y)) > v_eps * np.diff(t)
    against, offset, _ = _direction_arrays(t, x, y, theta, d, moving)
    pad = np.zeros(1)
    return np.concatenate([against, pad]), np.concatenate([offset, pad])


def verify_samples(
    t,
    x,
    y,
    segment,
    limits: Limits,
    *,
    theta=None,
    direction=None,
    segment_names=None,
    rtol: float = 0.02,
    check_jerk: bool = True,
    start=None,
    end=(0.0, 0.0),
    stop_waypoints=(),
) -> Verification:
    """Check every limit from samples.

    Every figure is recomputed from ``t, x, y`` (and compared with ``theta``) as the
    module notes say; the verdict is valid at any sampling interval and any coordinate
    within ±2²³ m:

    * Tangential speed, acceleration and jerk are divided differences of the travelled
      distance: averages of the true derivative over their samples, never above its
      peak, whatever the spacing.
    * Rest and boundary states are judged from the first and last divided differences
      with the offset a motion within ``jerk_max`` has there: a chair at rest at ``t0``
      has an average speed of at most ``jerk_max·h²/6`` over the next ``h`` seconds.
    * The heading is compared chord by chord: the direction of each chord between two
      samples must lie between the two samples' ``theta`` (a tangent of the arc between
      them is parallel to the chord); a chair at rest has no chord, and its heading is
      the file's.
    * A segment's a_w is the smallest value the samples allow: the boundary between the
      last sample of one segment and the first of the next may lie anywhere between
      them, so the piece across it counts for either segment, or for none.
    * Every figure is reduced by a bound on its float rounding error (coordinates and
      times carry a few units in their last place; ``t × 1e-300`` or a coordinate of
      1e9 m leave nothing): the value reported is the largest the samples establish.
      When the bound at the typical step exceeds 10 % of a limit
      (:data:`MAX_ROUNDING_FRACTION`) the samples cannot be judged and are refused.

    Parameters
    ----------
    t, x, y : array_like
        Sample times (s, strictly increasing) and positions (m), 1-D real arrays of the
        same length, at least 4 samples (jerk is a third difference), at most
        :data:`~comfort_planner.io.sizing.MAX_SAMPLES`, every value finite.
    segment : array_like of int or None
        Waypoint-segment label of each sample: integers (integral floats accepted) from
        0, non-decreasing (each segment one run of samples); with ``segment_names``, the
        first label is 0 and the last ``len(segment_names) - 1``. ``None``: one segment.
        A segment the samples skip (shorter than the sampling interval) gets no a_w check.
    limits : Limits
        The limits to check.
    theta : array_like, optional
        The trajectory's own heading column (rad, the chair's heading); if given, every
        chord between two samples where the chair moves must point along it (against it
        on reverse samples) and move the declared way (:func:`direction_checks`). At rest
        θ is taken as given.
    direction : array_like of int, optional
        +1 forward / -1 reverse per sample (default all forward). Reverse samples are
        checked against ``limits.for_direction(-1)`` in checks of their own.
    segment_names : sequence of str, optional
        One name per segment, used in the check labels (default ``"segment 0"``, ...).
    rtol : float
        Relative tolerance on every bound, for the finite-difference error, in [0, 1).
    check_jerk : bool
        Include the jerk bounds (a method that cannot bound jerk still gets them
        reported; this only exists for callers that want the other checks alone).
    start, end : (float, float), PathState or None
        Expected (speed m/s, acceleration m/s²) at the first and last sample; ``start``
        defaults to rest, ``end=None`` skips the end checks (a free end).
    stop_waypoints : iterable of int
        Waypoints (index; segment k starts at waypoint k, so 1 to ``n_segments - 1``)
        where the motion stops by design: the speed there must be 0 and they are left out
        of the interior minimum-speed check.

    Returns
    -------
    Verification

    Raises
    ------
    TypeError
        An argument of the wrong type (the message names it and what is accepted):
        ``limits`` not a :class:`Limits`, arrays that are not real numbers (strings,
        complex values, ``None``).
    comfort_planner.errors.SampleError
        Samples that cannot be verified: fewer than 4, arrays of different lengths,
        non-finite values, times that do not increase, segment labels that are not
        integers, negative, decreasing or beyond ``segment_names``, stop waypoints
        that are not interior ones, or a sampling too fine for the float resolution of
        its coordinates (the message says which figure and by how much).
    comfort_planner.errors.SizeError
        Coordinates beyond ±2²³ m (:func:`comfort_planner.io.sizing.check_coordinates`,
        the planner's own maximum).
    ValueError
        ``rtol`` outside [0, 1), a negative or non-finite boundary speed.
    """
    import numbers

    from comfort_planner.errors import SampleError
    from comfort_planner.io.sizing import check_coordinates

    if not isinstance(limits, Limits):
        raise TypeError(
            f"limits must be a comfort_planner.Limits, got {type(limits).__name__}"
            + (" (build one with Limits(**d))" if isinstance(limits, dict) else "")
        )
    if isinstance(rtol, bool) or not isinstance(rtol, numbers.Real):
        raise TypeError(f"rtol must be a real number, got {type(rtol).__name__}")
    if not 0.0 <= rtol < 1.0:
        raise ValueError(f"rtol must be in [0, 1), got {rtol!r}")
    t = _real_array("t", t)
    x = _real_array("x", x, t.size)
    y = _real_array("y", y, t.size)
    if t.size < 4:
        raise SampleError(f"needs at least 4 samples to recompute jerk, got {t.size}")
    step = np.diff(t)
    back = np.flatnonzero(~(step > 0.0))
    if back.size:
        i = int(back[0]) + 1
        raise SampleError(
            f"t must increase strictly: t[{i}] = {float(t[i])!r} after {float(t[i - 1])!r}"
        )
    if segment_names is not None:
        if isinstance(segment_names, str):
            raise TypeError("segment_names must be a sequence of names, not one str")
        segment_names = [str(n) for n in segment_names]
    seg = _segment_labels(segment, t.size, segment_names)
    th = None if theta is None else _real_array("theta", theta, t.size)
    if direction is None:
        d = np.ones(t.size, dtype=int)
    else:
        d = np.where(_real_array("direction", direction, t.size) < 0, -1, 1)
    check_coordinates(x, "x coordinate")
    check_coordinates(y, "y coordinate")
    v0, a0 = (0.0, 0.0) if start is None else _pair("start", start)
    v1, a1 = (None, None) if end is None else _pair("end", end)
    n_seg = len(segment_names) if segment_names is not None else int(seg[-1]) + 1
    names = segment_names if segment_names is not None else [f"segment {i}" for i in range(n_seg)]
    stops = set()
    for k in stop_waypoints:
        if isinstance(k, bool) or not isinstance(k, numbers.Integral):
            raise TypeError(f"stop_waypoints must be integers, got {type(k).__name__} {k!r}")
        if not 0 < int(k) < n_seg:
            raise SampleError(
                f"stop waypoint {int(k)} is not an interior waypoint of the {n_seg} "
                f"segment(s) (1 to {n_seg - 1})"
            )
        stops.add(int(k))

    with np.errstate(all="ignore"):
        return _judge(
            t, x, y, seg, d, names, limits, th, rtol, check_jerk, (v0, a0), (v1, a1), stops
        )


def _unresolved(t, x, y, limits, check_jerk):
    """``(figure, bound, limit, unit, order)`` of every figure whose rounding bound at the
    typical step exceeds :data:`MAX_ROUNDING_FRACTION` of its limit (``order``: how the
    bound shrinks with the step, ``step^-order``), and the kinematics and bounds."""
    rel_x, rel_y = x - x[0], y - y[0]  # differences relative to the first sample
    kin = _recompute(t, rel_x, rel_y, 1e-3)
    err = _rounding(t, x, y, rel_x, rel_y, kin)
    figures = [
        ("speed", err.v, limits.v_max, "m/s", 1),
        ("tangential acceleration", err.a_t, limits.a_max, "m/s²", 2),
        ("lateral acceleration", err.a_n, limits.a_max, "m/s²", 2),
    ]
    if check_jerk:
        figures += [
            ("tangential jerk", err.jerk_t, limits.jerk_max, "m/s³", 3),
            ("lateral jerk", err.jerk_n, limits.jerk_max, "m/s³", 3),
        ]
    bad = []
    for what, bound, limit, unit, order in figures:
        worst = float(np.median(bound))
        if not worst <= MAX_ROUNDING_FRACTION * limit:
            bad.append((what, worst, limit, unit, order))
    return bad, kin, err, rel_x, rel_y


def _judge(t, x, y, seg, d, names, limits, theta, rtol, check_jerk, start, end, stops):
    """The checks of :func:`verify_samples` on validated inputs.

    Samples finer than their resolution can carry are judged on every k-th sample (and
    the last one): still samples of the same motion, so every check stays valid, at a
    coarser step. The smallest k is found from how each rounding bound shrinks with the
    step (``k^-order``) and confirmed; the samples are refused when no k leaves 4.
    """
    from comfort_planner.errors import SampleError

    stride = 1
    bad, kin, err, rel_x, rel_y = _unresolved(t, x, y, limits, check_jerk)
    full = (t, x, y, seg, d, theta)
    while bad:
        need = max((w / (MAX_ROUNDING_FRACTION * lim)) ** (1.0 / o) for _, w, lim, _, o in bad)
        n = full[0].size
        if math.isfinite(need) and stride * need < n:
            stride = max(stride + 1, math.ceil(stride * need * 1.01))
            keep = np.unique(np.append(np.arange(0, n, stride), n - 1))
        else:
            keep = np.arange(0)
        if keep.size < 4:
            what, worst, limit, unit, _ = bad[0]
            extent = float(max(np.max(np.abs(full[1])), np.max(np.abs(full[2]))))
            raise SampleError(
                f"the samples cannot resolve the {what}: at a typical step of "
                f"{float(np.median(np.diff(full[0]))):.3g} s with coordinates up to "
                f"{extent:.3g} m and times up to {float(np.max(np.abs(full[0]))):.3g} s, "
                f"rounding (of the floats and of the digits written) leaves it uncertain by "
                f"±{worst:.3g} {unit}, more than {100 * MAX_ROUNDING_FRACTION:g} % of its "
                f"bound {limit:g}, and too few samples are left to judge it on fewer of them; "
                "write more digits, sample less often or shift to a local origin"
            )
        t, x, y, seg, d = (a[keep] for a in full[:5])
        theta = None if full[5] is None else full[5][keep]
        bad, kin, err, rel_x, rel_y = _unresolved(t, x, y, limits, check_jerk)
    book = _Book(t, seg, names, rtol)
    _peak_checks(book, kin, err, limits, check_jerk, d < 0)
    first, last = _end_windows(t, float(np.median(np.diff(t))))
    _boundary_checks(book, SPEED_AT_START, A_T_AT_START, first, start, rel_x, rel_y, err,
                     limits.jerk_max)  # fmt: skip
    if end[0] is not None:
        _boundary_checks(book, SPEED_AT_END, A_T_AT_END, last, end, rel_x, rel_y, err,
                         limits.jerk_max)  # fmt: skip
    if theta is not None:
        _heading_check(book.add, t, rel_x, rel_y, theta, d, err)
    # Per-segment a_w (eq. 15) from the trapezoid of a_t² + a_n² between samples.
    h = np.diff(t)
    sq = kin.a_t**2 + kin.a_n**2
    piece = 0.5 * (sq[1:] + sq[:-1]) * h  # piece j spans samples j, j + 1
    low = np.minimum(sq[1:], sq[:-1]) * h  # the least a part of piece j can contribute
    for k, value in _segment_aw(t, seg, piece, low, limits.k_factor):
        ok = value <= limits.aw_max * (1 + rtol) + 1e-6
        book.checks.append(
            Check(f"a_w {names[k]}", value, float(limits.aw_max), bool(ok), names[k])
        )
    _interior_checks(book, rel_x, rel_y, err, stops, limits.jerk_max)
    return Verification(tuple(book.checks), stride=stride)


class _Book:
    """The checks of one verification as they are reached, and how each is judged."""

    def __init__(self, t: np.ndarray, seg: np.ndarray, names, rtol: float) -> None:
        self.t, self.seg, self.names, self.rtol = t, seg, names, rtol
        self.checks: list[Check] = []

    def place(self, i):
        """Segment name and time of sample ``i`` (``None, None`` for no place)."""
        if i is None:
            return None, None
        return self.names[int(self.seg[i])], float(self.t[i])

    def add(self, name, values, limit, atol=1e-6, noise=0.0, where=None) -> None:
        """The peak of ``values`` less its rounding bound ``noise``, against ``limit``:
        held when ``peak <= limit (1 + rtol) + atol`` (``atol`` per value, or one).
        ``where`` maps the values' indices to samples (default: the same)."""
        values = np.asarray(values, dtype=float) - noise
        atol = np.broadcast_to(np.asarray(atol, dtype=float), values.shape)
        i = int(np.argmax(values - atol)) if values.ndim else None
        if i is None:
            value, slack, i = float(values), float(atol), where
        else:
            value, slack = float(values[i]), float(atol[i])
            i = int(where[i]) if where is not None else i
        value = max(value, 0.0)
        segment, time = self.place(i)
        ok = value <= limit * (1 + self.rtol) + slack
        self.checks.append(Check(name, value, float(limit), bool(ok), segment, time))


def _peak_checks(
    book: _Book, kin: Kinematics, err: _Rounding, limits: Limits, jerk: bool, rev: np.ndarray
):
    """Peak speed, accelerations, jerks and wheel speed against their limits; the
    samples declared in reverse (``rev``) against ``limits.for_direction(-1)``, in checks
    of their own."""
    veh = limits.vehicle
    fwd = ~rev
    book.add("peak speed", np.where(fwd, kin.v, 0.0), limits.v_max, noise=err.v)
    book.add("peak |a_t|", np.where(fwd, np.abs(kin.a_t), 0.0), limits.a_max, noise=err.a_t)
    book.add("peak |a_n|", np.where(fwd, np.abs(kin.a_n), 0.0), limits.a_max, noise=err.a_n)
    if rev.any():
        back = limits.for_direction(-1)
        book.add("peak reverse speed", np.where(rev, kin.v, 0.0), back.v_max, noise=err.v)
        book.add("peak reverse |a_t|", np.where(rev, np.abs(kin.a_t), 0.0), back.a_max,
                 noise=err.a_t)  # fmt: skip
        book.add("peak reverse |a_n|", np.where(rev, np.abs(kin.a_n), 0.0), back.a_max,
                 noise=err.a_n)  # fmt: skip
    if jerk:
        book.add(PEAK_TANGENTIAL_JERK, np.abs(kin.jerk_t), limits.jerk_max, noise=err.jerk_t)
        book.add("peak lateral jerk", np.abs(kin.jerk_n), limits.jerk_max, noise=err.jerk_n)
    w_r, w_l = veh.wheel_speeds(kin.v, kin.omega)
    w_err = (err.v + 0.5 * veh.track_m * err.omega) / veh.wheel_radius_m
    wheel = np.maximum(np.abs(w_r), np.abs(w_l))
    book.add("peak wheel speed", wheel, veh.wheel_speed_max, noise=w_err)


def _boundary_checks(book, label_v, label_a, idx, state, rel_x, rel_y, err, jerk_max) -> None:
    """Speed and acceleration at one end of the record against the expected ``state``.

    Over [t0, t0 + H] a motion that starts with (v0, a0) and keeps |jerk| ≤ jerk_max
    has a mean speed v0 + a0·H/2 within jerk_max·H²/6, and a second divided difference
    (a hat-kernel mean of a) within jerk_max·(t1 + t2 − 2 t0)/3 of a0; the same backwards
    from the end (``idx`` runs backwards in time there). Rest is v0 = a0 = 0.
    """
    t = book.t
    i0, i1, i2 = idx
    v_state, a_state = state
    chord = np.hypot(np.diff(rel_x), np.diff(rel_y))

    def between(i, j):  # distance travelled and its rounding bound between samples i, j
        lo, hi = min(i, j), max(i, j)
        return float(np.sum(chord[lo:hi])), float(np.sum(err.chord[lo:hi]))

    span1 = abs(t[i1] - t[i0])
    d1, e1 = between(i0, i1)
    sign = 1.0 if i1 > i0 else -1.0  # forward in time at the start, backward at the end
    expected = v_state + sign * a_state * span1 / 2.0
    v_tol = 1e-3 + jerk_max * span1**2 / 6.0
    book.add(label_v, abs(d1 / span1 - expected), v_tol, atol=0.0, noise=e1 / span1, where=i0)
    span2 = abs(t[i2] - t[i1])
    d2, e2 = between(i1, i2)
    width = abs(t[i2] - t[i0])
    acc = sign * 2.0 * (d2 / span2 - d1 / span1) / width
    a_noise = 2.0 * (e2 / span2 + e1 / span1) / width
    a_tol = 2e-2 + jerk_max * (span1 + width) / 3.0
    book.add(label_a, abs(acc - a_state), a_tol, atol=0.0, noise=a_noise, where=i0)


def _interior_checks(book: _Book, rel_x, rel_y, err: _Rounding, stops, jerk_max: float) -> None:
    """The mean speed over the step across each segment boundary: at most the rest
    offset at a stop waypoint (``speed at stops``), at least 1 mm/s elsewhere."""
    t, seg = book.t, book.seg
    h = np.diff(t)
    cross = np.flatnonzero(seg[1:] != seg[:-1])  # step j: from sample j to j + 1
    v_cross = np.hypot(np.diff(rel_x), np.diff(rel_y))[cross] / h[cross]
    v_cross_err = err.chord[cross] / h[cross]
    at_stop = np.isin(seg[cross + 1], list(stops)) if stops else np.zeros(cross.size, bool)
    if at_stop.any():
        tol = 1e-3 + jerk_max * float(np.max(h[cross[at_stop]])) ** 2 / 6.0
        book.add("speed at stops", v_cross[at_stop], tol, atol=0.0,
                 noise=v_cross_err[at_stop], where=cross[at_stop] + 1)  # fmt: skip
    moving = ~at_stop
    if moving.any():
        speeds = v_cross[moving] + v_cross_err[moving]  # the most the samples allow
        j = int(np.argmin(speeds))
        i = int(cross[moving][j]) + 1
        v_min = float(speeds[j])
        segment, time = book.place(i)
        book.checks.append(Check(MIN_INTERIOR_SPEED, v_min, 1e-3, v_min >= 1e-3, segment, time))


def _heading_check(add, t, rel_x, rel_y, theta, d, err) -> None:
    """The file's heading against the direction of travel, chord by chord, with the
    declared sign (:func:`direction_checks`).

    Only chords that rounding resolves to 1 mrad and that move faster than 1 mm/s are
    judged (a chair at rest has no chord); the speed against the declared direction is
    reduced by the chord's rounding bound.
    """
    h = np.diff(t)
    chord = np.hypot(np.diff(rel_x), np.diff(rel_y))
    resolved = (chord > 1e3 * err.chord) & (chord > _V_EPS * h)
    against, offset, judged = _direction_arrays(t, rel_x, rel_y, theta, d, resolved)
    j = np.flatnonzero(judged)
    if not j.size:
        zero, at = np.zeros(1), np.zeros(1, int)
        add(MOTION_AGAINST, zero, 0.0, atol=1e-3, where=at)
        add(HEADING, zero, HEADING_TOL, atol=0.0, where=at)
        return
    add(MOTION_AGAINST, against[j], 0.0, atol=1e-3, noise=err.chord[j] / h[j], where=j)
    add(HEADING, offset[j], HEADING_TOL, atol=0.0, where=j)


def _direction_arrays(t, x, y, theta, d, moving):
    """Per chord: the speed against the declared direction (m/s), the heading offset
    (rad) and whether the chord is judged (``moving`` and both samples declared the same
    way); see :func:`direction_checks`."""
    th = np.unwrap(np.asarray(theta, dtype=float))
    dx, dy, h = np.diff(x), np.diff(y), np.diff(t)
    dd = np.where(d[1:] == d[:-1], d[:-1], 0)
    judged = moving & (dd != 0)
    a, b = th[:-1], th[1:]
    mid = 0.5 * (a + b)
    along = dd * (dx * np.cos(mid) + dy * np.sin(mid))
    against = np.where(judged, np.maximum(-along, 0.0) / h, 0.0)
    heading = np.arctan2(dd * dy, dd * dx)  # the chord's direction as a heading of the chair
    off = np.angle(np.exp(1j * (heading - a)))
    lo, hi = np.minimum(b - a, 0.0), np.maximum(b - a, 0.0)
    outside = np.maximum(np.maximum(lo - off, off - hi), 0.0)
    offset = np.where(judged & (along >= 0.0), outside, 0.0)  # sideways (along 0): judged
    return against, offset, judged


def _segment_aw(t, seg, piece, low, k):
    """``(segment, a_w)`` of every segment with samples: k·√(mean a² over the segment),
    the smallest the samples allow.

    Segment ``s`` owns the pieces between its own samples. The piece across a boundary
    (from the last sample of one segment to the first of the next) holds the boundary
    somewhere inside it, so part of it — from none to all — belongs to each side: that
    part adds at least ``low`` per second (the smaller end value of the trapezoid) and at
    most the whole piece. The mean is monotone in each part, so the smallest lies at a
    corner: each boundary piece counted wholly (at its ``low`` rate) or not at all. Each
    segment's own pieces are summed on their own (:func:`numpy.add.reduceat`, one pass
    over the record), so a bad value in one segment does not leak into the others; a
    NaN there makes that segment's a_w NaN (never a pass).
    """
    h = np.diff(t)
    labels, first = np.unique(seg, return_index=True)
    last = np.append(first[1:] - 1, seg.size - 1)
    inner = np.zeros(first.size)
    spans = last > first
    if spans.any():  # reduceat over [first, last) of every segment: its own pieces
        edges = np.column_stack([first[spans], last[spans]]).ravel()
        inner[spans] = np.add.reduceat(np.append(piece, 0.0), edges)[::2]
    out = []
    for s, f, g, e_in in zip(labels.tolist(), first.tolist(), last.tolist(), inner.tolist(),
                             strict=True):  # fmt: skip
        d_in = t[g] - t[f]
        sides = []
        if f > 0:  # the piece from the previous segment's last sample
            sides.append((low[f - 1], h[f - 1]))
        if g < seg.size - 1:  # the piece to the next segment's first sample
            sides.append((low[g], h[g]))
        best = math.inf
        for mask in range(1 << len(sides)):
            e, d = e_in, d_in
            for bit, (e_side, d_side) in enumerate(sides):
                if mask >> bit & 1:
                    e, d = e + e_side, d + d_side
            if d > 0.0:
                mean = e / d
                best = mean if math.isnan(mean) else min(best, mean)
                if math.isnan(best):
                    break
        value = k * math.sqrt(max(best, 0.0)) if best != math.inf else 0.0
        out.append((s, value))
    return out


#: Verdicts already reached, per trajectory and (dt, rtol). A :class:`Trajectory` is
#: immutable, so its verdict never changes; the planner's own certification, the
#: pipeline and :func:`comfort_planner.time_parameterize` all ask for the same one, and
#: sampling the path is most of its cost.
_VERDICTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def verify(trajectory, dt: float = 0.01, rtol: float = 0.02, *, limits=None) -> Verification:
    """Verify a trajectory, its samples or a plain array of samples with :func:`verify_samples`.

    A :class:`~comfort_planner.trajectory.trajectory.Trajectory` is sampled every ``dt``
    and judged against its own ``limits``, boundary states and stops; it is immutable,
    so its verdict is computed once per ``(dt, rtol, limits)`` and remembered for as
    long as the trajectory lives. A trajectory shorter than ``3 dt`` is sampled at four
    instants (``dt = duration / 3``), the fewest the jerk needs.

    Parameters
    ----------
    trajectory : Trajectory, TrajectorySamples or numpy.ndarray
        What to check: a trajectory; samples of one
        (:class:`~comfort_planner.trajectory.trajectory.TrajectorySamples`, judged rest to
        rest with its ``segment`` labels and ``theta``); or an array of shape ``(n, 3)``
        or ``(n, 4)`` whose columns are ``t`` (s), ``x``, ``y`` (m) and optionally
        ``theta`` (rad), judged rest to rest as one segment. Anything else (a file
        name: read it with :func:`comfort_planner.trajectory.csv_io.read_trajectory_csv`
        or run ``comfort-planner verify``) is a ``TypeError``.
    dt : float
        Sample period of a trajectory, s (> 0, at most its duration; the tolerances are
        set for 10 ms). Ignored for samples.
    rtol : float
        Relative tolerance on every bound, in [0, 1).
    limits : Limits, optional
        The limits to judge against: default the trajectory's own; for samples and
        arrays, default :class:`Limits()`.

    Raises
    ------
    TypeError
        ``trajectory`` of another type, ``dt`` or ``limits`` of the wrong type.
    ValueError
        ``dt`` not positive and finite, or longer than the trajectory.
    comfort_planner.errors.SampleError
        Samples that cannot be verified (see :func:`verify_samples`).
    comfort_planner.errors.SizeError
        If the trip needs more than :data:`~comfort_planner.io.sizing.MAX_SAMPLES` samples.
    """
    import numbers

    from comfort_planner.trajectory.trajectory import Trajectory, TrajectorySamples

    if limits is not None and not isinstance(limits, Limits):
        raise TypeError(f"limits must be a comfort_planner.Limits or None, got "
                        f"{type(limits).__name__}")  # fmt: skip
    if isinstance(rtol, bool) or not isinstance(rtol, numbers.Real):
        raise TypeError(f"rtol must be a real number, got {type(rtol).__name__}")
    if isinstance(trajectory, TrajectorySamples):
        return verify_samples(
            trajectory.t,
            trajectory.x,
            trajectory.y,
            trajectory.segment,
            Limits() if limits is None else limits,
            theta=trajectory.theta,
            rtol=float(rtol),
        )
    if isinstance(trajectory, np.ndarray):
        if trajectory.ndim != 2 or trajectory.shape[1] not in (3, 4):
            raise TypeError(
                "verify: an array must have shape (n, 3) or (n, 4) with columns t, x, y "
                f"[, theta]; got shape {trajectory.shape}"
            )
        cols = trajectory.T
        return verify_samples(
            cols[0],
            cols[1],
            cols[2],
            None,
            Limits() if limits is None else limits,
            theta=cols[3] if cols.shape[0] == 4 else None,
            rtol=float(rtol),
        )
    if not isinstance(trajectory, Trajectory):
        what = type(trajectory).__name__
        hint = (
            " (a file name? read the CSV with comfort_planner.trajectory.csv_io."
            "read_trajectory_csv, or run `comfort-planner verify FILE`)"
            if isinstance(trajectory, (str, bytes)) or hasattr(trajectory, "__fspath__")
            else ""
        )
        raise TypeError(
            "verify: trajectory must be a Trajectory, a TrajectorySamples or an (n, 3|4) "
            f"numpy array of t, x, y [, theta]; got {what}{hint}"
        )
    if isinstance(dt, bool) or not isinstance(dt, numbers.Real):
        raise TypeError(f"dt must be a real number of seconds, got {type(dt).__name__}")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a positive, finite number of seconds, got {dt!r}")
    if dt > trajectory.duration:
        raise ValueError(
            f"dt = {dt:g} s is longer than the {trajectory.duration:.6g} s trajectory; "
            "sample it more often"
        )
    key = (float(dt), float(rtol), limits)
    try:  # a Trajectory (subclasses that are unhashable or without weakrefs: no memo)
        known = _VERDICTS.setdefault(trajectory, {})
    except TypeError:
        known = {}
    if key not in known:
        extra = () if limits is None else (limits,)
        known[key] = _verify(trajectory, float(dt), float(rtol), *extra)
    return known[key]


def adopt_verdicts(new, old) -> None:
    """Let ``new`` share the verdicts of ``old`` (the same motion with other ``info``,
    e.g. :func:`dataclasses.replace` adding diagnostics).

    Parameters
    ----------
    new, old : Trajectory
        Trajectories with the same path, profile, limits and boundary states.
    """
    if old in _VERDICTS:
        _VERDICTS[new] = _VERDICTS[old]


def certify(trajectory, dt: float = 0.01, rtol: float = 0.02) -> Verification:
    """:func:`verify`, raising when a limit fails: certified or refused.

    Parameters
    ----------
    trajectory : Trajectory
        The trajectory to certify against its own ``limits``.
    dt, rtol : float
        As :func:`verify`.

    Returns
    -------
    Verification
        The passing verdict.

    Raises
    ------
    comfort_planner.errors.PlanningError
        Status ``"limits"``, naming every limit that failed, its value and where.
    """

    result = verify(trajectory, dt, rtol)
    if not result.ok:
        raise PlanningError(
            f"{trajectory.method}: the trajectory fails the independent verification: "
            f"{result.describe()}",
            status="limits",
        )
    return result


@dataclass(frozen=True)
class Boundary:
    """What a motion is verified against at its ends and its stops.

    Attributes
    ----------
    start : tuple of float
        Speed (m/s) and tangential acceleration (m/s²) at the first sample.
    end : tuple of float or None
        The same at the last sample; ``None``: a free end (not checked).
    stop_waypoints : tuple of int
        Interior waypoints (index; segment k starts at waypoint k) where the motion
        comes to rest by design.
    """

    start: tuple[float, float] = (0.0, 0.0)
    end: tuple[float, float] | None = (0.0, 0.0)
    stop_waypoints: tuple[int, ...] = ()

    @classmethod
    def of(cls, trajectory) -> Boundary:
        """The boundary states and stop waypoints of a
        :class:`~comfort_planner.trajectory.trajectory.Trajectory`.

        Parameters
        ----------
        trajectory : Trajectory
            Its ``start``, ``end`` and ``stops`` (arc lengths, m) are read; a stop, and a
            cusp of its path, is matched to the waypoint at the same arc length (within
            1 nm).
        """
        from comfort_planner.trajectory.trajectory import stop_waypoints

        stop_wp = stop_waypoints(trajectory)
        start = getattr(trajectory, "start", None)  # absent: rest to rest
        end = getattr(trajectory, "end", None) if hasattr(trajectory, "end") else (0.0, 0.0)
        return cls(
            start=(0.0, 0.0) if start is None else (float(start.v), float(start.a)),
            end=None
            if end is None
            else tuple(map(float, end if isinstance(end, tuple) else (end.v, end.a))),
            stop_waypoints=stop_wp,
        )


def _verify(trajectory, dt: float, rtol: float, limits: Limits | None = None) -> Verification:
    from comfort_planner.io.sizing import check_samples

    check_samples(trajectory.duration, dt, f"the {trajectory.method} trajectory")
    if trajectory.duration < 3.0 * dt:  # the four samples a third difference needs
        dt = trajectory.duration / 3.0
    smp = trajectory.sample(dt)
    b = Boundary.of(trajectory)
    return verify_samples(
        smp.t,
        smp.x,
        smp.y,
        smp.segment,
        trajectory.limits if limits is None else limits,
        theta=smp.theta,
        direction=smp.direction,
        segment_names=trajectory.path.segment_names,
        rtol=rtol,
        start=b.start,
        end=b.end,
        stop_waypoints=b.stop_waypoints,
    )
