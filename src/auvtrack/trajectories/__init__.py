"""Reference trajectories on SE(3) (the paper's eq. (3)), one module per family.

Every trajectory is an immutable :class:`Trajectory` whose :meth:`~Trajectory.sample`
returns the pose, the body twist and the twist's exact time derivative.

=====================  ===================  =============================================
class / factory        ``kind``             what
=====================  ===================  =============================================
StationKeeping         station_keeping      constant pose
ConstantTwist          constant_twist       line, circle, helix (closed-form exp_se3)
CurveTrajectory        curve                Helix / FigureEight path + ZYX Euler attitude
AttitudeFlip           flip                 rest-to-rest rotation about a body axis
ThrustSchedule         thrust_schedule      nominal model under piecewise-constant thrust
CsvTrajectory          csv                  C^2 splines (or C^1 shape-preserving) through poses
WaypointMission        waypoints            polygon with blended corners, timed within limits
survey()               waypoints            lawnmower over a rectangle (a WaypointMission)
=====================  ===================  =============================================
"""

from .base import ReferenceSample, Trajectory, sample_many
from .constant_twist import ConstantTwist
from .csv_track import CSV_COLUMNS, CsvTrajectory
from .curves import (
    MAX_PITCH,
    CurveTrajectory,
    FigureEight,
    Helix,
    PositionCurve,
    Sinusoid,
    figure_eight,
    helix_with_attitude,
)
from .flip import AttitudeFlip, septic_profile
from .station import StationKeeping
from .survey import lawnmower_waypoints, survey
from .thrust import ThrustSchedule
from .waypoints import FeasibilityReport, FeasibilityWarning, SegmentDemand, WaypointMission, attitudes_from_headings

__all__ = [
    "ReferenceSample",
    "Trajectory",
    "sample_many",
    "StationKeeping",
    "ConstantTwist",
    "PositionCurve",
    "Helix",
    "FigureEight",
    "Sinusoid",
    "CurveTrajectory",
    "figure_eight",
    "helix_with_attitude",
    "MAX_PITCH",
    "AttitudeFlip",
    "septic_profile",
    "ThrustSchedule",
    "CsvTrajectory",
    "CSV_COLUMNS",
    "WaypointMission",
    "FeasibilityReport",
    "FeasibilityWarning",
    "SegmentDemand",
    "attitudes_from_headings",
    "lawnmower_waypoints",
    "survey",
]
