"""The one interface every time-parameterisation method implements.

A method is an object with a ``name`` and a ``parameterize(path, limits, start=REST,
end=REST)`` (boundary states, :mod:`comfort_planner.boundary`) that returns
a :class:`~comfort_planner.trajectory.Trajectory` or raises :class:`PlanningError`.
Methods are registered by name in :data:`METHODS` so the CLI and the comparison can
find them; adding a method means one new module that defines a class and registers it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

from .boundary import REST, PathState
from .geometry import PathLike
from .limits import Limits
from .trajectory import Trajectory

__all__ = [
    "TimeParameterizer",
    "PlanningError",
    "METHODS",
    "register",
    "get_method",
    "method_names",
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


@runtime_checkable
class TimeParameterizer(Protocol):
    """A time-parameterisation method."""

    name: str

    def parameterize(
        self,
        path: PathLike,
        limits: Limits,
        start: PathState = REST,
        end: PathState | None = REST,
    ) -> Trajectory:
        """Time the motion along ``path`` within ``limits``.

        ``start``/``end`` are the speed and acceleration at the two ends (rest by
        default; ``end=None``: free). A method that cannot honour part of them says so
        in ``Trajectory.info["ignored"]``.

        Parameters
        ----------
        path : PathLike
            Arc-length parameterised path (m, rad).
        limits : Limits
            Comfort and actuator limits to respect.
        start : PathState
            Speed (m/s) and tangential acceleration (m/s²) at the start (default rest).
        end : PathState or None
            The same at the end (default rest); ``None`` leaves the end speed free.

        Raises
        ------
        PlanningError
            If no trajectory within the limits was found.
        """
        ...


#: Registered method factories by name (``"casadi"``, ``"toppra"``, ``"ruckig"``).
METHODS: dict[str, Callable[[], TimeParameterizer]] = {}


def register(name: str):
    """Class decorator registering a method under ``name`` (its default constructor).

    Parameters
    ----------
    name : str
        The name ``get_method`` and ``plan --method`` use.
    """

    def deco(cls):
        METHODS[name] = cls
        return cls

    return deco


def get_method(name: str) -> TimeParameterizer:
    """A default-constructed method by registered name.

    Parameters
    ----------
    name : str
        Registered method name, e.g. ``"toppra"``.

    Raises
    ------
    KeyError
        If no method is registered under ``name``.
    """
    _load_builtin_methods()
    try:
        return METHODS[name]()
    except KeyError:
        raise KeyError(f"unknown method {name!r}; known: {', '.join(sorted(METHODS))}") from None


def _load_builtin_methods() -> None:
    """Import every ``comfort_planner/*_timing.py`` module so it registers its method.

    Imported on first use, not at package import, so ``import comfort_planner`` stays
    light and the method modules may import this one. A new method is one new
    ``<name>_timing.py`` module with a ``@register("<name>")`` class.
    """
    import importlib
    import pkgutil

    package = __name__.rpartition(".")[0]
    for info in pkgutil.iter_modules(importlib.import_module(package).__path__):
        if info.name.endswith("_timing"):
            importlib.import_module(f"{package}.{info.name}")


def method_names() -> tuple[str, ...]:
    """Names of every available method, CasADi first."""
    _load_builtin_methods()
    return tuple(sorted(METHODS, key=lambda n: (n != "casadi", n)))
