"""Lawnmower (boustrophedon) survey of a rectangle at a constant depth.

The rectangle has one corner at ``origin`` (north, east), its long side of ``length``
along the survey direction ``orientation`` (yaw from north, rad) and ``width`` across it
(to starboard of the survey direction, i.e. rotated +90 deg, for ``side = 1``). Lines run
alternately along and against the survey direction, ``line_spacing`` apart; the number of
lines is ``floor(width / line_spacing + 1e-9) + 1`` (the last line at most ``width`` from
the first). Waypoints are the line ends; the corners are blended by
:class:`~auvtrack.trajectories.waypoints.WaypointMission` (two 90-degree turns per
line change, each needing ``line_spacing / 2`` of straight at most).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError, describe
from ..validation import as_float, as_vector
from .base import MAX_COORDINATE, check_limit
from .waypoints import MAX_WAYPOINTS, MIN_LEG, WaypointMission
from ..conventions import NOT_NUMBERS

__all__ = ["lawnmower_waypoints", "survey"]


def lawnmower_waypoints(origin: ArrayLike, length: float, width: float, line_spacing: float, depth: float,
                        orientation: float = 0.0, side: int = 1) -> NDArray[np.float64]:
    """Line-end waypoints of a lawnmower pattern.

    Parameters
    ----------
    origin : array_like, shape (2,)
        First corner (north, east) [m], where the first line starts.
    length : float
        Line length [m] (> 0).
    width : float
        Extent across the lines [m] (>= line_spacing).
    line_spacing : float
        Distance between lines [m] (> 0).
    depth : float
        z of every waypoint [m], NED (positive down).
    orientation : float
        Direction of the first line, yaw from north [rad].
    side : {1, -1}
        1: successive lines to starboard of the first (+90 deg), -1: to port.

    Returns
    -------
    ndarray, shape (2 m, 3)
        NED waypoints [m], m = number of lines.

    Examples
    --------
    >>> lawnmower_waypoints([0, 0], 10, 4, 2, 3)[:, :2].tolist()
    [[0.0, 0.0], [10.0, 0.0], [10.0, 2.0], [0.0, 2.0], [0.0, 4.0], [10.0, 4.0]]
    """
    o = as_vector("origin", origin, 2)
    length = as_float("length", length, positive=True)
    spacing = as_float("line_spacing", line_spacing, positive=True)
    width = as_float("width", width, positive=True)
    if width < spacing * (1 - 1e-12):
        raise ConfigError(f"width: expected at least line_spacing = {spacing:g} m (two lines), got {width:g} m")
    depth = as_float("depth", depth)
    psi = as_float("orientation", orientation)
    check_limit("orientation", psi, MAX_COORDINATE, "rad")  # an angle, as a Sinusoid's offset
    if isinstance(side, NOT_NUMBERS) or not isinstance(side, (int, np.integer)) or side not in (1, -1):
        raise ConfigError(f"side: expected 1 (starboard) or -1 (port), got {describe(side)}")
    along = np.array([math.cos(psi), math.sin(psi)])
    across = side * np.array([-math.sin(psi), math.cos(psi)])  # along rotated by +90 deg (NED: to starboard)
    for name, value in (("length", length), ("width", width), ("origin", float(np.abs(o).max())),
                        ("depth", abs(depth))):
        if value > MAX_COORDINATE:
            raise ConfigError(f"{name}: expected at most {MAX_COORDINATE:g} m, got {value:.3g} m")
    for name, value in (("length", length), ("line_spacing", spacing)):
        if value < MIN_LEG:  # a leg of the mission (5e-324 m had been "waypoint 1 repeats waypoint 0")
            raise ConfigError(f"{name}: expected at least {MIN_LEG:g} m (a mission's shortest leg), got {describe(value)} m")
    ratio = width / spacing  # inf for a subnormal spacing: compare before converting to int
    if not math.isfinite(ratio) or 2 * (ratio + 1) > MAX_WAYPOINTS + 2:
        raise ConfigError(f"line_spacing: {spacing:g} m gives more than {MAX_WAYPOINTS // 2} lines over "
                          f"width = {width:g} m; expected a larger line_spacing")
    lines = int(math.floor(ratio + 1e-9)) + 1
    if 2 * lines > MAX_WAYPOINTS:
        raise ConfigError(f"line_spacing: {spacing:g} m gives {lines} lines over width = {width:g} m, more than "
                          f"{MAX_WAYPOINTS // 2}; expected a larger line_spacing")
    pts = []
    for k in range(lines):
        a = o + k * spacing * across
        b = a + length * along
        pts.extend([a, b] if k % 2 == 0 else [b, a])
    return np.array([[p[0], p[1], depth] for p in pts])


def survey(origin: ArrayLike, length: float, width: float, line_spacing: float, depth: float, *,
           max_speed: float, max_acceleration: float, tolerance: float, orientation: float = 0.0, side: int = 1,
           turn_radius: float | None = None, **mission) -> WaypointMission:
    """A lawnmower survey mission (:func:`lawnmower_waypoints` + :class:`WaypointMission`).

    Parameters are those of :func:`lawnmower_waypoints` and :class:`WaypointMission`
    (``max_speed`` [m/s], ``max_acceleration`` [m/s^2], ``tolerance`` [m],
    ``turn_radius`` [m], and any other keyword such as ``heading``, ``max_yaw_rate``).

    Examples
    --------
    >>> m = survey([0, 0], 20, 8, 4, 3, max_speed=0.4, max_acceleration=0.05, tolerance=0.5,
    ...            turn_radius=1.0)
    >>> m.waypoints.shape, float(m.corner_deviation.max()) <= 0.5
    ((6, 3), True)
    """
    W = lawnmower_waypoints(origin, length, width, line_spacing, depth, orientation, side)
    return WaypointMission(W, max_speed=max_speed, max_acceleration=max_acceleration, tolerance=tolerance,
                           turn_radius=turn_radius, **mission)
