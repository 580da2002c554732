"""Actuators: what turns a demanded body wrench into the wrench the vehicle feels.

:class:`IdealActuation` applies the demand as is (the paper's assumption).
:class:`ThrusterActuators` allocates it to the thrusters of a :class:`ThrusterLayout`
within their limits (:class:`SaturatingAllocator` or :class:`PseudoInverseAllocator`),
with an optional first-order thrust lag (docs/actuators.md).
"""

from .allocation import PseudoInverseAllocator, SaturatingAllocator, weighted_error
from .ideal import IdealActuation
from .layout import WRENCH_AXES, ThrusterLayout
from .thrusters import ThrusterActuators

__all__ = ["IdealActuation", "ThrusterLayout", "WRENCH_AXES", "ThrusterActuators", "PseudoInverseAllocator",
           "SaturatingAllocator", "weighted_error", "thrusters_from_vehicle"]


def thrusters_from_vehicle(vehicle, allocation: str = "saturating", force_weight: float = 1.0,
                           torque_weight: float = 1.0, dynamics: bool = True) -> ThrusterActuators:
    """The :class:`ThrusterActuators` of a vehicle's ``[[thrusters]]`` layout.

    ``force_weight``/``torque_weight`` weight the force and torque errors of the
    saturating allocation (``torque_weight > force_weight`` keeps attitude first);
    ``dynamics = False`` ignores the thrusters' time constants (instantaneous thrust).
    """
    import dataclasses

    from ..errors import ConfigError, describe
    from ..models.params import VehicleParams
    from ..validation import as_bool, as_float

    if not isinstance(vehicle, VehicleParams):
        raise ConfigError(f"thrusters_from_vehicle: vehicle: expected a VehicleParams (auvtrack.load_vehicle), "
                          f"got {describe(vehicle)}")

    if not isinstance(allocation, str) or allocation not in ("saturating", "pseudo_inverse"):
        raise ConfigError(f"thrusters_from_vehicle: allocation: expected 'saturating' or 'pseudo_inverse', "
                          f"got {describe(allocation)}")
    force_weight = as_float("thrusters_from_vehicle: force_weight", force_weight, positive=True)
    torque_weight = as_float("thrusters_from_vehicle: torque_weight", torque_weight, positive=True)
    dynamics = as_bool("thrusters_from_vehicle: dynamics", dynamics)
    layout = ThrusterLayout.from_vehicle(vehicle)
    if not dynamics and layout.time_constants is not None:
        layout = dataclasses.replace(layout, time_constants=None)
    weights = None if allocation == "pseudo_inverse" else [force_weight] * 3 + [torque_weight] * 3
    return ThrusterActuators(layout, allocation=allocation, weights=weights)
