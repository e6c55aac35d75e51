"""Plans the tests share, made once per process (``functools.lru_cache``).

A :class:`~comfort_planner.trajectory.trajectory.Trajectory` is immutable, so one plan
serves every test that only reads it. Under mutation testing (``benchmarks/mutation.py``)
each mutant's tests run in a process forked from one that has made these plans, so a
mutant costs its tests, not a CasADi solve per test module. The verdicts remembered for
them are cleared before every test (``conftest.py``): a verification is always computed
by the code under test.
"""

from __future__ import annotations

import functools

import comfort_planner as cp
from comfort_planner.limits import Limits
from comfort_planner.paths.smooth import smooth_path_from_poses
from waypoints import bundled, load_route


@functools.cache
def bundled_plan(name: str):
    """``cp.plan`` of a bundled route (``"AL.csv"``, ``"path1.csv"``) at the defaults."""
    return cp.plan(load_route(bundled(name)))


@functools.cache
def poses_plan(xy: tuple, theta: tuple):
    """``time_parameterize`` of the smooth path through poses (m, rad), default limits."""
    return cp.time_parameterize(
        smooth_path_from_poses([list(p) for p in xy], list(theta)), Limits()
    )
