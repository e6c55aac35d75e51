"""The path interface every timing method consumes.

A *path* here is any planar curve parameterised by arc length ``s`` (metres) that can
report position, heading (radians), curvature κ (1/m) and its arc-length derivative
κ' = dκ/ds (1/m²) at any ``s`` in ``[0, length]``, and that knows where its waypoint
segments start and end. :class:`comfort_planner.path.SmoothPath` (η³-splines) is the
toolkit's own; a path built by another planner only has to satisfy :class:`PathLike`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["PathSample", "PathLike", "evaluate_in_chunks", "segment_index"]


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
        """Geometry at arc lengths ``s`` (m), clipped to ``[0, length]``.

        Parameters
        ----------
        s : numpy.ndarray
            Arc lengths, m, of any shape (timing methods pass 1-D arrays); values
            outside ``[0, length]`` are clipped to it.

        Returns
        -------
        PathSample
            Every field a float array of the same shape as ``s``, finite:
            ``s`` the clipped arc lengths (m); ``x, y`` the position (m); ``theta``
            the heading of the tangent (rad, continuous, not wrapped); ``kappa`` the
            signed curvature dθ/ds (1/m, positive turning left); ``dkappa`` its
            arc-length derivative dκ/ds (1/m²).
            :func:`comfort_planner.contract.check_path_contract` tests this.
        """
        ...


def segment_index(s: Any, segment_bounds: np.ndarray, length: float) -> np.ndarray:
    """Index of the segment containing each arc length ``s`` (m), clipped to the path.

    Parameters
    ----------
    s : array_like
        Arc lengths, m, any shape; clipped to ``[0, length]``.
    segment_bounds : numpy.ndarray
        Increasing arc lengths (m) of the segment ends, shape ``(n_segments + 1,)``.
    length : float
        Path length, m.

    Returns
    -------
    numpy.ndarray
        Integer indices in ``[0, n_segments - 1]`` shaped like ``s``. A segment end
        belongs to the segment it starts; ``s = length`` to the last one.
    """
    s_arr = np.clip(np.asarray(s, dtype=float), 0.0, length)
    idx = np.searchsorted(segment_bounds, s_arr, side="right") - 1
    return np.clip(idx, 0, len(segment_bounds) - 2)


def evaluate_in_chunks(
    s: Any, length: float, evaluate_flat: Callable[[np.ndarray], np.ndarray], chunk: int
) -> PathSample:
    """Geometry at arc lengths ``s`` from a flat evaluator, a bounded batch at a time.

    The common body of a path's ``evaluate``: ``s`` is clipped to ``[0, length]``,
    flattened and handed to ``evaluate_flat`` in slices of at most ``chunk`` values (so
    the evaluator's temporaries stay small for any size of ``s``), and the rows are
    returned as read-only copies shaped like ``s``.

    Parameters
    ----------
    s : array_like
        Arc lengths, m, any shape.
    length : float
        Path length, m.
    evaluate_flat : callable
        Maps a 1-D array of ``n`` arc lengths (m, within ``[0, length]``) to an array of
        shape ``(5, n)``: x, y (m), heading θ (rad), κ (1/m) and dκ/ds (1/m²).
    chunk : int
        Largest number of arc lengths passed to ``evaluate_flat`` at once.

    Returns
    -------
    PathSample
        Arrays shaped like ``s`` (``s`` itself clipped to ``[0, length]``).

    Raises
    ------
    ValueError
        If ``s`` contains NaN.
    """
    s_arr = np.asarray(s, dtype=float)
    if np.isnan(s_arr).any():
        raise ValueError("evaluate: s contains NaN")
    shape = s_arr.shape
    flat = np.clip(s_arr.ravel(), 0.0, length)
    out = np.empty((5, flat.size))
    for lo in range(0, flat.size, chunk):
        out[:, lo : lo + chunk] = evaluate_flat(flat[lo : lo + chunk])
    s_out, x, y, th, k, dk = (_frozen_copy(v.reshape(shape)) for v in (flat, *out))
    return PathSample(s=s_out, x=x, y=y, theta=th, kappa=k, dkappa=dk)


def _frozen_copy(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a
