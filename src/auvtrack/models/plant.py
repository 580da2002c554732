"""The AUV plant: eq. (1)-(2) of the paper as corrected in the errata.

    p_n' = R_nb nu_b,   R_nb' = R_nb hat(omega_b)                                  (1)
    M nu'     = (M nu) x Omega + D_nu(nu) nu + (W - B) R^T e3 + phi_c + phi_u       (2, errata)
    J Omega'  = (J Omega) x Omega + (M nu) x nu + D_Om(Omega) Omega
                - B r_B x (R^T e3) + tau_c + tau_u                                 (2, errata)

with ``D(nu) = -diag(d_lin + d_quad |nu_i|)`` (negative definite). With an ocean current
of NED velocity ``v_c`` the hydrodynamic terms act on ``nu_rel = nu - R^T v_c`` (errata):
splitting ``M = m I + M_A``, the equations become (Fossen 2011, Sec. 10.3, irrotational
current)

    m nu' + M_A nu_rel' = (m nu + M_A nu_rel) x Omega + D_nu(nu_rel) nu_rel + ...
    J Omega' = (J Omega) x Omega + (M_A nu_rel) x nu_rel + ...

which reduce to (2) when ``v_c = 0`` because ``(m nu) x nu = 0``. When the water
accelerates (``a_c != 0``: a Gauss-Markov or depth-dependent current) the pressure
gradient that accelerates it also pushes the body, the Froude-Krylov force
``rho Vol R^T a_c``; with it a neutrally buoyant body moves exactly with the water.

Functions here are pure: they read arrays and a frozen :class:`VehicleParams` and return
new arrays.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..conventions import STATE_SIZE
from ..errors import ConfigError, DimensionError, ParameterError, describe
from ..geometry import cross, hat
from ..validation import as_float, real_array, shaped_array
from .params import VehicleParams

__all__ = [
    "drag_force",
    "drag_moment",
    "restoring_wrench",
    "body_accelerations",
    "nominal_wrench",
    "lumped_disturbance",
    "plant_rhs",
    "pack_state",
    "unpack_state",
    "kinetic_energy",
    "spatial_impulse",
]


_ND, _S3, _S33 = np.ndarray, (3,), (3, 3)


def _check_params(fn: str, params) -> None:
    if not isinstance(params, VehicleParams):
        raise ConfigError(f"{fn}: params: expected a VehicleParams (auvtrack.load_vehicle), got {describe(params)}")


def _sample(fn: str, name: str, a, shape: tuple[int, ...]) -> NDArray:
    """``a`` as a float array of ``shape`` (one sample; a float ndarray of that shape as it
    is, the per-step path). NaN passes (a diverging run is detected by the loop, not here)."""
    return shaped_array(f"{fn}: {name}", a, shape)


def _batch(fn: str, name: str, a, tail: tuple[int, ...]) -> NDArray:
    """``a`` as a float array of shape ``(..., *tail)``."""
    try:
        arr = real_array(a)
    except TypeError:
        raise ConfigError(f"{fn}: {name}: expected an array of real numbers of shape (..., "
                          f"{', '.join(map(str, tail))}), got {describe(a)}") from None
    if arr.shape[arr.ndim - len(tail):] != tail or arr.ndim < len(tail):
        raise DimensionError(f"{fn}: {name}: expected shape (..., {', '.join(map(str, tail))}), got shape {arr.shape}")
    return arr


def drag_force(nu_rel_b: NDArray, params: VehicleParams) -> NDArray:
    """``D_nu(nu) nu = -(d_lin + d_quad |nu|) * nu`` (errata, eq. (2)); shape (..., 3)."""
    return -(params.linear_damping[:3] + params.quadratic_damping[:3] * np.abs(nu_rel_b)) * nu_rel_b


def drag_moment(omega_b: NDArray, params: VehicleParams) -> NDArray:
    """``D_Om(Omega) Omega`` (errata, eq. (2)); shape (..., 3)."""
    return -(params.linear_damping[3:] + params.quadratic_damping[3:] * np.abs(omega_b)) * omega_b


def restoring_wrench(R_nb: NDArray, params: VehicleParams) -> tuple[NDArray, NDArray]:
    """Hydrostatic force ``(W - B) R^T e3`` and righting moment ``-B r_B x R^T e3`` (errata, eq. (2))."""
    g_b = R_nb[..., 2, :]  # R^T e3 is the third row of R
    r_B = params.r_B if g_b.ndim == 1 else np.broadcast_to(params.r_B, g_b.shape)
    return (params.W - params.B) * g_b, -params.B * cross(r_B, g_b)


def body_accelerations(
    R_nb: NDArray,
    nu_b: NDArray,
    omega_b: NDArray,
    force_b: NDArray,
    torque_b: NDArray,
    params: VehicleParams,
    v_c_n: NDArray | None = None,
    a_c_n: NDArray | None = None,
) -> tuple[NDArray, NDArray]:
    """``(nu_b', omega_b')`` from eq. (2) (errata) for the total applied body wrench.

    ``force_b``/``torque_b`` are ``phi_c + phi_u`` and ``tau_c + tau_u``. ``v_c_n`` and
    ``a_c_n`` are the current velocity and its rate in NED (``None`` = still water).
    """
    if type(params) is not VehicleParams:  # (a subclass passes _check_params)
        _check_params("body_accelerations", params)
    if not (type(R_nb) is _ND and R_nb.shape == _S33 and R_nb.dtype.kind == "f"):  # per step: inline tests
        R_nb = _sample("body_accelerations", "R_nb", R_nb, _S33)
    if not (type(nu_b) is _ND and nu_b.shape == _S3 and nu_b.dtype.kind == "f"):
        nu_b = _sample("body_accelerations", "nu_b", nu_b, _S3)
    if not (type(omega_b) is _ND and omega_b.shape == _S3 and omega_b.dtype.kind == "f"):
        omega_b = _sample("body_accelerations", "omega_b", omega_b, _S3)
    if not (type(force_b) is _ND and force_b.shape == _S3 and force_b.dtype.kind == "f"):
        force_b = _sample("body_accelerations", "force_b", force_b, _S3)
    if not (type(torque_b) is _ND and torque_b.shape == _S3 and torque_b.dtype.kind == "f"):
        torque_b = _sample("body_accelerations", "torque_b", torque_b, _S3)
    if v_c_n is None:
        if a_c_n is not None:
            raise ParameterError("body_accelerations: a_c_n: a current's acceleration without its velocity v_c_n")
        f_nom, t_nom = nominal_wrench(R_nb, nu_b, omega_b, params)  # (2), errata
        return params.M_inv @ (f_nom + force_b), params.J_inv @ (t_nom + torque_b)
    if not (type(v_c_n) is _ND and v_c_n.shape == _S3 and v_c_n.dtype.kind == "f"):
        v_c_n = _sample("body_accelerations", "v_c_n", v_c_n, _S3)
    if a_c_n is not None and not (type(a_c_n) is _ND and a_c_n.shape == _S3 and a_c_n.dtype.kind == "f"):
        a_c_n = _sample("body_accelerations", "a_c_n", a_c_n, _S3)
    J = params.J
    f_rest, t_rest = restoring_wrench(R_nb, params)
    MA = params.added_mass
    nu_c_b = R_nb.T @ v_c_n
    nu_rel = nu_b - nu_c_b
    # d/dt (R^T v_c) = R^T a_c - Omega x (R^T v_c)
    dnu_c_b = (R_nb.T @ a_c_n if a_c_n is not None else 0.0) - cross(omega_b, nu_c_b)
    MAnu_rel = MA @ nu_rel
    f = (
        cross(params.mass * nu_b + MAnu_rel, omega_b)
        + drag_force(nu_rel, params)
        + f_rest
        + force_b
        + MA @ dnu_c_b
    )
    if a_c_n is not None:
        f = f + (params.rho * params.volume) * (R_nb.T @ a_c_n)  # Froude-Krylov: pressure gradient of accelerating water
    t = cross(J @ omega_b, omega_b) + cross(MAnu_rel, nu_rel) + drag_moment(omega_b, params) + t_rest + torque_b
    return params.M_inv @ f, params.J_inv @ t


def nominal_wrench(R_nb: NDArray, nu_b: NDArray, omega_b: NDArray, params: VehicleParams) -> tuple[NDArray, NDArray]:
    """The known (modelled) part of eq. (2)'s right-hand side, without control and disturbance:
    ``(M nu) x Omega + D_nu nu + (W - B) R^T e3`` and
    ``(J Omega) x Omega + (M nu) x nu + D_Om Omega - B r_B x R^T e3``."""
    f_rest, t_rest = restoring_wrench(R_nb, params)
    Mnu = params.M @ nu_b
    f = cross(Mnu, omega_b) + drag_force(nu_b, params) + f_rest
    t = cross(params.J @ omega_b, omega_b) + cross(Mnu, nu_b) + drag_moment(omega_b, params) + t_rest
    return f, t


def lumped_disturbance(R_nb: NDArray, nu_b: NDArray, omega_b: NDArray, dnu_b: NDArray, domega_b: NDArray,
                       force_b: NDArray, torque_b: NDArray, model: VehicleParams) -> tuple[NDArray, NDArray]:
    """The uncertain force and moment ``(phi_u, tau_u)`` of eq. (2) as seen through ``model``:
    everything in the actual accelerations that the model and the control do not explain,
    ``phi_u = M nu' - [(M nu) x Omega + D nu + (W - B) R^T e3 + phi_c]`` (and likewise
    ``tau_u``). It equals the applied disturbance wrench when ``model`` is the plant and
    the water is still; with a current or a mismatched model it lumps their effect, which
    is what an observer built on ``model`` estimates."""
    f_nom, t_nom = nominal_wrench(R_nb, nu_b, omega_b, model)
    return model.M @ dnu_b - f_nom - force_b, model.J @ domega_b - t_nom - torque_b


def pack_state(p_n: NDArray, R_nb: NDArray, nu_b: NDArray, omega_b: NDArray) -> NDArray:
    """Flat state ``[p_n, R_nb (row-major), nu_b, omega_b]`` of length 18."""
    return np.concatenate([np.ravel(p_n), np.ravel(R_nb), np.ravel(nu_b), np.ravel(omega_b)])


def unpack_state(x: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Inverse of :func:`pack_state` (views into ``x``)."""
    if x.shape[-1] != STATE_SIZE:
        raise DimensionError(f"state: expected {STATE_SIZE} entries, got shape {x.shape}")
    return x[..., 0:3], x[..., 3:12].reshape(x.shape[:-1] + (3, 3)), x[..., 12:15], x[..., 15:18]


def plant_rhs(t: float, x: NDArray, u: NDArray, params: VehicleParams,
              current=None, disturbance=None) -> NDArray:
    """The plant as ``f(t, x, u, params)`` on the flat 18-state (python-control style).

    ``u`` is the control wrench ``[phi_c (3), tau_c (3)]`` in the body frame.
    ``current`` is a :class:`~auvtrack.disturbances.CurrentField` or ``None``;
    ``disturbance`` a :class:`~auvtrack.disturbances.WrenchDisturbance` or ``None``.
    Returns ``dx/dt`` with ``dR/dt = R hat(Omega)`` (eq. (1)).
    """
    _check_params("plant_rhs", params)
    t = as_float("plant_rhs: t", t)
    p, R, nu, om = unpack_state(_sample("plant_rhs", "x", x, (STATE_SIZE,)))
    u = _sample("plant_rhs", "u", u, (6,))
    force, torque = u[:3], u[3:]
    dp = R @ nu  # (1)
    if disturbance is not None:
        phi_u, tau_u = disturbance(t, p, R, nu, om)
        force, torque = force + phi_u, torque + tau_u
    v_c = a_c = None
    if current is not None:
        v_c, a_c = current(t, p, dp)
    dnu, dom = body_accelerations(R, nu, om, force, torque, params, v_c, a_c)
    return np.concatenate([dp, (R @ hat(om)).ravel(), dnu, dom])


def kinetic_energy(nu_b: NDArray, omega_b: NDArray, params: VehicleParams) -> NDArray:
    """``T = nu'M nu/2 + Omega'J Omega/2`` (body plus added fluid kinetic energy) [J];
    ``nu_b``, ``omega_b`` of shape (..., 3)."""
    _check_params("kinetic_energy", params)
    nu_b, omega_b = _batch("kinetic_energy", "nu_b", nu_b, (3,)), _batch("kinetic_energy", "omega_b", omega_b, (3,))
    return 0.5 * np.einsum("...i,ij,...j->...", nu_b, params.M, nu_b) + 0.5 * np.einsum(
        "...i,ij,...j->...", omega_b, params.J, omega_b
    )


def spatial_impulse(p_n: NDArray, R_nb: NDArray, nu_b: NDArray, omega_b: NDArray,
                    params: VehicleParams) -> tuple[NDArray, NDArray]:
    """Linear and angular impulse in NED about its origin: ``P = R M nu`` and
    ``Pi = R J Omega + p x P``. Conserved in an ideal fluid (Kirchhoff). Shapes (..., 3)
    and (..., 3, 3)."""
    fn = "spatial_impulse"
    _check_params(fn, params)
    p_n, nu_b, omega_b = (_batch(fn, n, a, (3,)) for n, a in (("p_n", p_n), ("nu_b", nu_b), ("omega_b", omega_b)))
    R_nb = _batch(fn, "R_nb", R_nb, (3, 3))
    P = np.einsum("...ij,...j->...i", R_nb, nu_b @ params.M.T)
    Pi = np.einsum("...ij,...j->...i", R_nb, omega_b @ params.J.T) + cross(p_n, P)
    return P, Pi
