"""auvtrack: robust geometric trajectory tracking of AUVs on SE(3).

Implements Sanyal & Chyba, "Robust Feedback Tracking of Autonomous Underwater Vehicles
with Disturbance Rejection" (ACC 2009) with the corrections of the project's errata.
Frames: NED world, FRD body; SI units inside, degrees only at the edges.
"""

__version__ = "0.1.0"

from .errors import (  # noqa: E402
    AuvtrackError,
    ConfigError,
    DimensionError,
    GainError,
    ParameterError,
    ResultFileError,
    SimulationError,
    StabilityError,
)

# The rest is imported on first use (PEP 562): ``import auvtrack.cli`` stays light, so the
# command line installs its signal handlers before numpy and numba load (a Ctrl-C in the
# first 0.4 s had printed an import traceback).
from ._lazy import lazy_names  # noqa: E402

_LAZY = {
    "VehicleParams": "models", "load_vehicle": "models", "bundled_vehicles": "models", "plant_rhs": "models",
    "GeometricController": "control", "GeometricGains": "control", "LinearShaping": "control",
    "LogShaping": "control",
    "SimulationResult": "sim", "TrackingSummary": "sim", "VehicleState": "sim", "simulate": "sim",
}


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())

__all__ = [
    "__version__",
    "AuvtrackError",
    "ConfigError",
    "DimensionError",
    "GainError",
    "ParameterError",
    "ResultFileError",
    "SimulationError",
    "StabilityError",
    "VehicleParams",
    "load_vehicle",
    "bundled_vehicles",
    "plant_rhs",
    "GeometricController",
    "GeometricGains",
    "LinearShaping",
    "LogShaping",
    "SimulationResult",
    "TrackingSummary",
    "VehicleState",
    "simulate",
]
