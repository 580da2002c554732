"""Designs: per-run seeds, Monte Carlo draws, grid cells, the scenario and initial state of a run.

Run ``i`` of a study with seed ``s`` draws from
``numpy.random.default_rng(SeedSequence(s, spawn_key=(i,)))``, which is the generator of
``SeedSequence(s).spawn(n)[i]``: its numbers depend on ``(s, i)`` only, never on the
chunking, the worker or the order in which runs are computed. The ``[[vary]]`` random
entries draw in file order from that one generator. Grid entries form a full factorial
design (the last entry varies fastest) and run ``i`` uses cell ``i % n_cells``.
"""

from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import AuvtrackError, ConfigError, describe
from .study import INITIAL_PARAMETERS, Study, VarySpec

__all__ = ["run_seed_sequence", "run_seed", "grid_cells", "RunSample", "sample_run", "scenario_dict",
           "build_scenario", "initial_state", "initial_states", "initial_errors", "saddle_states", "saddle_scenario",
           "SADDLES", "check_design", "parameter_variable"]

#: the three saddle points of tr(K - KQ) on SO(3) (Lemma 1)
SADDLES = (np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]))


def run_seed_sequence(seed: int, i: int) -> np.random.SeedSequence:
    """``SeedSequence(seed).spawn(n)[i]`` without spawning the others."""
    return np.random.SeedSequence(seed, spawn_key=(int(i),))


def run_seed(seed: int, i: int) -> int:
    """The 64-bit seed stored for run ``i``: ``default_rng(run_seed(seed, i))`` is not used
    for the draws (those use the SeedSequence itself) but identifies the stream."""
    return int(run_seed_sequence(seed, i).generate_state(1, np.uint64)[0])


def parameter_variable(name: str) -> str:
    """Store variable holding a varied parameter: ``initial.position -> initial_position``."""
    return name.replace(".", "_")


def grid_cells(study: Study) -> list[dict[str, Any]]:
    """Every grid cell as ``{parameter: value}`` (full factorial, last entry fastest)."""
    axes = []
    for v in study.grid_entries:
        if v.values is not None:
            axes.append([{v.parameter: val} for val in v.values])
        else:
            axes.append([dict(zip(v.parameters, lev)) for lev in v.levels])
    cells = []
    for combo in itertools.product(*axes):
        d: dict[str, Any] = {}
        for part in combo:
            d.update(part)
        cells.append(d)
    return cells


def grid_level_indices(study: Study, cell: int) -> list[int]:
    """The level index of every grid entry for ``cell``."""
    sizes = [len(v.values if v.values is not None else v.levels) for v in study.grid_entries]
    out = []
    for n in reversed(sizes):
        out.append(cell % n)
        cell //= n
    return out[::-1]


def _draw(v: VarySpec, rng: np.random.Generator, vector: bool) -> Any:
    if v.distribution == "haar":
        # Shoemake's method, as geometry.so3.random_rotations: a normalised Gaussian 4-vector is
        # uniform on S^3, hence Haar on SO(3); kept as the quaternion (w >= 0) it is
        q = rng.standard_normal(4)
        q /= math.sqrt(float(q @ q))
        return q if q[0] >= 0 else -q
    vec = vector or any(isinstance(x, tuple) for x in (v.low, v.high, v.mean, v.std))
    size = 3 if vec else None
    if v.distribution == "uniform":
        return rng.uniform(np.asarray(v.low, float), np.asarray(v.high, float), size)
    if v.distribution == "log_uniform":
        return np.exp(rng.uniform(np.log(np.asarray(v.low, float)), np.log(np.asarray(v.high, float)), size))
    if v.distribution == "normal":
        mean = 0.0 if v.mean is None else v.mean
        return rng.normal(np.asarray(mean, float), np.asarray(v.std, float), size)
    raise AssertionError(v.distribution)


@dataclass
class RunSample:
    index: int
    seed: int
    cell: int
    scenario_values: dict[str, Any] = field(default_factory=dict)  # non-initial parameters (grid + random)
    initial_values: dict[str, np.ndarray] = field(default_factory=dict)  # initial.* draws
    random_values: dict[str, Any] = field(default_factory=dict)  # every random draw, for the store

    def config_key(self) -> tuple:
        rnd = tuple((k, np.asarray(v).tobytes()) for k, v in self.random_values.items() if k not in INITIAL_PARAMETERS)
        return (self.cell, rnd)


def sample_run(study: Study, i: int, cells: list[dict] | None = None) -> RunSample:
    cells = grid_cells(study) if cells is None else cells
    ss = run_seed_sequence(study.study.seed, i)
    rng = np.random.default_rng(ss)
    cell = i % len(cells)
    s = RunSample(index=i, seed=int(ss.generate_state(1, np.uint64)[0]), cell=cell,
                  scenario_values=dict(cells[cell]))
    for v in study.random_entries:
        val = _draw(v, rng, v.parameter in INITIAL_PARAMETERS)
        s.random_values[v.parameter] = val
        if v.parameter in INITIAL_PARAMETERS:
            s.initial_values[v.parameter] = np.asarray(val, float)
        else:
            s.scenario_values[v.parameter] = (val, v.apply)
    return s


def _set(d: dict, path: str, value: Any, apply: str = "set", origin: str = "") -> None:
    keys = path.split(".")
    cur = d
    for k in keys[:-1]:
        nxt = cur.get(k)
        if nxt is None:
            nxt = cur[k] = {}
        if not isinstance(nxt, dict):
            raise ConfigError(f"{origin}{path}: {describe(k)} is not a table in the base scenario")
        cur = nxt
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if apply == "scale":
        if keys[-1] not in cur:
            raise ConfigError(f"{origin}{path}: apply = 'scale' needs a value in [base] to scale")
        try:
            base = np.asarray(cur[keys[-1]], float)
            with np.errstate(over="ignore"):  # an overflow to inf is refused by the scenario, naming the key
                value = (base * np.asarray(value, float)).tolist()
        except (TypeError, ValueError) as exc:  # a string, or shapes that do not broadcast
            raise ConfigError(f"{origin}{path}: apply = 'scale' multiplies the base value {describe(cur[keys[-1]])} "
                              f"by {describe(value)}, which fails ({exc}); expected numbers of matching shapes") from None
    cur[keys[-1]] = value


def _applies(study: Study) -> dict[str, str]:
    """``{parameter: apply}`` of every ``[[vary]]`` entry (``"set"`` or ``"scale"``)."""
    return {name: v.apply for v in study.vary for name in ([v.parameter] if v.parameter is not None else v.parameters)}


def scenario_dict(study: Study, sample: RunSample) -> dict:
    """The scenario dict of a run: ``[base]`` with its grid levels and non-initial draws
    applied (``apply = "scale"``: the base value times the level or draw, for grid and random
    entries alike)."""
    d = copy.deepcopy(study.base)
    applies = _applies(study)
    for k, v in sample.scenario_values.items():
        val, apply = v if isinstance(v, tuple) and len(v) == 2 and v[1] in ("set", "scale") else \
            (v, applies.get(k, "set"))
        _set(d, k, val, apply)
    return d


def build_scenario(study: Study, sample: RunSample, origin: str = "study"):
    """The validated Scenario of a run (its grid cell and non-initial draws applied)."""
    from ..sim.scenario import scenario_from_dict

    d = scenario_dict(study, sample)
    try:
        return scenario_from_dict(d, f"{origin}: base (grid cell {sample.cell})", study.folder)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("invalid scenario", "invalid base scenario")) from None


def initial_state(sc, trajectory, values: dict[str, np.ndarray]):
    """The initial VehicleState of a run: the base ``[initial]`` section with the drawn
    ``initial.*`` values replacing its entries (the formula of ``sim.scenario.build_run``)."""
    from ..sim.state import VehicleState

    x = initial_states(sc, trajectory, [values])[0]
    return VehicleState.make(x[0:3], x[3:12].reshape(3, 3), x[12:15], x[15:18])


def _mm(A, B):
    """``A @ B`` for stacks ``(n, 3, 3)`` (or one (3, 3)) written out term by term: every
    entry is ``(a0 b0 + a1 b1) + a2 b2`` whatever the stack's length (a BLAS product of a
    stack may block, and round, differently for another length: a run's numbers must not
    depend on the runs computed with it)."""
    return np.stack([np.stack([A[..., i, 0] * B[..., 0, j] + A[..., i, 1] * B[..., 1, j] + A[..., i, 2] * B[..., 2, j]
                               for j in range(3)], axis=-1) for i in range(3)], axis=-2)


def _mv(A, v):
    """``A @ v`` for stacks ``(n, 3, 3) x (n, 3)`` (either may be unstacked), term by term (see :func:`_mm`)."""
    return np.stack([A[..., i, 0] * v[..., 0] + A[..., i, 1] * v[..., 1] + A[..., i, 2] * v[..., 2]
                     for i in range(3)], axis=-1)


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _column(values: list[dict], key: str, default) -> np.ndarray:
    """``(n, ...)`` of ``values[j][key]`` (the base scenario's ``default`` where not drawn)."""
    d = np.asarray(default, float)
    return np.stack([np.asarray(v[key], float) if key in v else d for v in values]) if values else \
        np.zeros((0, *d.shape))


def initial_states(sc, trajectory, values: list[dict[str, np.ndarray]]) -> np.ndarray:
    """The packed initial states ``(n, 18)`` (:func:`auvtrack.kernels.packing.pack_state`
    layout: ``p_n, R_nb`` row-major, ``nu_b, omega_b``) of ``n`` runs of one scenario from
    their ``initial.*`` draws, computed for all at once (:func:`initial_state` is row 0 of
    one). In frame ``"reference"`` the draws are the initial errors ``(x, Q, v, w)`` of eq.
    (4) at ``t = 0``: ``p = p_r + R_r x``, ``R = R_r Q``, ``nu = v + Q^T nu_r`` with
    ``nu_r = nu_r0 + Omega_r x x`` (errata), ``Omega = w + Q^T Omega_r``. Every entry is
    computed term by term, so a row does not depend on the others."""
    ini = sc.initial
    n = len(values)
    if n and all("initial.attitude" in v for v in values):
        R = _quat_matrix(np.stack([np.asarray(v["initial.attitude"], float) for v in values]))
    else:
        R = np.stack([_quat_matrix(np.asarray(v["initial.attitude"], float)) if "initial.attitude" in v else
                      np.asarray(ini.rotation(), float) for v in values]) if n else np.zeros((0, 3, 3))
    pos = _column(values, "initial.position", ini.position)
    vel = _column(values, "initial.velocity", ini.velocity)
    angvel = np.radians(_column(values, "initial.angular_velocity_deg_s", ini.angular_velocity_deg_s))
    if ini.frame == "world":
        p, Rn, nu, om = pos, R, vel, angvel
    else:
        r0 = trajectory.sample(0.0)
        x, Q = pos, R
        nu_r = np.asarray(r0.nu_r0, float) + _cross(np.asarray(r0.omega_r, float), x)  # errata: nu_r0 + Omega_r x x
        QT = np.swapaxes(Q, -1, -2)
        p = np.asarray(r0.p_n, float) + _mv(np.asarray(r0.R_nr, float), x)
        Rn = _mm(np.asarray(r0.R_nr, float), Q)
        nu = vel + _mv(QT, nu_r)
        om = angvel + _mv(QT, np.asarray(r0.omega_r, float))
    out = np.empty((n, 18))
    out[:, 0:3] = p
    out[:, 3:12] = np.reshape(Rn, (n, 9))
    out[:, 12:15] = nu
    out[:, 15:18] = om
    if not np.all(np.isfinite(out)):
        j = int(np.flatnonzero(~np.all(np.isfinite(out), axis=1))[0])
        raise ConfigError(f"initial: expected finite numbers, got the state {out[j].tolist()} for draws "
                          f"{ {k: np.asarray(v).tolist() for k, v in values[j].items()} }")
    return out


def _quat_matrix(q) -> np.ndarray:
    """Rotation matrix of unit quaternions ``(..., 4)`` (w, x, y, z) -> ``(..., 3, 3)`` (the
    formula of geometry.so3.quat_wxyz_to_matrix, entry by entry)."""
    q = np.asarray(q, float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)],
                    axis=-2)


def initial_errors(trajectory, X: np.ndarray):
    """``(angle_deg (n,), axis (n, 3), |x| (n,))`` of the initial errors of the packed states
    ``X``: the rotation angle and unit axis of ``Q(0) = R_r^T R`` (log map; NaN axis at 0)
    and the position error ``x(0) = R_r^T (p - p_r)``, term by term (see :func:`_mm`)."""
    from ..geometry.so3 import log_so3

    r0 = trajectory.sample(0.0)
    RrT = np.asarray(r0.R_nr, float).T
    n = X.shape[0]
    Q = _mm(RrT, X[:, 3:12].reshape(n, 3, 3))
    w = np.asarray(log_so3(Q), float).reshape(n, 3)
    ang = np.sqrt(w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1] + w[:, 2] * w[:, 2])
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = np.where((ang > 0)[:, None], w / np.where(ang > 0, ang, 1.0)[:, None], np.nan)
    x = _mv(RrT, X[:, 0:3] - np.asarray(r0.p_n, float))
    return np.degrees(ang), axis, np.sqrt(x[:, 0] * x[:, 0] + x[:, 1] * x[:, 1] + x[:, 2] * x[:, 2])


def saddle_states(study: Study, trajectory, cell: int):
    """The three saddle starts of a cell: Q = S exp(delta a^), a random unit axis per saddle
    (``SeedSequence(seed, spawn_key=(1, cell, j))``), zero position and velocity errors."""
    from types import SimpleNamespace

    from ..geometry.so3 import exp_so3
    from ..sim.state import VehicleState

    delta = math.radians(study.saddles.perturbation_deg)
    out = []
    for j, S in enumerate(SADDLES):
        rng = np.random.default_rng(np.random.SeedSequence(study.study.seed, spawn_key=(1, cell, j)))
        a = rng.standard_normal(3)
        a /= np.linalg.norm(a)
        Q = S @ exp_so3(delta * a)
        r0 = trajectory.sample(0.0)
        out.append((VehicleState.make(r0.p_n, r0.R_nr @ Q, Q.T @ r0.nu_r0, Q.T @ r0.omega_r), a, Q))
    return out


def saddle_scenario(study: Study, cell: int, origin: str = "study"):
    """The validated Scenario of the saddle runs of grid ``cell``: the cell's scenario with
    ``[saddles] duration`` (when given) as its ``simulation.duration``, checked as a scenario
    file is (a duration the control period does not divide is refused, naming
    ``saddles.duration``)."""
    from ..sim.scenario import scenario_from_dict

    if study.saddles is None:
        raise ConfigError(f"{origin}: saddles: the study has no [saddles] table")
    sample = RunSample(0, 0, cell, scenario_values=dict(grid_cells(study)[cell]))
    if study.saddles.duration is None:
        return build_scenario(study, sample, origin)
    d = scenario_dict(study, sample)
    d.setdefault("simulation", {})["duration"] = study.saddles.duration
    try:
        return scenario_from_dict(d, "the saddle runs' scenario", study.folder)
    except ConfigError as exc:
        raise ConfigError(_saddle_message(study, cell, exc, origin)) from None


def _saddle_message(study: Study, cell: int, exc: Exception, origin: str) -> str:
    return (f"{origin}: saddles.duration: {study.saddles.duration:g} s does not make a valid saddle run "
            f"(grid cell {cell}): {exc}")


#: the geometric law's keys of ``[controller]``: a rival law reads none of them
GEOMETRIC_KEYS = frozenset({"K", "L_nu", "L_omega", "N", "shaping", "potential", "variant", "printed"})


def _unused_parameter(name: str, controller_type: str) -> bool:
    """Whether a run with ``controller.type = controller_type`` ignores parameter ``name``."""
    from ..sim.scenario import CONTROLLER_TYPES

    keys = name.split(".")
    if keys[0] != "controller" or len(keys) < 2:
        return False
    if keys[1] in GEOMETRIC_KEYS:
        return controller_type != "geometric"
    return keys[1] in CONTROLLER_TYPES and keys[1] != "geometric" and keys[1] != controller_type


def _check_cell_use(study: Study, sc, cell: int, origin: str) -> None:
    """Every varied parameter is read by the runs of ``cell``, and ``[saddles]`` has the
    geometric law to start from (Lemma 1's saddles are its potential's critical points)."""
    kind = sc.controller.type
    for i, v in enumerate(study.vary):
        names = [v.parameter] if v.parameter is not None else list(v.parameters)
        if "controller.type" in names and v.parameters is not None:
            continue  # levels pair each type with its own values; the others' values are placeholders
        for name in names:
            if _unused_parameter(name, kind):
                raise ConfigError(f"{origin}: vary[{i}].parameter: {name} is not used by controller.type = {describe(kind)} "
                                  f"(grid cell {cell}): its runs would all ignore the varied value. Expected a "
                                  f"parameter of that law, or parameters = ['controller.type', '{name}'] with "
                                  f"levels pairing each type with its values")
    if study.saddles is not None and study.saddles.enabled and kind != "geometric":
        i = next((i for i, v in enumerate(study.vary)
                  if "controller.type" in ([v.parameter] if v.parameter is not None else v.parameters)), None)
        where = f"vary[{i}] gives" if i is not None else "has"
        raise ConfigError(f"{origin}: saddles: the saddles of Lemma 1 are critical points of the geometric law's "
                          f"attitude potential; grid cell {cell} {where} controller.type = {describe(kind)}, which has none. "
                          f"Expected controller.type = 'geometric' in every cell or no [saddles] table")


def _bound_samples(study: Study, s0: RunSample):
    """``(key, sample)`` for the ends ``low`` and ``high`` of every uniform and log-uniform
    entry (the others at run 0's draws): every value a run can draw lies between them."""
    for i, v in enumerate(study.vary):
        if v.distribution not in ("uniform", "log_uniform"):
            continue
        vec = v.parameter in INITIAL_PARAMETERS or any(isinstance(x, tuple) for x in (v.low, v.high))
        for end in ("low", "high"):
            val = np.broadcast_to(np.asarray(getattr(v, end), float), (3,)).copy() if vec else \
                float(getattr(v, end))
            s = copy.copy(s0)
            if v.parameter in INITIAL_PARAMETERS:  # also as the [initial] key, so its range is checked
                s.initial_values = {**s0.initial_values, v.parameter: np.asarray(val, float)}
                s.scenario_values = {**s0.scenario_values, v.parameter: (val, "set")}
            else:
                s.scenario_values = {**s0.scenario_values, v.parameter: (val, v.apply)}
            yield f"vary[{i}].{end}", s


def check_design(study: Study, origin: str) -> None:
    """Build every grid cell (with run 0's draws for the random entries, and with each
    uniform or log-uniform entry at its ``low`` and its ``high``) and the saddle runs'
    scenario of every cell, so that an invalid combination, a bound outside a parameter's
    range, a varied parameter the runs ignore or a bad ``saddles.duration`` is reported
    before any run starts."""
    from ..sim.scenario import build_run

    cells = grid_cells(study)
    s0 = sample_run(study, 0, cells)
    for c in range(len(cells)):
        s = RunSample(index=0, seed=s0.seed, cell=c, scenario_values={**cells[c], **{
            k: v for k, v in s0.scenario_values.items() if k not in cells[0]}},
            initial_values=s0.initial_values, random_values=s0.random_values)
        sc = _build_checked(study, s, origin, f"base (grid cell {c})", build_run)
        _check_cell_use(study, sc, c, origin)
        for key, sb in _bound_samples(study, s):
            _build_checked(study, sb, origin, f"{key} (grid cell {c})", build_run)
        if study.saddles is not None and study.saddles.enabled:
            sc_s = saddle_scenario(study, c, origin)
            try:
                run = build_run(sc_s)
                saddle_states(study, run.trajectory, c)
            except AuvtrackError as exc:
                raise ConfigError(_saddle_message(study, c, exc, origin) if study.saddles.duration is not None
                                  else f"{origin}: saddles (grid cell {c}): {exc}") from None


def _build_checked(study: Study, s: RunSample, origin: str, where: str, build_run):
    """The scenario of sample ``s``, its run and initial state built, or a ConfigError naming ``where``."""
    try:
        sc = build_scenario(study, s, origin)
    except ConfigError as exc:
        if where.startswith("base"):
            raise
        raise ConfigError(f"{origin}: {where}: {exc}") from None
    try:
        run = build_run(sc)
        initial_state(sc, run.trajectory, s.initial_values)
    except AuvtrackError as exc:
        raise ConfigError(f"{origin}: {where}: {exc}") from None
    return sc
