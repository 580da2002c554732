"""The result schema, defined once.

Every recorded quantity of a run is one row of :data:`RESULT_VARIABLES`: its unit, frame,
meaning and per-sample shape (named dimensions). The recorder allocates its buffers from
this table, :class:`~auvtrack.sim.SimulationResult` exposes its arrays by these names, and
the netCDF writer (:mod:`auvtrack.io.netcdf`) makes one variable of each, with these
attributes. :data:`RUN_VARIABLES` are per-run arrays (not over time), such as thruster
limits. Neither ``sim`` nor ``io`` owns the table, so they do not import each other.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["Variable", "RESULT_VARIABLES", "RUN_VARIABLES", "DIM_SIZES", "MAX_SAMPLES", "MAX_THRUSTERS",
           "sample_shape"]


class Variable(NamedTuple):
    """One recorded variable: ``dims`` are the per-sample dimensions (after ``time``)."""

    unit: str
    frame: str
    description: str
    dims: tuple[str, ...] = ()
    derived: bool = False  # computed from other variables when the result is built, not recorded


V3, M33, TH = ("axis",), ("row", "col"), ("thruster",)

#: fixed sizes of the named dimensions (``thruster`` is the vehicle's thruster count)
DIM_SIZES = {"axis": 3, "row": 3, "col": 3}

#: most time samples one run records, and so one results file holds (``simulate`` refuses a
#: run that would record more; a reader refuses a file that declares more)
MAX_SAMPLES = 5_000_000

#: most thrusters a results file declares (vehicles have a few to a dozen; a 143 kB file declaring
#: 4 million had been read to 1.2 GB before it was refused)
MAX_THRUSTERS = 1000

RESULT_VARIABLES: dict[str, Variable] = {
    "p_n": Variable("m", "NED", "vehicle position (paper: b)", V3),
    "R_nb": Variable("1", "body FRD -> NED", "vehicle attitude (paper: R)", M33),
    "nu_b": Variable("m s-1", "body FRD", "linear velocity (paper: nu)", V3),
    "omega_b": Variable("rad s-1", "body FRD", "angular velocity (paper: Omega)", V3),
    "ref_p_n": Variable("m", "NED", "reference position (paper: b_r)", V3),
    "ref_R_nr": Variable("1", "reference -> NED", "reference attitude (paper: R_r)", M33),
    "ref_nu_r0": Variable("m s-1", "reference", "reference linear velocity (paper: nu_r^0)", V3),
    "ref_omega_r": Variable("rad s-1", "reference", "reference angular velocity (paper: Omega_r)", V3),
    "x": Variable("m", "reference", "position error R_r^T (b - b_r), eq. (4)", V3),
    "Q": Variable("1", "body -> reference", "attitude error R_r^T R, eq. (4)", M33),
    "v": Variable("m s-1", "body FRD", "velocity error, eq. (4)", V3),
    "w": Variable("rad s-1", "body FRD", "angular velocity error, eq. (4)", V3),
    "force_demand_b": Variable("N", "body FRD", "control force demanded by the controller (phi_c, eq. 8)", V3),
    "torque_demand_b": Variable("N m", "body FRD", "control torque demanded by the controller (tau_c, eq. 9)", V3),
    "force_b": Variable("N", "body FRD", "control force applied by the actuators", V3),
    "torque_b": Variable("N m", "body FRD", "control torque applied by the actuators", V3),
    "thrust": Variable("N", "", "thrust of each thruster (signed along its direction)", TH),
    "saturated": Variable("1", "", "1 where the demanded wrench was outside the thrusters' reach, else 0"),
    "V": Variable("J", "", "Lyapunov function, eq. (12) (NaN for controllers without one)"),
    "V_dot": Variable("W", "", "dV/dt by the chain rule along the plant"),
    "dissipation": Variable("W", "", "v'L_nu v + w'L_Om w (predicted V' is its negative)"),
    "dissipated": Variable("J", "", "integral of the dissipation from t = 0"),
    "attitude_error": Variable("rad", "", "rotation angle of Q", derived=True),
    "phi_u": Variable("N", "body FRD", "uncertain force phi_u of eq. (2), lumped: what the controller's model and "
                      "the applied control do not explain", V3),
    "tau_u": Variable("N m", "body FRD", "uncertain moment tau_u of eq. (2), lumped", V3),
    "phi_comp": Variable("N", "body FRD", "compensation phi_u^c, eq. (25)/(27)", V3),
    "tau_comp": Variable("N m", "body FRD", "compensation tau_u^c, eq. (26)/(28)", V3),
    "V_bar": Variable("J", "", "augmented function V_bar of eq. (33) as corrected (= V without compensation)"),
    "disturbance_bound_ratio": Variable("1", "", "wrench disturbance size / declared bound (> 1: bound violated)"),
    "current_bound_ratio": Variable("1", "", "current size / declared bound (> 1: bound violated)"),
}

RUN_VARIABLES: dict[str, Variable] = {
    "thrust_max": Variable("N", "", "largest thrust of each thruster (along its direction)", TH),
    "thrust_min": Variable("N", "", "smallest thrust of each thruster (negative: reverse)", TH),
}


def sample_shape(var: Variable, n_thrusters: int) -> tuple[int, ...]:
    """The per-sample array shape of ``var`` for a vehicle with ``n_thrusters``."""
    return tuple(n_thrusters if d == "thruster" else DIM_SIZES[d] for d in var.dims)
