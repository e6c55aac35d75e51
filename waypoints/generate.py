"""Random but plausible wheelchair routes, for tests, benchmarks and notebooks.

A route alternates straights and turns, as in a building: a straight of 2–8 m, then a
turn of ±90° (sometimes ±45°) on a radius of 1.2–3 m, and so on. Waypoints sit at both
ends of every turn, with the heading of travel, so a smooth path through them is a
sequence of straights and eased turns like the bundled A–L route.

:func:`hostile_route` is the other kind: what a careless or hostile user may feed the
planner (the campaign of issue 9) — 2–8 waypoints 0.3–30 m apart, heading changes of up
to ±150° between legs, and waypoint headings up to ±0.5 rad off the mean direction of
their two legs. :func:`hostile_family_csv` draws from nine named families of such
routes (:data:`HOSTILE_FAMILIES`, issue 23): very short segments, near U-turns,
collinear runs with off-chord headings, zig-zags, spirals, 50–200 m straights, repeated
waypoints, headings at ±π, and :func:`hostile_route` itself; the fuzz tests and
``benchmarks/bench_random_routes.py`` plan them.
"""

from __future__ import annotations

import numpy as np

from comfort_planner.limits import Limits
from waypoints.route import Route

__all__ = [
    "random_route",
    "hostile_route",
    "hostile_family_csv",
    "hostile_limits",
    "random_limits",
    "HOSTILE_FAMILIES",
]


def random_route(n_waypoints: int, seed: int | np.random.Generator = 0) -> Route:
    """A random route of ``n_waypoints`` poses (metres, radians).

    Parameters
    ----------
    n_waypoints : int
        Number of waypoints, at least 2.
    seed : int or numpy.random.Generator
        Seed (or generator) for reproducible routes.

    Returns
    -------
    Route
        Segments alternate straight (even index) and turn (odd index). Routes may
        cross themselves; nothing here keeps them collision-free.
    """
    if n_waypoints < 2:
        raise ValueError(f"a route needs at least 2 waypoints, got {n_waypoints}")
    rng = np.random.default_rng(seed)
    xy = [np.zeros(2)]
    theta = [0.0]
    for k in range(n_waypoints - 1):
        th = theta[-1]
        fwd = np.array([np.cos(th), np.sin(th)])
        if k % 2 == 0:  # straight
            xy.append(xy[-1] + rng.uniform(2.0, 8.0) * fwd)
            theta.append(th)
        else:  # turn of angle phi on radius r: end point of the circular arc
            phi = rng.choice([np.pi / 2, np.pi / 2, np.pi / 4]) * rng.choice([-1.0, 1.0])
            r = rng.uniform(1.2, 3.0)
            left = np.array([-np.sin(th), np.cos(th)])
            offset = r * np.sin(abs(phi)) * fwd + np.sign(phi) * r * (1 - np.cos(phi)) * left
            xy.append(xy[-1] + offset)
            theta.append(th + phi)
    theta_arr = np.angle(np.exp(1j * np.asarray(theta)))  # keep |theta| <= pi
    return Route.from_arrays(np.asarray(xy), theta_arr)


def hostile_route(seed: int | np.random.Generator = 0) -> Route:
    """A random route with short legs, sharp turns and sloppy headings (metres, radians).

    Parameters
    ----------
    seed : int or numpy.random.Generator
        Seed (or generator) for reproducible routes.

    Returns
    -------
    Route
        2–8 waypoints; consecutive ones 0.3–30 m apart (uniform); each leg turns by up
        to ±150° (uniform) from the previous one; each heading is the direction from the
        previous to the next waypoint (the leg's direction at the ends) plus a uniform
        error of up to ±0.5 rad, wrapped to [-π, π). Such routes often need very tight
        curves; a planner may rightly refuse some of them.
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 9))
    xy = [np.zeros(2)]
    heading = rng.uniform(-np.pi, np.pi)
    for _ in range(n - 1):
        d = rng.uniform(0.3, 30.0)
        heading += rng.uniform(-np.radians(150.0), np.radians(150.0))
        xy.append(xy[-1] + d * np.array([np.cos(heading), np.sin(heading)]))
    pts = np.asarray(xy)
    theta = np.empty(n)
    for i in range(n):
        a, b = pts[max(i - 1, 0)], pts[min(i + 1, n - 1)]
        theta[i] = np.arctan2(b[1] - a[1], b[0] - a[0]) + rng.uniform(-0.5, 0.5)
    return Route.from_arrays(pts, (theta + np.pi) % (2.0 * np.pi) - np.pi)


#: The hostile route families of :func:`hostile_family_route`, each with what it is.
HOSTILE_FAMILIES: dict[str, str] = {
    "short": "3–8 waypoints 2–30 cm apart, turns of up to ±90°",
    "u-turn": "legs turning back by 160–179.9°, 0.5–5 m long",
    "collinear": "4–8 waypoints on one line, headings up to ±0.8 rad off the chord",
    "zigzag": "6–12 legs of 0.4–3 m turning alternately by ±(60–120)°",
    "spiral": "waypoints on a spiral closing to a 0.3–1 m radius, tangent headings",
    "long": "2–4 straights of 50–200 m with turns of up to ±60°",
    "repeated": "a waypoint repeated (same position, or within 1 µm)",
    "pi": "travel along −x: headings of exactly +π and −π mixed, and ±π ± 1e-12",
    "sloppy": "hostile_route: 0.3–30 m legs, turns up to ±150°, headings ±0.5 rad off",
}


def _wrap(theta: np.ndarray) -> np.ndarray:
    return (np.asarray(theta, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def _legs(start_heading: float, lengths, turns) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints of consecutive legs (m) turning by ``turns`` (rad) before each, and the
    headings: the bisector of the two legs at a waypoint, the leg at the ends."""
    heading = start_heading
    pts = [np.zeros(2)]
    dirs = []
    for length, turn in zip(lengths, turns, strict=True):
        heading += turn
        dirs.append(heading)
        pts.append(pts[-1] + length * np.array([np.cos(heading), np.sin(heading)]))
    d = np.asarray(dirs)
    inner = d[:-1] + 0.5 * np.angle(np.exp(1j * (d[1:] - d[:-1])))
    theta = np.concatenate([[d[0]], inner, [d[-1]]])
    return np.asarray(pts), _wrap(theta)


def hostile_family_csv(family: str, seed: int | np.random.Generator = 0) -> str:
    """The route file (CSV text ``name,x,y,theta``, radians, exact floats) of a random
    route of one hostile family.

    Text, not a :class:`Route`: a route file may hold what a ``Route`` refuses (a
    repeated waypoint), and the planner must refuse it from the file.

    Parameters
    ----------
    family : str
        A key of :data:`HOSTILE_FAMILIES`.
    seed : int or numpy.random.Generator
        Seed (or generator) for reproducible routes.

    Returns
    -------
    str
        Such routes may rightly be refused (a repeated waypoint always is) or need very
        tight curves; nothing here keeps them feasible.

    Raises
    ------
    ValueError
        If ``family`` is not one of :data:`HOSTILE_FAMILIES`.
    """
    if family not in HOSTILE_FAMILIES:
        raise ValueError(f"unknown family {family!r}; known: {', '.join(HOSTILE_FAMILIES)}")
    xy, theta = _family(family, np.random.default_rng(seed))
    rows = "".join(
        f"W{i + 1},{float(p[0])!r},{float(p[1])!r},{float(t)!r}\n"
        for i, (p, t) in enumerate(zip(xy, theta, strict=True))
    )
    return "name,x,y,theta\n" + rows


def _family(family: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Waypoint positions (m) and headings (rad) of one route of ``family``."""
    h0 = rng.uniform(-np.pi, np.pi)
    if family == "sloppy":
        r = hostile_route(rng)
        return r.xy, np.asarray(r.theta, dtype=float)
    if family == "short":
        n = int(rng.integers(2, 8))
        xy, th = _legs(h0, rng.uniform(0.02, 0.3, n), rng.uniform(-np.pi / 2, np.pi / 2, n))
        return xy, th
    if family == "u-turn":
        n = int(rng.integers(2, 5))
        turns = rng.choice([-1.0, 1.0], n) * np.radians(rng.uniform(160.0, 179.9, n))
        turns[0] = 0.0
        xy, th = _legs(h0, rng.uniform(0.5, 5.0, n), turns)
        return xy, th
    if family == "collinear":
        n = int(rng.integers(4, 9))
        s = np.cumsum(np.concatenate([[0.0], rng.uniform(0.5, 4.0, n - 1)]))
        xy = s[:, None] * np.array([np.cos(h0), np.sin(h0)])
        return xy, _wrap(h0 + rng.uniform(-0.8, 0.8, n))
    if family == "zigzag":
        n = int(rng.integers(6, 13))
        sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0) * rng.choice([-1.0, 1.0])
        turns = sign * np.radians(rng.uniform(60.0, 120.0, n))
        turns[0] = 0.0
        xy, th = _legs(h0, rng.uniform(0.4, 3.0, n), turns)
        return xy, th
    if family == "spiral":
        n = int(rng.integers(5, 12))
        r_end = rng.uniform(0.3, 1.0)
        r_start = r_end * rng.uniform(3.0, 8.0)
        phi = np.linspace(0.0, rng.uniform(1.5, 3.0) * np.pi, n)
        r = r_start + (r_end - r_start) * phi / phi[-1]
        xy = np.column_stack([r * np.cos(phi + h0), r * np.sin(phi + h0)])
        # tangent of the spiral r(φ): (r' cos − r sin, r' sin + r cos)
        dr = (r_end - r_start) / phi[-1]
        tx = dr * np.cos(phi + h0) - r * np.sin(phi + h0)
        ty = dr * np.sin(phi + h0) + r * np.cos(phi + h0)
        return xy, np.arctan2(ty, tx)
    if family == "long":
        n = int(rng.integers(1, 4))
        turns = rng.uniform(-np.pi / 3, np.pi / 3, n)
        turns[0] = 0.0
        xy, th = _legs(h0, rng.uniform(50.0, 200.0, n), turns)
        return xy, th
    if family == "repeated":
        base = hostile_route(rng)
        xy, th = np.array(base.xy, dtype=float), np.asarray(base.theta, dtype=float)
        k = int(rng.integers(0, len(th)))
        twin = xy[k] + (rng.uniform(-1e-6, 1e-6, 2) if rng.random() < 0.5 else 0.0)
        xy = np.insert(xy, k + 1, twin, axis=0)
        th = np.insert(th, k + 1, th[k])
        return xy, th
    # "pi": travel along −x, headings π and −π (the same direction) mixed
    n = int(rng.integers(2, 7))
    x = -np.cumsum(np.concatenate([[0.0], rng.uniform(0.5, 6.0, n - 1)]))
    y = np.zeros(n)
    pick = rng.integers(0, 4, n)
    theta = np.choose(pick, [np.pi, -np.pi, np.pi - 1e-12, -np.pi + 1e-12])
    return np.column_stack([x, y]), theta


def hostile_limits(seed: int) -> Limits:
    """The limits a hostile route of ``seed`` is planned with (tests and benchmark alike):
    the defaults for even seeds, random ones for odd seeds (a_w 0.1–0.6 m/s², v 0.3–1.9 m/s,
    a 0.3–1.5 m/s², jerk 0.1–1.5 m/s³, k 1.0 or 1.4).

    Parameters
    ----------
    seed : int
        The route's seed.
    """
    if seed % 2 == 0:
        return Limits()
    return random_limits(np.random.default_rng(10**6 + seed))


def random_limits(rng: np.random.Generator) -> Limits:
    """Limits drawn from ``rng``: a_w 0.1–0.6 m/s², v 0.3–1.9 m/s, a 0.3–1.5 m/s², jerk
    0.1–1.5 m/s³ (uniform), k 1.0 or 1.4.

    Parameters
    ----------
    rng : numpy.random.Generator
        Five draws are taken from it, in the order of the fields above.
    """
    return Limits(
        aw_max=float(rng.uniform(0.1, 0.6)),
        v_max=float(rng.uniform(0.3, 1.9)),
        a_max=float(rng.uniform(0.3, 1.5)),
        jerk_max=float(rng.uniform(0.1, 1.5)),
        k_factor=float(rng.choice([1.0, 1.4])),
    )
