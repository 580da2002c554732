"""Model mismatch: the controller's vehicle model differs from the plant's.

:func:`mismatched` builds the controller's :class:`~auvtrack.models.VehicleParams` from
the plant's by relative errors in the paper's parameters (M, J, damping, W, B, r_B), and
:func:`mismatch_report` measures the realised relative differences for results files.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigError, ParameterError, describe
from ..models.params import VehicleParams
from ..validation import as_float, as_seed

__all__ = ["MISMATCH_KEYS", "mismatched", "mismatch_report"]

MISMATCH_KEYS: tuple[str, ...] = ("M", "J", "damping", "W", "B", "r_B")
"""The mismatch fractions, in the order the random mode draws them."""

MAX_FRACTION = 1e3
"""Largest fixed-mode fraction: a model parameter at most 1001 times the plant's (beyond
that the derived model's products overflow long before 1e308)."""


def _fraction(key: str, value: Any, random: bool) -> float:
    f = as_float(f"mismatch.{key}", value)  # not "0.1", True, None or 1+0j
    if random:
        if not (math.isfinite(f) and 0.0 <= f < 1.0):
            raise ParameterError(
                f"mismatch.{key}: expected a fraction in [0, 1) for random mode "
                f"(the error is drawn uniformly in [-f, f]), got {describe(f)}"
            )
    elif not (-1.0 < f <= MAX_FRACTION):
        raise ParameterError(f"mismatch.{key}: expected a fraction in (-1, {MAX_FRACTION:g}], got {describe(f)}")
    return f


def mismatched(
    params: VehicleParams,
    *,
    M: float = 0.0,
    J: float = 0.0,
    damping: float = 0.0,
    W: float = 0.0,
    B: float = 0.0,
    r_B: float = 0.0,
    seed: int | None = None,
) -> VehicleParams:
    """The controller's model: ``params`` with relative errors in its parameters.

    Parameters
    ----------
    params : VehicleParams
        The plant's parameters.
    M, J, damping, W, B, r_B : float, optional
        Relative errors (fractions, ``0.2`` = 20 %), real numbers (not strings or
        booleans). In fixed mode (``seed=None``) each quantity is multiplied exactly by
        ``1 + f`` (``-1 < f <= 1000``, :data:`MAX_FRACTION`). In random mode
        (``seed`` an int) each ``f`` (``0 <= f < 1``) is replaced by an independent
        uniform draw in ``[-f, f]``: ``f * u_i`` with
        ``u = default_rng(SeedSequence(seed)).uniform(-1, 1, 6)`` taken in the order
        M, J, damping, W, B, r_B (:data:`MISMATCH_KEYS`), so one key's draw does not
        depend on the other fractions.
    seed : int, optional
        Seed of the random mode.

    Returns
    -------
    VehicleParams
        A validated copy with key ``f"{params.key}+mismatch"`` in which

        * ``W' = W (1 + f_W)`` through the mass, ``m' = m (1 + f_W)``;
        * ``M' = M (1 + f_M)``, by setting ``added_mass' = M (1 + f_M) - m' I``;
        * ``J' = J (1 + f_J)`` (inertia_cg and added_inertia both scaled);
        * linear and quadratic damping scaled by ``1 + f_damping``;
        * ``B' = B (1 + f_B)`` through the volume;
        * ``r_B' = r_B (1 + f_r_B)``.

    Raises
    ------
    ParameterError
        A fraction is out of range, or ``M (1 + f_M) - m' I`` is not positive
        semi-definite (the model's added mass would be negative): named ``mismatch.M``;
        or the derived model's ``M``, ``J`` are not finite positive definite matrices or
        its ``W``, ``B``, ``r_B``, damping not finite (named by the fraction that did it).

    Examples
    --------
    >>> from auvtrack.models import load_vehicle
    >>> p = load_vehicle("anisotropic_test_body")
    >>> q = mismatched(p, M=0.2, W=0.1)
    >>> q.key
    'anisotropic_test_body+mismatch'
    >>> np.allclose(q.M, 1.2 * p.M, rtol=1e-14), bool(np.isclose(q.W, 1.1 * p.W, rtol=1e-14))
    (True, True)
    >>> r = mismatch_report(p, q)
    >>> round(r["M"], 12), round(r["W"], 12), r["J"]
    (0.2, 0.1, 0.0)
    """
    if not isinstance(params, VehicleParams):
        raise ConfigError(f"mismatch.params: expected a VehicleParams, got {describe(params)}")
    random = seed is not None
    given = {"M": M, "J": J, "damping": damping, "W": W, "B": B, "r_B": r_B}
    frac = {k: _fraction(k, given[k], random) for k in MISMATCH_KEYS}
    if random:
        seed = as_seed("mismatch.seed", seed)
        u = np.random.default_rng(np.random.SeedSequence(int(seed))).uniform(-1.0, 1.0, len(MISMATCH_KEYS))
        frac = {k: frac[k] * float(u[i]) for i, k in enumerate(MISMATCH_KEYS)}

    mass = params.mass * (1.0 + frac["W"])
    M_new = params.M * (1.0 + frac["M"])
    added = M_new - mass * np.eye(3)
    added = 0.5 * (added + added.T)
    eig = np.linalg.eigvalsh(added)
    tol = 1e-12 * max(1.0, float(np.abs(M_new).max()))
    if eig.min() < -tol:
        raise ParameterError(
            f"mismatch.M: expected M (1 + f_M) - m (1 + f_W) I to be positive semi-definite "
            f"(non-negative added mass), got eigenvalues {np.round(eig, 9).tolist()} "
            f"for f_M = {frac['M']:.6g}, f_W = {frac['W']:.6g}"
        )
    if eig.min() < 0.0:  # rounding only: project onto the PSD cone
        w, V = np.linalg.eigh(added)
        added = (V * np.maximum(w, 0.0)) @ V.T
    sJ, sd = 1.0 + frac["J"], 1.0 + frac["damping"]
    label = ", ".join(f"{k} {frac[k]:+.4g}" for k in MISMATCH_KEYS if frac[k] != 0.0) or "none"
    description = (params.description + " " if params.description else "") + f"[model mismatch: {label}]"
    model = params.replace(
        key=f"{params.key}+mismatch",
        mass=mass,
        added_mass=added,
        inertia_cg=params.inertia_cg * sJ,
        added_inertia=params.added_inertia * sJ,
        linear_damping=params.linear_damping * sd,
        quadratic_damping=params.quadratic_damping * sd,
        volume=params.volume * (1.0 + frac["B"]),
        r_B=params.r_B * (1.0 + frac["r_B"]),
        description=description,
    )
    _check_model(model, frac)
    return model


def _check_model(model: VehicleParams, frac: dict[str, float]) -> None:
    """The derived model must still be a model: finite M, J positive definite (their
    inverses enter the plant and the law), finite W, B, r_B and damping."""
    checks = (("M", model.M, True), ("J", model.J, True), ("W", np.array([model.W]), False),
              ("B", np.array([model.B]), False), ("r_B", model.r_B, False),
              ("damping", np.concatenate([model.linear_damping, model.quadratic_damping]), False))
    for key, value, spd in checks:
        a = np.asarray(value, dtype=float)
        ok = bool(np.all(np.isfinite(a)))
        if ok and spd:
            with np.errstate(all="ignore"):
                inv = np.linalg.inv(a) if np.linalg.eigvalsh(a).min() > 0.0 else None
            ok = inv is not None and bool(np.all(np.isfinite(inv)))
        if not ok:
            what = "a finite positive definite matrix with a finite inverse" if spd else "finite values"
            raise ParameterError(f"mismatch.{key}: expected a fraction that leaves the model's {key} {what}, "
                                 f"got f_{key} = {frac[key]:.6g} ({key} = {describe(np.round(a, 6).tolist())})")


def _relative(plant: np.ndarray, model: np.ndarray) -> float:
    """Least-squares scale ``<model, plant> / <plant, plant> - 1`` (``f`` if model = (1+f) plant)."""
    a = np.ravel(np.asarray(plant, dtype=float))
    b = np.ravel(np.asarray(model, dtype=float))
    den = float(a @ a)
    if den == 0.0:
        return 0.0 if not np.any(b) else math.nan
    return float(a @ b) / den - 1.0


def mismatch_report(plant: VehicleParams, model: VehicleParams) -> dict[str, float]:
    """Realised relative differences of the model from the plant.

    Parameters
    ----------
    plant, model : VehicleParams

    Returns
    -------
    dict
        Keys ``M, J, damping, W, B, r_B`` (:data:`MISMATCH_KEYS`): the least-squares
        relative scale ``<X_model, X_plant> / <X_plant, X_plant> - 1`` of each quantity
        (matrices and the 12 damping coefficients flattened), which equals ``f`` exactly
        when ``X_model = (1 + f) X_plant``; ``nan`` if the plant's value is zero and the
        model's is not. Also ``max_abs``, the largest magnitude among them.

    Examples
    --------
    >>> from auvtrack.models import load_vehicle
    >>> p = load_vehicle("anisotropic_test_body")
    >>> round(mismatch_report(p, mismatched(p, damping=-0.3))["damping"], 12)
    -0.3
    """
    for name, v in (("plant", plant), ("model", model)):
        if not isinstance(v, VehicleParams):
            raise ConfigError(f"mismatch_report.{name}: expected a VehicleParams, got {describe(v)}")
    out = {
        "M": _relative(plant.M, model.M),
        "J": _relative(plant.J, model.J),
        "damping": _relative(
            np.concatenate([plant.linear_damping, plant.quadratic_damping]),
            np.concatenate([model.linear_damping, model.quadratic_damping]),
        ),
        "W": _relative(np.array([plant.W]), np.array([model.W])),
        "B": _relative(np.array([plant.B]), np.array([model.B])),
        "r_B": _relative(plant.r_B, model.r_B),
    }
    finite = [abs(v) for v in out.values() if not math.isnan(v)]
    out["max_abs"] = max(finite) if len(finite) == len(MISMATCH_KEYS) else math.nan
    return out
