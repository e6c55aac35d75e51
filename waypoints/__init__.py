"""Waypoint routes: loading, validation and the bundled routes."""

from .route import (
    MIN_WAYPOINT_SPACING_M,
    Marker,
    Route,
    Waypoint,
    WaypointError,
    bundled,
    format_route,
    load_markers,
    load_route,
    markers_path_for,
    parse_markers,
    parse_route,
)

__all__ = [
    "MIN_WAYPOINT_SPACING_M",
    "Marker",
    "Route",
    "Waypoint",
    "WaypointError",
    "bundled",
    "format_route",
    "load_markers",
    "load_route",
    "markers_path_for",
    "parse_markers",
    "parse_route",
]
