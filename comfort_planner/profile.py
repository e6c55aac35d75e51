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
        Knot times, s, strictly increasing, ``t[0] == 0``.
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
        if n == 0 or not np.all(np.diff(self.t) > 0.0) or self.t[0] != 0.0:
            raise ValueError("knot times must start at 0 and increase strictly")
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
        """Total time, s."""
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

    def evaluate(self, t) -> ProfileSample:
        """Exact state at times ``t`` (s), clipped to ``[0, duration]``.

        Parameters
        ----------
        t : array_like
            Times, s, any shape.
        """
        tt = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.t, tt, side="right") - 1, 0, self.jerk.size - 1)
        tau = tt - self.t[k]
        j = self.jerk[k]
        a = self.a[k] + j * tau
        v = self.v[k] + self.a[k] * tau + j * tau**2 / 2
        s = self.s[k] + self.v[k] * tau + self.a[k] * tau**2 / 2 + j * tau**3 / 6
        return ProfileSample(t=tt, s=s, v=v, a=a, jerk=j, interval=k)

    def time_at(self, s_query) -> np.ndarray:
        """First time at which the arc length reaches ``s_query`` (m).

        Assumes a non-decreasing s(t) (v >= 0), which every planner here produces.
        Solved per query with Brent's method on the knot interval that brackets it.

        Parameters
        ----------
        s_query : array_like
            Arc lengths, m.
        """
        from scipy.optimize import brentq

        sq = np.atleast_1d(np.asarray(s_query, dtype=float))
        s_end = np.append(self.s[1:], self.end_state[0])
        out = np.empty_like(sq)
        for i, target in enumerate(sq):
            k = int(np.clip(np.searchsorted(s_end, target, side="left"), 0, self.jerk.size - 1))
            lo, hi = self.t[k], self.t[k + 1]

            def f(tt, target=target):
                return float(self.evaluate(tt).s) - target

            flo, fhi = f(lo), f(hi)
            if flo >= 0.0:
                out[i] = lo
            elif fhi <= 0.0:
                out[i] = hi
            else:
                out[i] = brentq(f, lo, hi, xtol=1e-12, rtol=1e-12)
        return out
