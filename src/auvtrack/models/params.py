"""Vehicle parameters as validated, immutable data with units and sources.

A vehicle file (TOML) holds one ``[vehicle]`` table (key, name, description,
``approximate``), a ``[sources]`` table of citations, a ``[parameters]`` table whose
entries are ``{value, unit, source, status}`` and optional ``[[thrusters]]``. ``status``
is ``"measured"``, ``"estimate"`` or ``"derived"``; ``source`` names a key of
``[sources]``. Added mass and damping may be given either as vectors of positive
magnitudes (``added_mass``, ``linear_damping_force``, ...) or by their Fossen/SNAME
hydrodynamic derivatives (``X_udot``, ``X_u``, ``"X_u|u|"`` or ``X_uu``, ...), which are
non-positive by the SNAME sign convention (a positive value is rejected, not flipped).
Buoyancy is given as a displaced ``volume`` or as ``net_buoyancy = B - W``.

Validation (docs/vehicles.md): the file's structure and TOML types are checked by the
pydantic models of :mod:`auvtrack.models.vehicle_file`; names, units, shapes, signs and
sources by :func:`vehicle_from_dict`; the physical invariants by :class:`VehicleParams`
and :class:`Thruster`, which name their own fields (``VehicleParams.mass``); the loader
reports every error under the file's key (``parameters.mass``, ``thrusters[2].direction``).

The model is the paper's: origin at C_G, no coupling between translational and
rotational added mass, diagonal drag ``D(nu) = -diag(d_lin + d_quad |nu_i|)`` (errata,
eq. (2)).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from ..conventions import G_STANDARD
from ..errors import ArgumentTypeError, ConfigError, DimensionError, InputFileError, ParameterError, apart, describe
from ..validation import as_bool, as_float, as_text, as_vector, is_iterable, readonly, spd_matrix
from .frozen_mapping import FrozenMapping

__all__ = ["Provenance", "Thruster", "VehicleParams", "load_vehicle", "bundled_vehicles"]

_STATUSES = ("measured", "estimate", "derived")  # = vehicle_file.STATUSES


@dataclass(frozen=True)
class Provenance:
    """Where one parameter value comes from."""

    unit: str
    source: str
    status: str
    note: str = ""

    def __post_init__(self) -> None:
        for name in ("unit", "source", "note"):
            as_text(f"Provenance.{name}", getattr(self, name), nonempty=False)
        if not isinstance(self.status, str) or self.status not in _STATUSES:
            raise ConfigError(f"Provenance.status: expected one of {_STATUSES}, got {describe(self.status)}")


#: a thruster's largest thrust [N] and time constant [s]
MAX_THRUST = 1e6
MAX_TIME_CONSTANT = 10.0


@dataclass(frozen=True)
class Thruster:
    """One thruster: position of its centre and unit thrust direction in the body frame.

    Attributes
    ----------
    name : str
    position_b : (3,) tuple
        Thruster centre relative to C_G, body FRD [m].
    direction_b : (3,) tuple
        Unit vector of the thrust of a positive command, body FRD.
    max_forward, max_reverse : float
        Largest thrust along ``+direction_b`` and magnitude of the largest thrust along
        ``-direction_b`` [N]; the allowed thrust is ``[-max_reverse, max_forward]``.
    time_constant_s : float or None
        Time constant of a first-order thrust response ``T' = (u - T) / tau`` [s];
        None: the thrust follows the command instantaneously.
    source, status : str
        A key of the vehicle file's ``[sources]`` and ``"measured"``, ``"estimate"`` or
        ``"derived"`` ("" when the file gives none).
    """

    name: str
    position_b: tuple[float, float, float]
    direction_b: tuple[float, float, float]
    max_forward: float  # N, thrust along +direction
    max_reverse: float  # N, magnitude of thrust along -direction
    time_constant_s: float | None = None  # s, first-order lag; None = instantaneous
    source: str = ""
    status: str = ""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "name", as_text("Thruster.name", self.name))
        set_(self, "position_b", tuple(as_vector("Thruster.position_b", self.position_b).tolist()))
        d = as_vector("Thruster.direction_b", self.direction_b)
        norm = float(np.linalg.norm(d))
        if not abs(norm - 1.0) < 1e-6:
            raise ParameterError(f"Thruster.direction_b: expected a unit vector (norm 1 to 1e-6), got "
                                 f"{describe(d.tolist())} of norm {norm:.6g}")
        set_(self, "direction_b", tuple(d.tolist()))
        for name in ("max_forward", "max_reverse"):
            set_(self, name, as_float(f"Thruster.{name}", getattr(self, name), positive=True))
            if not getattr(self, name) <= MAX_THRUST:  # 1e308 N had been accepted
                raise ParameterError(f"Thruster.{name}: expected at most {MAX_THRUST:g} N (a ship's largest "
                                     f"thruster), got {describe(getattr(self, name))}")
        if self.time_constant_s is not None:
            set_(self, "time_constant_s", as_float("Thruster.time_constant_s", self.time_constant_s, positive=True))
            if not self.time_constant_s <= MAX_TIME_CONSTANT:  # 1e6 s: thrusters that never answered, 0 % saturated
                raise ParameterError(f"Thruster.time_constant_s: expected at most {MAX_TIME_CONSTANT:g} s (a "
                                     f"propeller spins up within seconds), got {describe(self.time_constant_s)}")
        as_text("Thruster.source", self.source, nonempty=False)
        if not isinstance(self.status, str) or self.status not in _STATUSES + ("",):
            raise ParameterError(f"Thruster.status: expected one of {_STATUSES} or '', got {describe(self.status)}")


#: the largest radius of gyration sqrt(J/m) of a vehicle [m] (a 300 m ship has ~100 m)
MAX_GYRATION_RADIUS = 1e3

#: buoyancy over weight B/W of a submersible: outside, a body that sinks like a stone or
#: floats like a balloon (volume = 1e6 m^3 on 13.5 kg had diverged at the first step)
BUOYANCY_RATIO = (0.1, 10.0)

#: a body's largest radius of gyration is at least this fraction of the cube root of its
#: volume (a 1e9 kg body with a 1 kg m^2 inertia, 3e-5 m in a 100 m hull, had diverged)
MIN_GYRATION_FRACTION = 0.01

#: fluid density [kg/m^3], gravity [m/s^2]: liquids, and the gravity of a planet
RHO_RANGE = (100.0, 2e4)
G_RANGE = (0.1, 100.0)

#: added mass and added inertia at most this many times the rigid body's (a flat plate is ~10)
MAX_ADDED_RATIO = 100.0

#: thrusters and the centre of buoyancy lie within this many body length scales of C_G
#: (:func:`body_length_scale`; a thruster 100 m from a 13.5 kg body had been accepted)
MAX_EXTENT = 10.0


def _apart_range(value: float, bounds: tuple[float, float], digits: int = 3) -> tuple[str, str, str]:
    """``value`` outside ``bounds = (lo, hi)`` and both bounds as strings (:func:`apart`
    against the bound it broke; the other bound as ``:g``)."""
    lo, hi = bounds
    if value < lo:
        got, lo_s = apart(value, lo, digits)
        return got, lo_s, f"{hi:g}"
    got, hi_s = apart(value, hi, digits)
    return got, f"{lo:g}", hi_s


def body_length_scale(mass: float, inertia_cg, volume: float) -> float:
    """A body's length scale [m]: its largest radius of gyration ``sqrt(J_max / m)`` or the
    cube root of its displaced volume, whichever is larger (a vehicle file gives no hull
    dimensions). 0.24 m for the BlueROV2 Heavy."""
    return max(math.sqrt(float(np.linalg.eigvalsh(inertia_cg)[-1]) / mass), volume ** (1.0 / 3.0))


def check_rigid_inertia(name: str, J: NDArray[np.float64]) -> None:
    """The principal moments ``J1 <= J2 <= J3`` of a rigid body's inertia (a symmetric
    positive definite 3x3 matrix) satisfy the triangle inequality ``J1 + J2 >= J3``
    (``J1 + J2 - J3 = 2 int x3^2 dm >= 0`` in principal axes; equality for a lamina).
    Raises :class:`~auvtrack.errors.ParameterError` naming ``name`` and the moments.
    Only for a rigid body: added inertia and the total ``J`` need not satisfy it."""
    moments = np.linalg.eigvalsh(J)  # ascending
    if moments[0] + moments[1] < moments[2] * (1.0 - 1e-9):  # rounding slack for a lamina
        raise ParameterError(
            f"{name}: expected the inertia of a rigid body, whose principal moments satisfy J1 + J2 >= J3 "
            f"(triangle inequality), got principal moments {np.round(moments, 12).tolist()} kg m^2 "
            f"({moments[0]:.6g} + {moments[1]:.6g} < {moments[2]:.6g})")


def _thrusters(value: Any) -> tuple[Thruster, ...]:
    """A tuple of :class:`Thruster` with distinct names."""
    if isinstance(value, Mapping) or not is_iterable(value):
        raise ConfigError(f"VehicleParams.thrusters: expected a sequence of Thruster, got {describe(value)}")
    ths = tuple(value)
    for i, th in enumerate(ths):
        if not isinstance(th, Thruster):
            raise ConfigError(f"VehicleParams.thrusters[{i}]: expected a Thruster, got {describe(th)}")
    names = [th.name for th in ths]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError(f"VehicleParams.thrusters: expected distinct thruster names, got {dup} more than once "
                             f"(names {names})")
    return ths


@dataclass(frozen=True, eq=False)
class VehicleParams:
    """Rigid-body and hydrodynamic parameters of a fully actuated AUV (SI units).

    Attributes
    ----------
    mass : float
        Dry mass m [kg].
    volume : float
        Displaced volume [m^3]; buoyancy ``B = rho g volume``.
    inertia_cg : ndarray (3, 3)
        Rigid-body inertia about C_G in body axes [kg m^2]: symmetric positive definite,
        principal moments satisfying the triangle inequality ``J1 + J2 >= J3``
        (:func:`check_rigid_inertia`; not required of the added or total inertia).
    added_mass, added_inertia : ndarray (3, 3)
        Added mass [kg] and added inertia [kg m^2], positive semi-definite magnitudes
        (``-X_udot`` etc.).
    r_B : ndarray (3,)
        C_G -> C_B in the body frame [m]; ``r_B[2] < 0`` when C_B is above C_G.
    linear_damping, quadratic_damping : ndarray (6,)
        Non-negative magnitudes ``(X_u, Y_v, Z_w, K_p, M_q, N_r)`` in N s/m and N m s,
        and ``(X_u|u|, ...)`` in N s^2/m^2 and N m s^2.
    rho, g : float
        Water density [kg/m^3] and gravity [m/s^2].
    thrusters : tuple of Thruster
        Actuator layout (used by thrust allocation, not by the plant), distinct names.
    key, name : str
        Non-empty; ``description`` a string, ``approximate`` a bool (not ``"no"``).

    Derived: ``M = m I + added_mass`` and ``J = inertia_cg + added_inertia`` (the paper's
    M and J), ``W = m g``, ``B = rho g volume``.

    Examples
    --------
    >>> from auvtrack.models import load_vehicle
    >>> p = load_vehicle("anisotropic_test_body")
    >>> p.M.diagonal().tolist()
    [40.0, 80.0, 120.0]
    """

    key: str
    name: str
    mass: float
    volume: float
    inertia_cg: NDArray[np.float64]
    added_mass: NDArray[np.float64]
    added_inertia: NDArray[np.float64]
    r_B: NDArray[np.float64]
    linear_damping: NDArray[np.float64]
    quadratic_damping: NDArray[np.float64]
    rho: float = 1025.0
    g: float = G_STANDARD
    description: str = ""
    approximate: bool = False
    thrusters: tuple[Thruster, ...] = ()
    provenance: Mapping[str, Provenance] = field(default_factory=dict)
    sources: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("mass", "volume", "rho", "g"):
            set_(self, name, as_float(f"VehicleParams.{name}", getattr(self, name), positive=True))
        for name in ("inertia_cg", "added_mass", "added_inertia"):  # added terms may be zero (a sphere)
            set_(self, name, spd_matrix(f"VehicleParams.{name}", getattr(self, name), semi=name != "inertia_cg"))
        for name, size in (("r_B", 3), ("linear_damping", 6), ("quadratic_damping", 6)):
            arr = as_vector(f"VehicleParams.{name}", getattr(self, name), size)
            if name != "r_B" and np.any(arr < 0):
                raise ParameterError(
                    f"VehicleParams.{name}: expected non-negative damping magnitudes (drag opposes motion), "
                    f"got {arr.tolist()}"
                )
            set_(self, name, arr)
        check_rigid_inertia("VehicleParams.inertia_cg", self.inertia_cg)
        gyration = math.sqrt(float(np.linalg.eigvalsh(self.inertia_cg)[-1]) / self.mass)
        if not gyration <= MAX_GYRATION_RADIUS:  # a mass of 5e-324 kg with a normal inertia had been accepted
            got, most = apart(gyration, MAX_GYRATION_RADIUS)
            raise ParameterError(
                f"VehicleParams.mass / inertia_cg: {describe(self.mass)} kg with a largest principal moment of "
                f"{float(np.linalg.eigvalsh(self.inertia_cg)[-1]):.6g} kg m^2 is a radius of gyration "
                f"sqrt(J/m) = {got} m; expected at most {most} m (a body of that size)")
        set_(self, "key", as_text("VehicleParams.key", self.key))
        set_(self, "name", as_text("VehicleParams.name", self.name))
        set_(self, "description", as_text("VehicleParams.description", self.description, nonempty=False))
        set_(self, "approximate", as_bool("VehicleParams.approximate", self.approximate))
        set_(self, "thrusters", _thrusters(self.thrusters))
        for name, kind in (("provenance", Provenance), ("sources", str)):
            value = getattr(self, name)
            if not isinstance(value, Mapping) or not all(
                    isinstance(k, str) and isinstance(v, kind) for k, v in value.items()):
                raise ConfigError(f"VehicleParams.{name}: expected a mapping of names to "
                                  f"{'Provenance' if kind is Provenance else 'strings'}, got {describe(value)}")
            set_(self, name, FrozenMapping(value))  # read-only and picklable (not a mappingproxy)
        M = self.mass * np.eye(3) + self.added_mass
        J = self.inertia_cg + self.added_inertia
        set_(self, "_M", spd_matrix("VehicleParams.M (mass + added mass)", M))
        set_(self, "_J", spd_matrix("VehicleParams.J (inertia + added inertia)", J))
        set_(self, "_M_inv", readonly(np.linalg.inv(M)))
        set_(self, "_J_inv", readonly(np.linalg.inv(J)))
        with np.errstate(all="ignore"):  # each factor finite, a product not (mass = 1e308)
            derived = {"W = mass g": self.W, "B = rho g volume": self.B, "W - B": self.W - self.B,
                       "inverse of M": self._M_inv, "inverse of J": self._J_inv}
        for label, value in derived.items():
            if not np.all(np.isfinite(value)):
                raise ParameterError(f"VehicleParams: {label}: expected a finite value, got "
                                     f"{describe(np.asarray(value).tolist())} (a parameter is too large)")
        for key, (lo, hi), unit in (("rho", RHO_RANGE, "kg/m^3"), ("g", G_RANGE, "m/s^2")):
            if not lo <= getattr(self, key) <= hi:  # rho = 1e30, g = 5e-324 had been accepted
                raise ParameterError(f"VehicleParams.{key}: expected {lo:g} to {hi:g} {unit}, got "
                                     f"{describe(getattr(self, key))}")
        ratio = self.rho * self.volume / self.mass  # B/W
        if not BUOYANCY_RATIO[0] <= ratio <= BUOYANCY_RATIO[1]:
            got, lo, hi = _apart_range(ratio, BUOYANCY_RATIO)
            raise ParameterError(
                f"VehicleParams.volume / mass: {describe(self.volume)} m^3 displaced by {describe(self.mass)} kg is a buoyancy "
                f"B/W = rho volume / mass = {got}; expected {lo} to {hi} (a submersible: about 1, neutrally buoyant)")
        J_max = float(np.linalg.eigvalsh(self.inertia_cg)[-1])
        gyration = math.sqrt(J_max / self.mass)
        if not gyration >= MIN_GYRATION_FRACTION * self.volume ** (1.0 / 3.0):
            got, least = apart(gyration, MIN_GYRATION_FRACTION * self.volume ** (1.0 / 3.0))
            raise ParameterError(
                f"VehicleParams.mass / inertia_cg: {describe(self.mass)} kg with a largest principal moment of {J_max:.6g} "
                f"kg m^2 is a radius of gyration of {got} m in a body of volume {self.volume:.4g} m^3 "
                f"(size {self.volume ** (1.0 / 3.0):.3g} m); expected at least {MIN_GYRATION_FRACTION:g} of the "
                f"size, {least} m (a body, not a point mass)")
        for key, added, rigid, unit in (("added_mass", self.added_mass, self.mass, "kg"),
                                        ("added_inertia", self.added_inertia, J_max, "kg m^2")):
            largest = float(np.linalg.eigvalsh(added)[-1])
            if not largest <= MAX_ADDED_RATIO * rigid:  # 1e308 on a 124 kg sphere had been accepted
                got, most = apart(largest, MAX_ADDED_RATIO * rigid, 4)
                raise ParameterError(
                    f"VehicleParams.{key}: its largest eigenvalue {got} {unit} is more than "
                    f"{MAX_ADDED_RATIO:g} times the rigid body's {rigid:.4g} {unit}; expected at most "
                    f"{most} {unit}")
        scale = body_length_scale(self.mass, self.inertia_cg, self.volume)
        if not float(np.linalg.norm(self.r_B)) <= MAX_EXTENT * scale:
            got, most = apart(float(np.linalg.norm(self.r_B)), MAX_EXTENT * scale)
            raise ParameterError(
                f"VehicleParams.r_B: {self.r_B.tolist()} m is {got} m from C_G; "
                f"expected a centre of buoyancy within {MAX_EXTENT:g} body length scales ({most} m; "
                f"the length scale {scale:.3g} m is the larger of sqrt(J_max/m) and volume^(1/3))")
        for i, th in enumerate(self.thrusters):
            arm = math.sqrt(sum(c * c for c in th.position_b))
            if not arm <= MAX_EXTENT * scale:
                got, most = apart(arm, MAX_EXTENT * scale)
                raise ParameterError(
                    f"VehicleParams.thrusters[{i}].position_b: {list(th.position_b)} m is {got} m from C_G; "
                    f"expected a thruster on the body, within {MAX_EXTENT:g} body length scales "
                    f"({most} m; the length scale {scale:.3g} m is the larger of sqrt(J_max/m) and "
                    f"volume^(1/3))")

    # -- derived quantities -------------------------------------------------------
    @property
    def M(self) -> NDArray[np.float64]:
        """Translational inertia including added mass [kg] (the paper's M)."""
        return self._M  # type: ignore[attr-defined]

    @property
    def J(self) -> NDArray[np.float64]:
        """Rotational inertia about C_G including added inertia [kg m^2] (the paper's J)."""
        return self._J  # type: ignore[attr-defined]

    @property
    def M_inv(self) -> NDArray[np.float64]:
        return self._M_inv  # type: ignore[attr-defined]

    @property
    def J_inv(self) -> NDArray[np.float64]:
        return self._J_inv  # type: ignore[attr-defined]

    @property
    def W(self) -> float:
        """Weight m g [N]."""
        return self.mass * self.g

    @property
    def B(self) -> float:
        """Buoyancy rho g volume [N]."""
        return self.rho * self.g * self.volume

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickling / ``copy.deepcopy``: the arrays come back writeable; keep them read-only."""
        for name, value in state.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    def replace(self, **changes: Any) -> "VehicleParams":
        """A validated copy with some fields changed (the original is untouched)."""
        fields = [f.name for f in dataclasses.fields(self) if f.init]
        unknown = sorted(set(changes) - set(fields))
        if unknown:
            raise ArgumentTypeError(f"VehicleParams.replace: {unknown[0]}: not a field; expected some of {fields}")
        return dataclasses.replace(self, **changes)

    def __repr__(self) -> str:
        return (
            f"VehicleParams(key={self.key!r}, m={self.mass:g} kg, W-B={self.W - self.B:+.3g} N, "
            f"M=diag{np.round(self.M.diagonal(), 3).tolist()}, J=diag{np.round(self.J.diagonal(), 4).tolist()})"
        )


# ---------------------------------------------------------------------------------
# Loading from TOML
# ---------------------------------------------------------------------------------

# name -> (expected unit, shape) for the vector form
_VECTOR_FIELDS: dict[str, tuple[str, tuple[int, ...] | None]] = {
    "mass": ("kg", ()),
    "volume": ("m^3", ()),
    "net_buoyancy": ("N", ()),
    "rho": ("kg/m^3", ()),
    "g": ("m/s^2", ()),
    "inertia_cg": ("kg m^2", None),
    "added_mass": ("kg", None),
    "added_inertia": ("kg m^2", None),
    "r_B": ("m", (3,)),
    "linear_damping_force": ("N s/m", (3,)),
    "linear_damping_moment": ("N m s", (3,)),
    "quadratic_damping_force": ("N s^2/m^2", (3,)),
    "quadratic_damping_moment": ("N m s^2", (3,)),
}

_AXES_T = ("X_u", "Y_v", "Z_w")
_AXES_R = ("K_p", "M_q", "N_r")
# Fossen/SNAME derivative names -> (group, index, unit)
_FOSSEN: dict[str, tuple[str, int, str]] = {}
for i, n in enumerate(_AXES_T):
    base, vel = n.split("_")
    _FOSSEN[f"{base}_{vel}dot"] = ("added_mass", i, "kg")
    _FOSSEN[n] = ("linear_damping_force", i, "N s/m")
    _FOSSEN[f"{n}|{vel}|"] = ("quadratic_damping_force", i, "N s^2/m^2")
    _FOSSEN[f"{n}{vel}"] = ("quadratic_damping_force", i, "N s^2/m^2")
for i, n in enumerate(_AXES_R):
    base, vel = n.split("_")
    _FOSSEN[f"{base}_{vel}dot"] = ("added_inertia", i, "kg m^2")
    _FOSSEN[n] = ("linear_damping_moment", i, "N m s")
    _FOSSEN[f"{n}|{vel}|"] = ("quadratic_damping_moment", i, "N m s^2")
    _FOSSEN[f"{n}{vel}"] = ("quadratic_damping_moment", i, "N m s^2")


def _norm_unit(u: str) -> str:
    u = u.replace("²", "^2").replace("³", "^3").replace("·", "").replace("*", "").replace(" ", "")
    return u


def _check_unit(where: str, prov: Provenance, expected: str) -> None:
    if _norm_unit(prov.unit) != _norm_unit(expected):
        raise ConfigError(f"{where}.unit: expected {describe(expected)}, got {describe(prov.unit)}")


# the file keys of the Thruster fields (for translating the constructor's messages)
_THRUSTER_KEYS = {"position_b": "position_m", "direction_b": "direction", "max_forward": "max_forward_N",
                  "max_reverse": "max_reverse_N", "time_constant_s": "time_constant_s", "status": "status"}


def _translate(exc: ParameterError, cls: str, keys: Mapping[str, str], prefix: str) -> ParameterError:
    """``"<cls>.<field>: ..."`` from a library constructor -> ``"<prefix><file key>: ..."``."""
    msg = str(exc)
    if msg.startswith(cls + "."):
        field_, _, rest = msg[len(cls) + 1:].partition(":")
        base = field_.split(" ")[0]
        if base in keys:
            return type(exc)(f"{prefix}{keys[base]}{field_[len(base):]}:{rest}")
    elif msg.startswith(cls + ":"):
        return type(exc)(f"{prefix.rstrip('.')}:{msg[len(cls) + 1:]}")
    return type(exc)(f"{prefix.rstrip('.')}: {msg}")


def vehicle_from_dict(data: Mapping[str, Any], origin: str = "<dict>") -> VehicleParams:
    """Build :class:`VehicleParams` from the parsed contents of a vehicle file.

    The structure is validated by the pydantic models of :mod:`auvtrack.models.vehicle_file`
    (tables, keys, TOML types); then each parameter's name (a vector field or a
    Fossen/SNAME derivative), unit, shape, sign and source, and finally the invariants of
    :class:`VehicleParams` and :class:`Thruster`, whose messages are translated to the
    file's keys.

    Parameters
    ----------
    data : mapping
        The parsed TOML (``tomllib.loads``) of a vehicle file.
    origin : str
        The file name used in error messages.

    Returns
    -------
    VehicleParams

    Raises
    ------
    ConfigError
        A structural error (unknown or missing key, wrong type, unknown parameter or
        source, wrong unit), naming ``origin``, the table and key, the value and the
        expectation.
    ParameterError
        A value of the right type that is invalid (non-finite, positive SNAME derivative,
        not positive definite, ...); :class:`DimensionError` for a wrong shape.
    """
    from .vehicle_file import _plain, validate_vehicle_file

    vf = validate_vehicle_file(data, origin)
    meta = vf.vehicle
    sources = dict(vf.sources)

    values: dict[str, Any] = {}
    prov: dict[str, Provenance] = {}
    keys: dict[str, list[str]] = {}  # VehicleParams field -> the file keys it comes from
    fossen_groups: dict[str, dict[int, float]] = {}
    for key, e in vf.parameters.items():
        where = f"{origin}: parameters.{key}"
        if key not in _VECTOR_FIELDS and key not in _FOSSEN:
            raise ConfigError(
                f"{where}: unknown parameter; expected one of {sorted(_VECTOR_FIELDS)} or a Fossen/SNAME "
                f"derivative such as X_udot, X_u, 'X_u|u|' or X_uu (all: {sorted(_FOSSEN)})"
            )
        if e.source not in sources:
            raise ConfigError(f"{where}.source: expected one of the [sources] keys {sorted(sources)}, "
                              f"got {describe(e.source)}")
        try:
            value = np.asarray(e.value, dtype=float)
        except ValueError:
            raise DimensionError(f"{where}.value: expected a number or a rectangular array of numbers, "
                                 f"got {describe(_plain(e.value))}") from None
        if not np.all(np.isfinite(value)):
            raise ParameterError(f"{where}.value: expected finite numbers, got {describe(value.tolist())}")
        pv = Provenance(e.unit, e.source, e.status, e.note)
        if key in _VECTOR_FIELDS:
            unit, shape = _VECTOR_FIELDS[key]
            _check_unit(where, pv, unit)
            if shape is not None and value.shape != shape:
                raise DimensionError(f"{where}.value: expected shape {shape} [{unit}], got {describe(value.tolist())} "
                                     f"of shape {value.shape}")
            values[key] = value if value.shape else float(value)
            prov[key] = pv
            keys.setdefault(key, []).append(key)
        else:
            group, idx, unit = _FOSSEN[key]
            _check_unit(where, pv, unit)
            if value.shape != ():
                raise DimensionError(f"{where}.value: expected a scalar [{unit}], got {describe(value.tolist())}")
            if float(value) > 0.0:
                raise ParameterError(
                    f"{where}.value: SNAME hydrodynamic derivatives are <= 0 "
                    f"(added mass and drag oppose motion); got {float(value)}. "
                    f"Write {-float(value)} with a minus sign, or give the magnitude in '{group}'."
                )
            if idx in fossen_groups.setdefault(group, {}):
                raise ConfigError(f"{where}: the same coefficient is given twice (another Fossen name of "
                                  f"{group}[{idx}])")
            fossen_groups[group][idx] = -float(value)
            prov[key] = pv
            keys.setdefault(group, []).append(key)
    for group, entries in fossen_groups.items():
        if group in values:
            raise ConfigError(f"{origin}: parameters.{group} is given both as a vector and by Fossen names "
                              f"{keys[group][1:]}; expected one of the two")
        if len(entries) != 3:
            raise ConfigError(f"{origin}: parameters: {group} by Fossen names needs all three axes, got "
                              f"{len(entries)} ({keys[group]})")
        values[group] = np.array([entries[i] for i in range(3)])

    def need(key: str, default: Any = None) -> Any:
        if key in values:
            return values[key]
        if default is not None:
            return default
        unit = _VECTOR_FIELDS[key][0]
        raise ConfigError(f"{origin}: parameters.{key}: missing required parameter [{unit}]")

    mass = as_float(f"{origin}: parameters.mass", need("mass"), positive=True)
    rho = as_float(f"{origin}: parameters.rho", values.get("rho", 1025.0), positive=True)
    g = as_float(f"{origin}: parameters.g", values.get("g", G_STANDARD), positive=True)
    if ("volume" in values) == ("net_buoyancy" in values):
        raise ConfigError(f"{origin}: parameters: give exactly one of 'volume' or 'net_buoyancy' (B - W), got "
                          f"{'both' if 'volume' in values else 'neither'}")
    for key, value, (lo, hi), unit in (("rho", rho, RHO_RANGE, "kg/m^3"), ("g", g, G_RANGE, "m/s^2")):
        if not lo <= value <= hi:  # before the volume is derived from them (rho = 1e308 had blamed net_buoyancy)
            raise ParameterError(f"{origin}: parameters.{key}: expected {lo:g} to {hi:g} {unit}, got {describe(value)}")
    volume = values["volume"] if "volume" in values else (mass * g + values["net_buoyancy"]) / (rho * g)
    if "net_buoyancy" in values:  # its own value and range, not the volume derived from it (-99.42 m^3 had been named)
        W, net = mass * g, float(values["net_buoyancy"])
        lo, hi = (BUOYANCY_RATIO[0] - 1.0) * W, (BUOYANCY_RATIO[1] - 1.0) * W
        if not (math.isfinite(volume) and lo <= net <= hi):
            ratio, r_lo, r_hi = _apart_range((W + net) / W, BUOYANCY_RATIO)
            got, n_lo, n_hi = _apart_range(net, (lo, hi), 4)
            raise ParameterError(
                f"{origin}: parameters.net_buoyancy: {got} N (B - W) with mass {mass:g} kg (W = {W:.4g} N) is a "
                f"buoyancy B/W = {ratio}; expected B/W in {r_lo} to {r_hi}, i.e. net_buoyancy in [{n_lo}, {n_hi}] N")
    zeros3 = np.zeros(3)
    linear = np.concatenate([need("linear_damping_force", zeros3), need("linear_damping_moment", zeros3)])
    quad = np.concatenate([need("quadratic_damping_force", zeros3), need("quadratic_damping_moment", zeros3)])

    thrusters = []
    for i, th in enumerate(vf.thrusters):
        where = f"{origin}: thrusters[{i}]"
        if th.source and th.source not in sources:
            raise ConfigError(f"{where}.source: expected one of the [sources] keys {sorted(sources)}, "
                              f"got {describe(th.source)}")
        try:
            thrusters.append(Thruster(th.name if th.name is not None else f"T{i + 1}", th.position_m, th.direction,
                                      th.max_forward_N, th.max_reverse_N, th.time_constant_s, th.source, th.status))
        except ParameterError as exc:
            raise _translate(exc, "Thruster", _THRUSTER_KEYS, f"{where}.") from None

    seen: dict[str, int] = {}
    for i, th in enumerate(thrusters):
        if th.name in seen:
            raise ParameterError(f"{origin}: thrusters[{i}].name: expected a name not used by another thruster, got "
                                 f"{describe(th.name)} (also thrusters[{seen[th.name]}].name)")
        seen[th.name] = i
    # the file keys of each VehicleParams field, for its messages
    field_keys = {name: " / ".join(keys.get(name, [name])) for name in
                  ("mass", "rho", "g", "inertia_cg", "added_mass", "added_inertia", "r_B")}
    field_keys["volume"] = "volume" if "volume" in values else "net_buoyancy"
    for name, parts in (("linear_damping", ("linear_damping_force", "linear_damping_moment")),
                        ("quadratic_damping", ("quadratic_damping_force", "quadratic_damping_moment"))):
        field_keys[name] = " / ".join(k for p in parts for k in keys.get(p, [p]))
    field_keys.update({"M": f"{field_keys['mass']} / {field_keys['added_mass']}",
                       "J": f"{field_keys['inertia_cg']} / {field_keys['added_inertia']}"})
    try:
        return VehicleParams(
            key=meta.key,
            name=meta.name,
            description=meta.description,
            approximate=meta.approximate,
            mass=mass,
            volume=volume,
            rho=rho,
            g=g,
            inertia_cg=need("inertia_cg"),
            added_mass=need("added_mass", zeros3),
            added_inertia=need("added_inertia", zeros3),
            r_B=need("r_B", zeros3),
            linear_damping=linear,
            quadratic_damping=quad,
            thrusters=tuple(thrusters),
            provenance=prov,
            sources=sources,
        )
    except ParameterError as exc:
        m = re.match(r"VehicleParams\.thrusters\[(\d+)\]\.position_b:", str(exc))
        if m:  # the [[thrusters]] table's key
            raise type(exc)(f"{origin}: thrusters[{m.group(1)}].position_m:{str(exc)[m.end():]}") from None
        raise _translate(exc, "VehicleParams", field_keys, f"{origin}: parameters.") from None


def bundled_vehicles() -> list[str]:
    """Keys of the vehicles shipped with auvtrack."""
    folder = resources.files("auvtrack.models") / "vehicles"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_vehicle(name_or_path: str | Path) -> VehicleParams:
    """Load a bundled vehicle by key (see :func:`bundled_vehicles`) or a vehicle TOML file.

    A file that is missing, not a regular file, larger than 1 MiB or not UTF-8 raises
    :class:`~auvtrack.errors.InputFileError`; derived quantities (weight, buoyancy, the
    inverse inertias) must be finite (:class:`~auvtrack.errors.ParameterError`)."""
    from ..io.files import MAX_VEHICLE_BYTES, check_utf8_name, parse_toml, read_text

    if isinstance(name_or_path, bool) or not isinstance(name_or_path, (str, Path)) or str(name_or_path) == "":
        raise ConfigError(
            f"vehicle: expected a bundled vehicle {bundled_vehicles()} or a path to a .toml file, "
            f"got {describe(name_or_path)}"
        )
    path = Path(name_or_path)
    check_utf8_name(path, "vehicle file", InputFileError)  # NUL, too long: before path.exists() raises
    bundled_key = isinstance(name_or_path, str) and name_or_path in bundled_vehicles()  # a key wins over ./key
    if not bundled_key and (isinstance(name_or_path, Path) or path.suffix == ".toml" or path.exists()
                            or path.name != str(name_or_path)):
        text, origin = read_text(path, "vehicle file", MAX_VEHICLE_BYTES), str(path)
    else:
        key = str(name_or_path)
        if key not in bundled_vehicles():
            raise ConfigError(
                f"vehicle: expected a bundled vehicle {bundled_vehicles()} or a path to a .toml file, got {describe(key)}"
            )
        text = (resources.files("auvtrack.models") / "vehicles" / f"{key}.toml").read_text()
        origin = f"{key}.toml"
    data = parse_toml(text, origin)
    try:
        veh = vehicle_from_dict(data, origin)
    except (OverflowError, ZeroDivisionError, FloatingPointError, np.linalg.LinAlgError) as exc:
        raise ParameterError(f"{origin}: a parameter is out of the representable range ({exc})") from None
    return veh  # (derived quantities such as W = mass g are checked by VehicleParams itself)
