"""Every error the toolkit raises for something the user can cause, and the CLIs' exit codes.

Every layer imports its exceptions from here, so no module needs another layer's module
for an exception (and no import can go round in a circle). Each ``str(error)`` is one line
fit for a CLI error message; the CLIs map them to the exit codes below.
"""

from __future__ import annotations

import os

__all__ = [
    "PlanningError",
    "PathError",
    "PathContractError",
    "PolylineError",
    "SegmentError",
    "SizeError",
    "InputError",
    "OutputError",
    "FigureFormatError",
    "TrajectoryCSVError",
    "SampleError",
    "ObstacleFileError",
    "MapError",
    "SpecError",
    "EXIT_OK",
    "EXIT_INPUT",
    "EXIT_PLANNER",
    "EXIT_COLLISION",
    "EXIT_LIMITS",
    "EXIT_INTERRUPTED",
]


class PlanningError(RuntimeError):
    """A timing method could not produce a trajectory that meets the limits.

    Parameters
    ----------
    message : str
        One-line diagnosis, suitable for a CLI error line.
    status : str
        Machine-readable cause, e.g. the solver's return status.
    """

    def __init__(self, message: str, status: str = "failed") -> None:
        super().__init__(message)
        self.status = status


class PathError(ValueError):
    """A route for which no valid smooth path exists; ``str`` is one line naming the segment."""


class PathContractError(ValueError):
    """A path that breaks the :class:`~comfort_planner.paths.geometry.PathLike` contract.

    ``str`` names the attribute or field and what was expected.
    """


class PolylineError(ValueError):
    """A polyline that cannot be turned into a smooth path; ``str`` is one line."""


class SegmentError(ValueError):
    """Line and arc pieces that do not make a path (:func:`comfort_planner.paths.segments.
    path_from_segments`); ``str`` is one line naming the piece and the reason."""


class SizeError(ValueError):
    """The requested work exceeds a documented maximum; ``str`` is one line saying which,
    by how much, and what to change."""


class InputError(ValueError):
    """An input file cannot be read; ``str`` is one line naming the file and the reason."""


class OutputError(OSError):
    """An output cannot be written safely; ``str`` is one line naming the file and why."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else "cannot write output"


class FigureFormatError(ValueError):
    """A figure file name whose suffix is not one of :data:`FIGURE_FORMATS`."""


class TrajectoryCSVError(ValueError):
    """A trajectory CSV that cannot be used; ``str`` is one line naming file and row.

    Parameters
    ----------
    file : str or os.PathLike
        The file read.
    message : str
        What is wrong.
    row : int, optional
        1-based line number in the file, if the problem is on one line.

    Attributes
    ----------
    file : str
        The file read.
    row : int or None
        1-based line number, or ``None``.
    """

    def __init__(self, file: str | os.PathLike, message: str, row: int | None = None) -> None:
        self.file = str(file)
        self.row = row
        where = f"{self.file}:{row}" if row is not None else self.file
        super().__init__(f"{where}: {message}")


class SampleError(ValueError):
    """Samples that cannot be verified as given (too few, times not increasing, segment
    labels that do not fit, a sampling the float resolution cannot resolve); ``str`` is
    one line naming the array, the index and the reason."""


class ObstacleFileError(ValueError):
    """An obstacle map that cannot be used; ``str()`` is one line naming the file.

    Parameters
    ----------
    file : str
        The file (or source label).
    problem : str
        What is wrong with it.

    Attributes
    ----------
    file : str
        The file (or source label) the problem is in.
    """

    def __init__(self, file: str, problem: str) -> None:
        self.file = str(file)
        self.problem = " ".join(str(problem).split())  # one line, whatever GEOS said
        super().__init__(f"{self.file}: {self.problem}")


class MapError(ValueError):
    """An unusable map file; ``str()`` is one line naming the file and the problem."""


class SpecError(ValueError):
    """A campaign spec that cannot be run; ``str()`` is one line naming the file."""


#: Exit code of success.
EXIT_OK = 0
#: Exit code of a bad command line or input file.
EXIT_INPUT = 2
#: Exit code of a planner or solver that failed.
EXIT_PLANNER = 3
#: Exit code of a planned or driven footprint that touches an obstacle.
EXIT_COLLISION = 4
#: Exit code of a result outside its limits (a baseline that violates, verification
#: failed, a tracked run that does not settle or exceeds its documented thresholds).
EXIT_LIMITS = 5
#: Exit code after Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130
