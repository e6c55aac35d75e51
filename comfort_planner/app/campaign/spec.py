"""Campaigns: the product of routes × methods × limits × tracking options, run on Dask.

A campaign spec (TOML; paths relative to the spec file or absolute) names the cases::

    routes = ["routes/*.csv"]          # files or globs; or [all_pairs] map = "site.toml"
    methods = ["casadi"]

    [limits]                           # any Limits field: a number or a list of them
    aw_max = [0.25, 0.31]

    [track]                            # optional: closed-loop verification of every case
    init_error = [[-1.0, -1.0, 0.0], [0.0, 0.0, 0.0]]
    seeds = [0, 1]
    certify = "closed-loop"            # optional: certify every plan for the chair first

:func:`load_spec` validates it strictly (:class:`SpecError`, one line) and sizes it
before anything is allocated; :meth:`Spec.cases` yields one :class:`CampaignCase` per
combination, each with a stable :attr:`~CampaignCase.case_id` (a hash of its canonical
content: the route's text, not its modification time). :func:`run_campaign` runs the
cases not yet recorded in the output folder on a ``dask.distributed`` client, one task
per case (:func:`comfort_planner.app.pipeline.run_case` on the worker), commits rows as
cases finish (Parquet parts, written atomically, deduplicated by ``case_id``), and
merges them into ``results.parquet`` / ``results.csv`` plus ``summary.png``.

Routes (and the obstacle map) are scattered to the workers once, not sent per case, and
each worker process keeps its routes' smooth paths and its CasADi NLPs between cases.
"""

from __future__ import annotations

import functools
import glob
import hashlib
import itertools
import json
import math
import os
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from comfort_planner.app.pipeline import (
    Case,
    RouteText,
    TimingOptions,
)
from comfort_planner.errors import InputError, MapError, ObstacleFileError, SpecError
from comfort_planner.limits import Limits

__all__ = [
    "TrackGrid",
    "RouteEntry",
    "Spec",
    "CampaignCase",
    "COLUMNS",
    "LIMIT_FIELDS",
    "load_spec",
    "parse_spec",
]

#: The :class:`~comfort_planner.limits.Limits` fields a spec may grid over.
LIMIT_FIELDS = ("aw_max", "v_max", "a_max", "jerk_max", "k_factor")
#: The spec's ``track.navigation`` values: dead reckoning, the marker EKF, the marker EKF
#: with a yaw-rate gyro for the heading.
MARKERS_GYRO = "markers-gyro"
NAVIGATION = ("odometry", "markers", MARKERS_GYRO)
#: Default cap on the number of cases a spec may expand to.
MAX_CASES = 100_000
#: Largest route file accepted, bytes.
MAX_ROUTE_BYTES = 1 << 20
_TOP_KEYS = ("routes", "all_pairs", "methods", "limits", "timing", "dt", "degrees",
             "obstacles", "track")  # fmt: skip
_TRACK_KEYS = ("init_error", "init_error_grid", "seeds", "controller", "reaching",
               "extra_time", "odometry_errors", "navigation", "markers",
               "certify")  # fmt: skip
#: The spec's ``track.certify`` value: closed-loop certification of every plan.
CERTIFY_CLOSED_LOOP = "closed-loop"

#: Result columns, in order, with their Arrow types (SI units; null where not applicable).
COLUMNS: tuple[tuple[str, str], ...] = (
    ("case_id", "string"),
    ("route", "string"),
    ("method", "string"),
    *((name, "float64") for name in LIMIT_FIELDS),
    ("controller", "string"),
    ("navigation", "string"),
    ("init_xe", "float64"),
    ("init_ye", "float64"),
    ("init_theta_e", "float64"),
    ("seed", "int64"),
    ("status", "string"),
    ("error", "string"),
    ("trip_time_s", "float64"),
    ("planning_time_s", "float64"),
    ("length_m", "float64"),
    ("worst_segment_a_w", "float64"),
    ("verified", "bool"),
    ("settle_time_s", "float64"),
    ("max_xe", "float64"),
    ("rms_xe", "float64"),
    ("max_ye", "float64"),
    ("rms_ye", "float64"),
    ("max_theta_e", "float64"),
    ("rms_theta_e", "float64"),
    ("true_error_after_settling_m", "float64"),
    ("nav_state", "string"),
    ("nav_degraded_at_s", "float64"),
    ("nav_reason", "string"),
    ("min_clearance_m", "float64"),
    ("tracked_worst_segment", "string"),
    ("tracked_worst_segment_a_w", "float64"),
    ("tracked_worst_segment_planned", "float64"),
    ("tracked_segments_over", "int64"),
    ("certified", "bool"),
    ("certification_cost", "float64"),
    ("certification_iterations", "int64"),
    ("open_loop_tracked_worst_a_w", "float64"),
    ("elapsed_s", "float64"),
    ("worker", "string"),
)
_TRACK_METRICS = ("max_xe", "rms_xe", "max_ye", "rms_ye", "max_theta_e", "rms_theta_e")


# ---------------------------------------------------------------------------------------
# The spec
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrackGrid:
    """The closed-loop part of a spec: every case is tracked once per combination.

    Attributes
    ----------
    init_errors : tuple of (float, float, float)
        Initial (xe, ye, θe) in the desired frame, m, m, rad.
    seeds : tuple of int
        Simulation seeds.
    controllers : tuple of str
        ``smtt``, ``smtt-paper`` or ``kanayama``.
    reaching : tuple of str
        ``constant``, ``proportional`` or ``power``.
    extra_time : float
        Simulated time after the reference ends, s.
    odometry_errors : str
        ``typical`` or ``ideal``.
    navigation : tuple of str
        Any of ``odometry`` (dead reckoning), ``markers`` (EKF with the magnetic markers)
        and ``markers-gyro`` (the same EKF taking the heading from a yaw-rate gyro,
        :class:`smc.gyro.YawGyro` defaults).
    markers : str or None
        Marker file (``name,x,y``; absolute) for ``markers`` navigation.
    markers_digest : str or None
        SHA-256 of the marker file.
    certify : str or None
        ``"closed-loop"``: certify every plan in closed loop for the case's chair
        (:mod:`comfort_planner.app.certification`) before it is tracked.
    """

    init_errors: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 0.0),)
    seeds: tuple[int, ...] = (0,)
    controllers: tuple[str, ...] = ("smtt",)
    reaching: tuple[str, ...] = ("proportional",)
    extra_time: float = 0.0
    odometry_errors: str = "typical"
    navigation: tuple[str, ...] = ("odometry",)
    markers: str | None = None
    markers_digest: str | None = None
    certify: str | None = None

    def __len__(self) -> int:
        return (
            len(self.init_errors)
            * len(self.seeds)
            * len(self.controllers)
            * len(self.reaching)
            * len(self.navigation)
        )

    def combinations(self) -> Iterator[dict]:
        """Each combination as plain values (what the case id hashes)."""
        for nav, ctrl, reach, err, seed in itertools.product(
            self.navigation, self.controllers, self.reaching, self.init_errors, self.seeds
        ):
            values = {
                "controller": ctrl,
                "reaching": reach,
                "init_error": list(err),
                "seed": seed,
                "extra_time": self.extra_time,
                "odometry_errors": self.odometry_errors,
            }
            if nav != "odometry":  # (keeps the ids of odometry-only specs as they were)
                values["navigation"] = nav
                values["markers_sha256"] = self.markers_digest
            if self.certify is not None:  # (likewise for uncertified specs)
                values["certify"] = self.certify
            yield values

    @staticmethod
    def options(values: dict, markers=None):
        """The :class:`smc.track.TrackOptions` of one combination (``markers``: the
        marker map, a tuple of :class:`waypoints.Marker`, for marker navigation).

        Parameters
        ----------
        values : dict
            One combination of the grid's options (name to value).
        markers : tuple of waypoints.Marker, optional
            The marker map, for marker navigation.
        """
        from smc.controller import ReachingLaw
        from smc.navigation import NavigationMode, with_navigation
        from smc.plant import OdometryErrors, PlantParameters
        from smc.track import ControllerKind, TrackOptions

        errors = (
            OdometryErrors.typical() if values["odometry_errors"] == "typical" else OdometryErrors()
        )
        options = TrackOptions(
            controller=ControllerKind(values["controller"]),
            reaching=ReachingLaw(values["reaching"]),
            init_error=tuple(values["init_error"]),
            seed=values["seed"],
            extra_time=values["extra_time"],
            # The chair plan and track simulate (comfort_planner.cli.track._plant):
            # realistic unless ideal.
            plant=(
                PlantParameters(errors=errors)
                if values["odometry_errors"] == "ideal"
                else PlantParameters.realistic(errors)
            ),
        )
        nav = values.get("navigation", "odometry")
        if nav == "odometry":
            return options
        gyro = None
        if nav == MARKERS_GYRO:
            from smc.gyro import YawGyro

            gyro = YawGyro()
        return with_navigation(options, NavigationMode.MARKERS, markers, gyro=gyro)


@functools.lru_cache(maxsize=1024)
def _tracking_model_digest(values_json: str) -> str:
    values = json.loads(values_json)
    # The marker map is hashed on its own (markers_sha256); one placeholder stands for it.
    from waypoints import Marker

    markers = (Marker("map", 0.0, 0.0),) if values.get("navigation") else None
    options = TrackGrid.options(values, markers)
    text = repr(options)
    params = getattr(options.estimator, "params", None)
    if params is not None:  # the defaults its None fields stand for, too
        text += repr(params.resolved())
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _tracking_model(values: dict) -> str:
    """SHA-256 of everything a tracking combination's names resolve to today — plant,
    drive limits, gains, estimator and its noise model, verdict thresholds (the
    ``repr`` of its :class:`smc.track.TrackOptions`) — so that a campaign resumed after
    a default changed re-runs its tracked cases instead of mixing two models."""
    return _tracking_model_digest(json.dumps(values, sort_keys=True))


@dataclass(frozen=True)
class RouteEntry:
    """One route of a campaign.

    Attributes
    ----------
    label : str
        What the ``route`` column shows: the file relative to the spec's folder (absolute
        if outside it), or ``"A->B"`` for an all-pairs route.
    text : str or None
        The CSV content (None if the file is not UTF-8: the case then reads ``path`` and
        records the problem).
    path : str or None
        The file, absolute (None for a generated route).
    """

    label: str
    text: str | None
    path: str | None = None

    @property
    def digest(self) -> str:
        """SHA-256 of the content (of the path if the content is unreadable)."""
        data = self.text if self.text is not None else f"unreadable:{self.path}"
        return hashlib.sha256(data.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Spec:
    """A validated campaign spec (see :func:`parse_spec`).

    Attributes
    ----------
    source : str
        The spec file.
    routes : tuple of RouteEntry
        The routes to plan.
    methods : tuple of str
        Timing method names.
    limits : tuple of (str, tuple of float)
        Limit field to the values swept (SI units).
    timing : TimingOptions
        CasADi grid and iteration limit.
    dt : float
        Sample period, s.
    degrees : bool
        Route headings are in degrees.
    obstacles : str or None
        Obstacle map file (WKT or GeoJSON), if any.
    obstacles_digest : str or None
        Content digest of that file (part of the case ids).
    track : TrackGrid or None
        Closed-loop tracking grid, if any.
    """

    source: str
    routes: tuple[RouteEntry, ...]
    methods: tuple[str, ...] = ("casadi",)
    limits: tuple[tuple[str, tuple[float, ...]], ...] = ()
    timing: TimingOptions = field(default_factory=TimingOptions)
    dt: float = 0.01
    degrees: bool = False
    obstacles: str | None = None
    obstacles_digest: str | None = None
    track: TrackGrid | None = None

    def __len__(self) -> int:
        n = len(self.routes) * len(self.methods) * (len(self.track) if self.track else 1)
        for _, values in self.limits:
            n *= len(values)
        return n

    def cases(self) -> Iterator[CampaignCase]:
        """Every case, in a fixed order: routes × methods × limits × tracking."""
        names = [name for name, _ in self.limits]
        grids = [values for _, values in self.limits]
        tracks = list(self.track.combinations()) if self.track else [None]
        index = 0
        for route in self.routes:
            for method in self.methods:
                for combo in itertools.product(*grids):
                    chosen = dict(zip(names, combo, strict=True))
                    limits = Limits(**chosen)
                    for track in tracks:
                        yield CampaignCase(index, route, method, limits, self, track)
                        index += 1


@dataclass(frozen=True)
class CampaignCase:
    """One case of a campaign (route, method, limits, tracking combination).

    Attributes
    ----------
    index : int
        Position in the campaign.
    route : RouteEntry
        The route.
    method : str
        Timing method name.
    limits : Limits
        The limits of this case.
    spec : Spec
        The campaign it belongs to.
    track : dict or None
        The tracking combination, if tracked.
    """

    index: int
    route: RouteEntry
    method: str
    limits: Limits
    spec: Spec = field(repr=False)
    track: dict | None = None

    def canonical(self) -> dict:
        """The content the case id hashes (everything its result depends on)."""
        s = self.spec
        return {
            "route": self.route.label,
            "route_sha256": self.route.digest,
            "method": self.method,
            "limits": {name: getattr(self.limits, name) for name in LIMIT_FIELDS},
            "timing": (
                {"ds": s.timing.ds, "max_iter": s.timing.max_iter}
                if self.method == "casadi"
                else None
            ),
            "dt": s.dt,
            "degrees": s.degrees,
            "obstacles_sha256": s.obstacles_digest,
            "track": self.track,
        } | ({"tracking_model": _tracking_model(self.track)} if self.track else {})

    @property
    def case_id(self) -> str:
        """16 hex digits of the SHA-256 of :meth:`canonical` (stable across reruns)."""
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]

    def params(self) -> _Params:
        """What a worker needs besides the (scattered) route and obstacles."""
        s = self.spec
        return _Params(
            case_id=self.case_id,
            route=self.route.label,
            method=self.method,
            limits=self.limits,
            timing=s.timing,
            dt=s.dt,
            degrees=s.degrees,
            track=self.track,
        )

    def pipeline_case(self, obstacles=None) -> Case:
        """The :class:`~comfort_planner.app.pipeline.Case` this campaign case runs (reads the
        obstacle and marker files if the spec names them and ``obstacles`` is None).

        Parameters
        ----------
        obstacles : comfort_planner.verification.obstacles.Obstacles, optional
            An already loaded obstacle map.
        """
        s = self.spec
        if obstacles is None and s.obstacles is not None:
            from comfort_planner.verification.obstacles import load_obstacles

            obstacles = load_obstacles(s.obstacles)
        return self.params().case(_route_arg(self.route), obstacles, _markers(s))


@dataclass(frozen=True)
class _Params:
    case_id: str
    route: str
    method: str
    limits: Limits
    timing: TimingOptions
    dt: float
    degrees: bool
    track: dict | None

    def case(self, route, obstacles, markers=None) -> Case:
        return Case(
            route=route,
            method=self.method,
            limits=self.limits,
            timing=self.timing,
            obstacles=obstacles,
            track=None if self.track is None else TrackGrid.options(self.track, markers),
            dt=self.dt,
            degrees=self.degrees,
            certify=_certification(self.track),
        )


def _certification(track: dict | None):
    """The :class:`~comfort_planner.app.certification.ClosedLoopCertification` a tracking
    combination asks for, or None."""
    if track is None or track.get("certify") != CERTIFY_CLOSED_LOOP:
        return None
    from comfort_planner.app.certification import ClosedLoopCertification

    return ClosedLoopCertification()


def _markers(spec: Spec):
    """The spec's marker map (tuple of Marker), or None."""
    if spec.track is None or spec.track.markers is None:
        return None
    from waypoints import load_markers

    return load_markers(spec.track.markers)


def _route_arg(route: RouteEntry):
    return route.path if route.text is None else RouteText(route.text, route.label)


def load_spec(path: str | os.PathLike, max_cases: int = MAX_CASES) -> Spec:
    """Read and validate a campaign spec file (see :func:`parse_spec`).

    Parameters
    ----------
    path : str or os.PathLike
        The spec file (TOML).
    max_cases : int
        Refuse specs that expand to more cases.

    Raises
    ------
    SpecError
        If the file cannot be read or the spec is invalid.
    """
    from comfort_planner.io.inputs import read_input_text

    try:  # a regular file of bounded size only: never blocks on a FIFO or a device
        text = read_input_text(path, what="campaign spec")
    except InputError as exc:
        raise SpecError(str(exc)) from None
    return parse_spec(text, Path(path), max_cases=max_cases)


def parse_spec(text: str, path: Path, max_cases: int = MAX_CASES) -> Spec:
    """Validate a spec's TOML text; ``path`` is the spec file (relative paths start there).

    Keys: ``routes`` (files or globs) or ``[all_pairs]`` (``map``, optional ``places``);
    ``methods``; ``[limits]`` (any of :data:`LIMIT_FIELDS`, a number or a list);
    ``[timing]`` (``ds``, ``max_iter``); ``dt``; ``degrees``; ``obstacles`` (a WKT or
    GeoJSON file); ``[track]`` (``init_error`` — a triple or a list of them — or
    ``init_error_grid = {xe = [...], ye = [...], theta_e = [...]}``, ``seeds``,
    ``controller``, ``reaching``, ``extra_time``, ``odometry_errors``, ``navigation`` —
    any of ``odometry``, ``markers`` and ``markers-gyro`` — and ``markers``, the marker
    file).

    Parameters
    ----------
    text : str
        The spec's TOML text.
    path : pathlib.Path
        The spec file (relative paths start there).
    max_cases : int
        Refuse specs that expand to more cases.

    Raises
    ------
    SpecError
        On any unknown key, wrong type, value out of range, missing file, glob matching
        nothing, unreadable map or obstacle file, or more than ``max_cases`` cases.
    """
    source = str(path)
    base = path.parent

    def fail(problem: str):
        raise SpecError(f"{source}: {problem}")

    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        fail(f"not TOML: {' '.join(str(exc).split())}")
    _no_unknown(doc, _TOP_KEYS, "", fail)
    if ("routes" in doc) == ("all_pairs" in doc):
        fail("give either routes = [...] or [all_pairs] map = ..., not both or neither")
    routes = (
        _routes(doc["routes"], base, fail)
        if "routes" in doc
        else _all_pairs(doc["all_pairs"], base, fail)
    )
    methods = _strings(doc.get("methods", ["casadi"]), "methods", fail)
    from comfort_planner.timing.registry import method_names

    for m in methods:
        if m not in method_names():
            fail(f"methods: unknown method {m!r} (known: {', '.join(method_names())})")
    limits = _limits(doc.get("limits", {}), fail)
    timing_doc = doc.get("timing", {})
    if not isinstance(timing_doc, dict):
        fail("[timing] must be a table (ds, max_iter)")
    _no_unknown(timing_doc, ("ds", "max_iter"), "timing.", fail)
    try:
        timing = TimingOptions(**timing_doc)
    except (TypeError, ValueError) as exc:
        fail(f"timing: {exc}")
    dt = doc.get("dt", 0.01)
    if not (_is_number(dt) and 1e-4 <= dt <= 1.0):
        fail(f"dt must be a number between 1e-4 and 1 s, got {dt!r}")
    degrees = doc.get("degrees", False)
    if not isinstance(degrees, bool):
        fail(f"degrees must be true or false, got {degrees!r}")
    obstacles, obstacles_digest = None, None
    if "obstacles" in doc:
        if not isinstance(doc["obstacles"], str):
            fail("obstacles must be a file name")
        obstacles = str(_resolve(base, doc["obstacles"]))
        from comfort_planner.verification.obstacles import load_obstacles

        try:
            load_obstacles(obstacles)
        except ObstacleFileError as exc:
            fail(f"obstacles: {exc}")
        obstacles_digest = hashlib.sha256(Path(obstacles).read_bytes()).hexdigest()
    track = _track(doc["track"], base, fail) if "track" in doc else None
    spec = Spec(
        source=source,
        routes=routes,
        methods=methods,
        limits=limits,
        timing=timing,
        dt=float(dt),
        degrees=degrees,
        obstacles=obstacles,
        obstacles_digest=obstacles_digest,
        track=track,
    )
    if len(spec) > max_cases:
        fail(f"the spec expands to {len(spec)} cases, more than the limit of {max_cases}")
    return spec


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _no_unknown(doc: dict, allowed, prefix: str, fail) -> None:
    for key in doc:
        if key not in allowed:
            fail(f"unknown key {prefix}{key!r} (expected one of {', '.join(allowed)})")


def _strings(value, what: str, fail) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not (isinstance(value, list) and value and all(isinstance(v, str) for v in value)):
        fail(f"{what} must be a string or a non-empty list of strings, got {value!r}")
    if len(set(value)) != len(value):
        fail(f"{what} lists a value twice")
    return tuple(value)


def _numbers(value, what: str, fail) -> tuple[float, ...]:
    if _is_number(value):
        value = [value]
    if not (isinstance(value, list) and value and all(_is_number(v) for v in value)):
        fail(f"{what} must be a number or a non-empty list of numbers, got {value!r}")
    if len(set(value)) != len(value):
        fail(f"{what} lists a value twice")
    return tuple(float(v) for v in value)


def _resolve(base: Path, name: str) -> Path:
    p = Path(name).expanduser()
    return (p if p.is_absolute() else base / p).resolve()


def _label(base: Path, p: Path) -> str:
    try:
        return p.relative_to(base.resolve()).as_posix()
    except ValueError:
        return str(p)


def _routes(value, base: Path, fail) -> tuple[RouteEntry, ...]:
    patterns = _strings(value, "routes", fail)
    files: list[Path] = []
    for pat in patterns:
        if glob.has_magic(pat):
            full = pat if Path(pat).is_absolute() else str(base / pat)
            found = sorted(Path(f).resolve() for f in glob.glob(full, recursive=True))
            found = [f for f in found if f.is_file()]
            if not found:
                fail(f"routes: {pat!r} matches no file")
        else:
            f = _resolve(base, pat)
            if not f.is_file():
                fail(f"routes: no such file {pat!r}")
            found = [f]
        files.extend(f for f in found if f not in files)
    entries = []
    for f in files:
        from comfort_planner.io.inputs import read_input_text

        try:  # regular files of bounded size only (a FIFO or device never blocks here)
            text = read_input_text(f, MAX_ROUTE_BYTES, "route file")
        except InputError as exc:
            if "UTF-8" not in str(exc):
                fail(f"routes: {exc}")
            text = None  # not UTF-8: the case records why (the pipeline reads the file)
        entries.append(RouteEntry(_label(base, f), text, str(f)))
    return tuple(entries)


def _all_pairs(value, base: Path, fail) -> tuple[RouteEntry, ...]:
    from comfort_planner.app.sitemap import load_map

    if not isinstance(value, dict):
        fail("[all_pairs] must be a table with map = FILE")
    _no_unknown(value, ("map", "places"), "all_pairs.", fail)
    if not isinstance(value.get("map"), str):
        fail("all_pairs.map must name the map file")
    try:
        site = load_map(_resolve(base, value["map"]))
        if "places" in value:
            places = _strings(value["places"], "all_pairs.places", fail)
            for p in places:
                if p not in site._index():
                    fail(f"all_pairs.places: {p!r} is not a node of the map")
            if len(places) < 2:
                fail("all_pairs.places must name at least two places")
            site = type(site)(site.nodes, site.edges, places, site.source)
        if len(site.places) * (len(site.places) - 1) > MAX_CASES:
            fail(f"{len(site.places)} places make more than {MAX_CASES} routes")
        texts = site.routes()
    except MapError as exc:
        fail(f"all_pairs: {exc}")
    return tuple(RouteEntry(f"{a}->{b}", text) for (a, b), text in texts.items())


def _limits(value, fail) -> tuple[tuple[str, tuple[float, ...]], ...]:
    if not isinstance(value, dict):
        fail(f"[limits] must be a table of {', '.join(LIMIT_FIELDS)}")
    _no_unknown(value, LIMIT_FIELDS, "limits.", fail)
    out = []
    for name in LIMIT_FIELDS:
        if name in value:
            values = _numbers(value[name], f"limits.{name}", fail)
            for v in values:
                try:
                    Limits(**{name: v})
                except ValueError as exc:
                    fail(f"limits: {exc}")
            out.append((name, values))
    return tuple(out)


def _track(value, base: Path, fail) -> TrackGrid:
    from smc.controller import ReachingLaw
    from smc.track import ControllerKind

    if not isinstance(value, dict):
        fail("[track] must be a table")
    _no_unknown(value, _TRACK_KEYS, "track.", fail)
    if "init_error" in value and "init_error_grid" in value:
        fail("track: give init_error or init_error_grid, not both")
    errors: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 0.0),)
    if "init_error" in value:
        raw = value["init_error"]
        if isinstance(raw, list) and len(raw) == 3 and all(_is_number(v) for v in raw):
            raw = [raw]
        ok = isinstance(raw, list) and raw and all(
            isinstance(e, list) and len(e) == 3 and all(_is_number(v) for v in e) for e in raw
        )  # fmt: skip
        if not ok:
            fail(f"track.init_error must be [xe, ye, theta_e] or a list of them, got {raw!r}")
        errors = tuple(tuple(float(v) for v in e) for e in raw)
    elif "init_error_grid" in value:
        grid = value["init_error_grid"]
        if not isinstance(grid, dict):
            fail("track.init_error_grid must be a table {xe = [...], ye = [...], theta_e = [...]}")
        _no_unknown(grid, ("xe", "ye", "theta_e"), "track.init_error_grid.", fail)
        axes = [_numbers(grid.get(k, 0.0), f"track.init_error_grid.{k}", fail)
                for k in ("xe", "ye", "theta_e")]  # fmt: skip
        n_errors = math.prod(len(a) for a in axes)  # sized before the grid is built
        if n_errors > MAX_CASES:
            fail(
                f"track.init_error_grid has {n_errors} initial errors, more than the "
                f"maximum {MAX_CASES} cases of a campaign"
            )
        errors = tuple(itertools.product(*axes))
    if len(set(errors)) != len(errors):
        fail("track.init_error lists an error twice")
    seeds = value.get("seeds", 0)
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        seeds = [seeds]
    if not (
        isinstance(seeds, list)
        and seeds
        and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)
    ):
        fail(f"track.seeds must be non-negative integers, got {seeds!r}")
    if len(set(seeds)) != len(seeds):
        fail("track.seeds lists a seed twice")
    controllers = _strings(value.get("controller", "smtt"), "track.controller", fail)
    for c in controllers:
        if c not in {k.value for k in ControllerKind}:
            fail(f"track.controller: unknown controller {c!r}")
    reaching = _strings(value.get("reaching", "proportional"), "track.reaching", fail)
    for r in reaching:
        if r not in {k.value for k in ReachingLaw}:
            fail(f"track.reaching: unknown reaching law {r!r}")
    extra = value.get("extra_time", 0.0)
    if not (_is_number(extra) and 0.0 <= extra <= 600.0):
        fail(f"track.extra_time must be a number of seconds in [0, 600], got {extra!r}")
    odo = value.get("odometry_errors", "typical")
    if odo not in ("typical", "ideal"):
        fail(f"track.odometry_errors must be 'typical' or 'ideal', got {odo!r}")
    navigation = _strings(value.get("navigation", "odometry"), "track.navigation", fail)
    for n in navigation:
        if n not in NAVIGATION:
            fail(f"track.navigation must be one of {', '.join(NAVIGATION)}, got {n!r}")
    markers, digest = None, None
    with_markers = [n for n in navigation if n != "odometry"]
    if with_markers:
        if not isinstance(value.get("markers"), str):
            fail(
                f"track.navigation {with_markers[0]!r} needs track.markers = FILE "
                "(name,x,y in metres)"
            )
        from waypoints import WaypointError, load_markers

        markers = str(_resolve(base, value["markers"]))
        try:
            if not load_markers(markers):
                fail(f"track.markers: {markers} holds no marker")
        except WaypointError as exc:
            fail(f"track.markers: {exc}")
        digest = hashlib.sha256(Path(markers).read_bytes()).hexdigest()
    elif "markers" in value:
        fail('track.markers needs navigation = "markers" (or "markers-gyro")')
    certify = value.get("certify")
    if certify is not None and certify != CERTIFY_CLOSED_LOOP:
        fail(f'track.certify must be "{CERTIFY_CLOSED_LOOP}", got {certify!r}')
    return TrackGrid(
        errors, tuple(seeds), controllers, reaching, float(extra), odo, navigation, markers,
        digest, certify,
    )  # fmt: skip


# ---------------------------------------------------------------------------------------
# One case on a worker
# ---------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------
# Committing results
# ---------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------------------
