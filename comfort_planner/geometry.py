"""The path interface every timing method consumes.

A *path* here is any planar curve parameterised by arc length ``s`` (metres) that can
report position, heading (radians), curvature κ (1/m) and its arc-length derivative
κ' = dκ/ds (1/m²) at any ``s`` in ``[0, length]``, and that knows where its waypoint
segments start and end. :class:`comfort_planner.path.SmoothPath` (η³-splines) is the
toolkit's own; a path built by another planner only has to satisfy :class:`PathLike`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["PathSample", "PathLike"]


@dataclass(frozen=True)
class PathSample:
    """Geometry of a path at a set of arc lengths (all arrays of the same shape).

    Attributes
    ----------
    s : numpy.ndarray
        Arc length, m.
    x, y : numpy.ndarray
        Position, m.
    theta : numpy.ndarray
        Heading, rad, continuous along the path (not wrapped).
    kappa : numpy.ndarray
        Signed curvature κ, 1/m (positive turning left).
    dkappa : numpy.ndarray
        Curvature derivative dκ/ds, 1/m².
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    kappa: np.ndarray
    dkappa: np.ndarray


@runtime_checkable
class PathLike(Protocol):
    """What a timing method needs from a path.

    Attributes
    ----------
    length : float
        Total arc length, m.
    segment_bounds : numpy.ndarray
        Arc length of every waypoint, shape ``(n_segments + 1,)``, starting at 0 and
        ending at ``length``.
    segment_names : tuple of str
        One name per segment, e.g. ``("AB", "BC", ...)``.
    """

    length: float
    segment_bounds: np.ndarray
    segment_names: tuple[str, ...]

    def evaluate(self, s: np.ndarray) -> PathSample:
        """Geometry at arc lengths ``s`` (m), clipped to ``[0, length]``."""
        ...
