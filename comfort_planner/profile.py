"""Arc length as a function of time: a piecewise-cubic (constant-jerk) profile.

Every timing method produces one. Within knot interval ``k`` (``t_k <= t < t_{k+1}``)
the motion along the path is exactly

    s(t) = s_k + v_k τ + a_k τ²/2 + j_k τ³/6,    τ = t − t_k,

so speed, tangential acceleration and jerk are known in closed form rather than
by differencing. Acceleration may jump at a knot (toppra's constant-acceleration
output does); a jerk-limited method keeps it continuous.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["TimeProfile", "ProfileSample"]


def _frozen(a) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class ProfileSample:
    """Values of a :class:`TimeProfile` at given times (SI units).

    Attributes
    ----------
    t : numpy.ndarray
        Times, s (clipped to the profile).
    s, v, a, jerk : numpy.ndarray
        Arc length (m), speed (m/s), acceleration (m/s²), jerk (m/s³).
    interval : numpy.ndarray of int
        Index of the profile interval of each time.
    """

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    a: np.ndarray
    jerk: np.ndarray
    interval: np.ndarray


@dataclass(frozen=True, eq=False)
class TimeProfile:
    """Piecewise constant-jerk motion along a path.

    Parameters
    ----------
    t : array_like, shape (n + 1,)
        Knot times, s, strictly increasing. ``t[0]`` is the start time: 0 for a plan,
        the re-planning instant for a re-planned continuation (the clock goes on).
    s, v, a : array_like, shape (n,)
        Arc length (m), speed (m/s) and acceleration (m/s²) at the start of each
        interval (right limits).
    jerk : array_like, shape (n,)
        Constant jerk on each interval, m/s³.
    """

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    a: np.ndarray
    jerk: np.ndarray

    def __post_init__(self) -> None:
        for name in ("t", "s", "v", "a", "jerk"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        n = self.jerk.size
        if self.t.shape != (n + 1,) or any(getattr(self, k).shape != (n,) for k in "sva"):
            raise ValueError("TimeProfile needs n + 1 knot times and n values of s, v, a, jerk")
        if n == 0 or not np.all(np.diff(self.t) > 0.0) or self.t[0] < 0.0:
            raise ValueError("knot times must start at t >= 0 and increase strictly")
        if not all(np.all(np.isfinite(getattr(self, k))) for k in ("t", "s", "v", "a", "jerk")):
            raise ValueError("TimeProfile values must be finite")

    @classmethod
    def from_knots(cls, t, s, v, a, jerk) -> TimeProfile:
        """Build from knot states ``s, v, a`` of shape (n + 1,) and ``jerk`` of shape (n,).

        Only the start-of-interval values are kept; the end states are implied by the
        jerk. Use this for jerk-continuous methods.

        Parameters
        ----------
        t : array_like, shape (n + 1,)
            Knot times, s, from 0, strictly increasing.
        s, v, a : array_like, shape (n + 1,)
            Arc length (m), speed (m/s) and acceleration (m/s²) at the knots.
        jerk : array_like, shape (n,)
            Constant jerk on each interval, m/s³.
        """
        return cls(np.asarray(t), np.asarray(s)[:-1], np.asarray(v)[:-1], np.asarray(a)[:-1], jerk)

    @property
    def duration(self) -> float:
        """Total time ``t[-1] − t[0]``, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def start_time(self) -> float:
        """Clock at the first instant, s (0 unless re-planned)."""
        return float(self.t[0])

    @property
    def end_time(self) -> float:
        """Clock at the final instant, s."""
        return float(self.t[-1])

    @property
    def end_state(self) -> tuple[float, float, float]:
        """``(s, v, a)`` at the final instant."""
        h = self.t[-1] - self.t[-2]
        s0, v0, a0, j = self.s[-1], self.v[-1], self.a[-1], self.jerk[-1]
        return (
            float(s0 + v0 * h + a0 * h**2 / 2 + j * h**3 / 6),
            float(v0 + a0 * h + j * h**2 / 2),
            float(a0 + j * h),
        )

    def shifted(self, dt: float = 0.0, ds: float = 0.0) -> TimeProfile:
        """The same motion ``dt`` seconds later and ``ds`` metres further along.

        Parameters
        ----------
        dt : float
            Time shift added to the knot times, s.
        ds : float
            Arc-length shift added to ``s``, m.
        """
        return TimeProfile(self.t + dt, self.s + ds, self.v, self.a, self.jerk)

    def until(self, t_end: float) -> TimeProfile:
        """The part of the motion before ``t_end`` (s), exact (the last piece is cut).

        Parameters
        ----------
        t_end : float
            Clock at which to cut, s, in ``(t[0], t[-1]]``.

        Raises
        ------
        ValueError
            If ``t_end`` is outside ``(t[0], t[-1]]``.
        """
        t_end = float(t_end)
        if not self.t[0] < t_end <= self.t[-1]:
            raise ValueError(f"cut time {t_end!r} is outside ({self.t[0]}, {self.t[-1]}]")
        k = int(np.searchsorted(self.t, t_end, side="left"))  # knots t[:k] are before t_end
        t = np.append(self.t[:k], t_end)
        return TimeProfile(t, self.s[:k], self.v[:k], self.a[:k], self.jerk[:k])

    @classmethod
    def dwell(cls, t0: float, s: float, duration: float) -> TimeProfile:
        """Rest at arc length ``s`` (m) from ``t0`` for ``duration`` seconds (> 0).

        Parameters
        ----------
        t0 : float
            Clock at which the rest starts, s.
        s : float
            Arc length where the chair rests, m.
        duration : float
            Length of the rest, s (> 0).
        """
        return cls(np.array([t0, t0 + duration]), [s], [0.0], [0.0], [0.0])

    @classmethod
    def concatenate(cls, parts, atol: float = 1e-6, accel: bool = True) -> TimeProfile:
        """Join profiles end to start into one.

        Each part must start when and where the previous one ends, with the same speed
        and (if ``accel``) acceleration, to ``atol``; a jump of the jerk is allowed. A
        method whose profiles jump in acceleration anyway (toppra) joins with
        ``accel=False``.

        Parameters
        ----------
        parts : iterable of TimeProfile
            The profiles, in order of time.
        atol : float
            Largest allowed mismatch of time (s), arc length (m), speed (m/s) and, if
            ``accel``, acceleration (m/s²) at each join.
        accel : bool
            Whether the acceleration must also be continuous at the joins.

        Raises
        ------
        ValueError
            If two consecutive parts do not join continuously.
        """
        parts = list(parts)
        if not parts:
            raise ValueError("nothing to concatenate")
        for prev, nxt in zip(parts[:-1], parts[1:], strict=True):
            s1, v1, a1 = prev.end_state
            gap = [
                abs(nxt.t[0] - prev.t[-1]),
                abs(nxt.s[0] - s1),
                abs(nxt.v[0] - v1),
                abs(nxt.a[0] - a1) if accel else 0.0,
            ]
            if max(gap) > atol:
                raise ValueError(
                    "profiles do not join: |Δt|, |Δs|, |Δv|, |Δa| = "
                    + ", ".join(f"{g:.3g}" for g in gap)
                )
        # Rebuild the knot times so each part starts exactly where the previous ended.
        clock, times = parts[0].t[0], []
        for p in parts:
            times.append(p.t[:-1] - p.t[0] + clock)
            clock += p.duration
        t = np.append(np.concatenate(times), clock)
        cat = [np.concatenate([getattr(p, k) for p in parts]) for k in ("s", "v", "a", "jerk")]
        return cls(t, *cat)

    def evaluate(self, t) -> ProfileSample:
        """Exact state at times ``t`` (s), clipped to ``[start_time, end_time]``.

        Parameters
        ----------
        t : array_like
            Times, s, any shape.
        """
        tt = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        k = np.clip(np.searchsorted(self.t, tt, side="right") - 1, 0, self.jerk.size - 1)
        tau = tt - self.t[k]
        j = self.jerk[k]
        a = self.a[k] + j * tau
        v = self.v[k] + self.a[k] * tau + j * tau**2 / 2
        s = self.s[k] + self.v[k] * tau + self.a[k] * tau**2 / 2 + j * tau**3 / 6
        return ProfileSample(t=tt, s=s, v=v, a=a, jerk=j, interval=k)

    def time_at(self, s_query) -> np.ndarray:
        """First time at which the arc length reaches ``s_query`` (m).

        Assumes a non-decreasing s(t) (v >= 0), which every planner here produces. On the
        knot interval that brackets a query, s(t) is the cubic s_k + v_k τ + a_k τ²/2 +
        j_k τ³/6; its root is found by bisection, all queries at once (64 halvings: the
        bracket shrinks below 1e-15 of the interval). Hand-written because
        :func:`scipy.optimize.brentq` solves one scalar root per call (a Python loop over
        the queries) and importing :mod:`scipy.optimize` costs ~0.4 s of CPU at start-up.

        Parameters
        ----------
        s_query : array_like
            Arc lengths, m.

        Raises
        ------
        ValueError
            If a query is NaN.
        """
        sq = np.atleast_1d(np.asarray(s_query, dtype=float))
        if np.isnan(sq).any():
            raise ValueError("time_at: an arc length is NaN")
        s_end = np.append(self.s[1:], self.end_state[0])
        k = np.clip(np.searchsorted(s_end, sq, side="left"), 0, self.jerk.size - 1)
        s0, v0, a0, j0 = self.s[k], self.v[k], self.a[k], self.jerk[k]
        width = self.t[k + 1] - self.t[k]

        def ds(tau):
            return ((j0 * tau / 6.0 + a0 / 2.0) * tau + v0) * tau - (sq - s0)

        lo, hi = np.zeros_like(sq), width.copy()
        below = s0 >= sq  # reached at the knot already
        above = s_end[k] <= sq  # reached only at the next knot (its own value, exactly)
        for _ in range(64):
            mid = 0.5 * (lo + hi)
            inside = ds(mid) < 0.0
            lo = np.where(inside, mid, lo)
            hi = np.where(inside, hi, mid)
        tau = np.where(below, 0.0, np.where(above, width, 0.5 * (lo + hi)))
        return (self.t[k] + tau).reshape(sq.shape)
