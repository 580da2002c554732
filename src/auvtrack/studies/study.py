"""Study files: one TOML file -> a validated :class:`Study` (strict, like scenario files).

Tables: ``[study]`` (name, description, runs, seed, chunk_size, trajectories_every),
``[base]`` (a scenario: the same sections as a scenario file, or ``scenario = "<bundled
name or path>"`` plus optional section overrides), ``[[vary]]`` (one entry per sampled or
gridded parameter) and optional ``[saddles]`` (runs started at the saddle equilibria of
Lemma 1). Every key is checked; a bad key is a :class:`~auvtrack.errors.ConfigError`
naming it (``vary[2].low``, ``base.controller.K``). See ``docs/studies.md``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from os import PathLike
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, model_validator

from ..errors import ConfigError, InputFileError, describe

__all__ = ["Study", "StudyMeta", "VarySpec", "SaddleSpec", "load_study", "parse_study", "study_from_dict",
           "bundled_studies", "bundled_study_path", "INITIAL_PARAMETERS", "MAX_STUDY_BYTES"]

MAX_STUDY_BYTES = 1_000_000

Number = float
Vec = Annotated[tuple[float, float, float], Strict(False)]
NumOrVec = Union[float, Vec]

#: parameters applied straight to the initial state (fast path, no rebuild per run)
INITIAL_PARAMETERS = {"initial.attitude": 4, "initial.position": 3, "initial.velocity": 3,
                      "initial.angular_velocity_deg_s": 3}


#: the largest |z| numpy's ziggurat standard normal returns: its tail draw is
#: r - log(u) / r with r = 3.6541528853610088 and u >= 2**-53, so |z| < 3.66 + 36.8 / 3.65 < 14
NORMAL_Z_MAX = 14.0

#: runs of one study at most (the store is created in ~10 s for 1e8 runs) and per chunk
MAX_RUNS = 100_000_000
MAX_CHUNK_SIZE = 1_000_000


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, strict=True)


class StudyMeta(_Section):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    runs: int | None = Field(default=None, ge=1, le=MAX_RUNS)  # default: the number of grid cells
    seed: int = Field(default=0, ge=0, lt=2**128)  # SeedSequence entropy size (validation.SEED_LIMIT)
    chunk_size: int = Field(default=500, ge=1, le=MAX_CHUNK_SIZE)
    trajectories_every: int = Field(default=0, ge=0)  # keep every n-th recorded row (0: summaries only)
    position_tolerance: float = Field(default=0.05, gt=0, le=1e5)  # m, settling / convergence (POSITION_LIMIT)
    attitude_tolerance_deg: float = Field(default=2.0, gt=0, lt=180)  # an attitude error is at most 180 deg


class VarySpec(_Section):
    """One ``[[vary]]`` entry. ``distribution``: ``haar`` (initial.attitude only),
    ``uniform`` (low, high), ``normal`` (mean, std), ``log_uniform`` (low, high > 0),
    ``grid`` (values; or ``parameters`` + ``levels`` for several keys varied together)."""

    parameter: str | None = None
    parameters: list[str] | None = None
    distribution: Literal["haar", "uniform", "normal", "log_uniform", "grid"]
    low: NumOrVec | None = None
    high: NumOrVec | None = None
    mean: NumOrVec | None = None
    std: NumOrVec | None = None
    values: list[Any] | None = None
    levels: list[list[Any]] | None = None
    apply: Literal["set", "scale"] = "set"  # scale: multiply the base value by the draw


class SaddleSpec(_Section):
    """Runs started at rest at Q = diag(1,-1,-1), diag(-1,1,-1), diag(-1,-1,1) (Lemma 1),
    rotated by ``perturbation_deg`` about a random axis, once per grid cell."""

    enabled: bool = True
    perturbation_deg: float = Field(default=1e-3, gt=0, le=10)
    duration: float | None = Field(default=None, gt=0)  # default: the base scenario's


class Study(_Section):
    study: StudyMeta
    base: dict[str, Any]
    vary: list[VarySpec] = Field(default_factory=list)
    saddles: SaddleSpec | None = None
    folder: str = Field(default=".", exclude=True)
    text: str = Field(default="", exclude=True)

    # -- derived -------------------------------------------------------------------
    @property
    def n_runs(self) -> int:
        return self.study.runs if self.study.runs is not None else self.grid_size

    @property
    def grid_entries(self) -> list[VarySpec]:
        return [v for v in self.vary if v.distribution == "grid"]

    @property
    def random_entries(self) -> list[VarySpec]:
        return [v for v in self.vary if v.distribution != "grid"]

    @property
    def grid_size(self) -> int:
        n = 1
        for v in self.grid_entries:
            n *= len(v.values if v.values is not None else v.levels)
        return n

    def with_overrides(self, runs: int | None = None, chunk_size: int | None = None) -> "Study":
        from ..validation import as_int

        upd = {}
        if runs is not None:  # the schema's limits (the CLI names them --runs, --chunk-size)
            upd["runs"] = as_int("runs", runs, minimum=1, maximum=MAX_RUNS)
        if chunk_size is not None:
            upd["chunk_size"] = as_int("chunk_size", chunk_size, minimum=1, maximum=MAX_CHUNK_SIZE)
        if not upd:
            return self
        try:
            meta = StudyMeta.model_validate({**self.study.model_dump(exclude_unset=False), **upd})
        except ValidationError as exc:
            raise ConfigError(_format(exc, "study")) from None
        return self.model_copy(update={"study": meta})

    def fingerprint(self, include_chunking: bool = True) -> str:
        """A hash of everything that determines the numbers (and, by default, the store layout)."""
        from ..validation import as_bool

        include_chunking = as_bool("include_chunking", include_chunking)
        meta = self.study.model_dump()
        meta.pop("description")
        if not include_chunking:
            meta.pop("chunk_size")
        blob = json.dumps({"study": meta, "runs": self.n_runs, "base": self.base,
                           "vary": [v.model_dump() for v in self.vary],
                           "saddles": self.saddles.model_dump() if self.saddles else None},
                          sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


# -- validation --------------------------------------------------------------------------

def _kind(parameter: str) -> str:
    return "initial" if parameter in INITIAL_PARAMETERS else "scenario"


def _check_entry(i: int, v: VarySpec, sc_dict: dict) -> None:
    key = f"vary[{i}]"
    names = ([v.parameter] if v.parameter is not None else []) + list(v.parameters or [])
    if v.parameter is not None and v.parameters is not None:
        raise ConfigError(f"{key}.parameters: give parameter or parameters, not both")
    if not names:
        raise ConfigError(f"{key}.parameter: missing required key")
    if v.parameters is not None and v.distribution != "grid":
        raise ConfigError(f"{key}.parameters: several parameters only with distribution = 'grid' (levels)")
    for name in names:
        if not isinstance(name, str) or name.count(".") < 1 or not all(name.split(".")):
            raise ConfigError(f"{key}.parameter: expected a dotted scenario key such as 'initial.position', "
                              f"got {describe(name)}")
        sec = name.split(".")[0]
        if sec in ("scenario", "output"):
            raise ConfigError(f"{key}.parameter: {describe(name)} cannot be varied")
        if name == "initial.attitude":
            if v.distribution not in ("haar",):
                raise ConfigError(f"{key}.distribution: initial.attitude takes distribution = 'haar'")
        elif v.distribution == "haar":
            raise ConfigError(f"{key}.distribution: 'haar' is only for parameter = 'initial.attitude', got {describe(name)}")
        elif name in INITIAL_PARAMETERS and v.distribution == "grid":
            raise ConfigError(f"{key}.distribution: {name} takes a random distribution (uniform, normal), "
                              f"not a grid")
        if name in ("initial.attitude_rpy_deg", "initial.quaternion_wxyz", "initial.frame"):
            raise ConfigError(f"{key}.parameter: use 'initial.attitude' (haar) or set {name} in [base]")
        if v.apply == "scale" and name in INITIAL_PARAMETERS:
            raise ConfigError(f"{key}.apply: 'scale' is not used with {name}")
    need = {"haar": set(), "uniform": {"low", "high"}, "normal": {"std"}, "log_uniform": {"low", "high"},
            "grid": {"levels"} if v.parameters is not None else {"values"}}[v.distribution]
    allowed = need | ({"mean"} if v.distribution == "normal" else set()) | {"apply"}
    given = {k for k in ("low", "high", "mean", "std", "values", "levels", "apply") if k in v.model_fields_set}
    for k in sorted(need - given):
        raise ConfigError(f"{key}.{k}: missing required key (distribution = {describe(v.distribution)})")
    for k in sorted(given - allowed):
        raise ConfigError(f"{key}.{k}: not used with distribution = {describe(v.distribution)}; keys used: {sorted(need)}")
    if v.distribution == "log_uniform":
        lows = v.low if isinstance(v.low, tuple) else (v.low,)
        if min(lows) <= 0:
            raise ConfigError(f"{key}.low: expected > 0 for log_uniform, got {describe(v.low)}")
    if v.distribution in ("uniform", "log_uniform"):
        lo = v.low if isinstance(v.low, tuple) else (v.low,) * 3
        hi = v.high if isinstance(v.high, tuple) else (v.high,) * 3
        if any(h < l for l, h in zip(lo, hi)):
            raise ConfigError(f"{key}.high: expected >= low, got low {describe(v.low)}, high {describe(v.high)}")
        if any(not math.isfinite(h - l) for l, h in zip(lo, hi)):  # numpy's uniform draws low + (high - low) u
            raise ConfigError(f"{key}.high: high - low overflows (low {describe(v.low)}, high {describe(v.high)}); "
                              f"expected a finite range")
    if v.distribution == "normal":
        stds = v.std if isinstance(v.std, tuple) else (v.std,)
        if min(stds) < 0:
            raise ConfigError(f"{key}.std: expected >= 0, got {describe(v.std)}")
        mean = (0.0,) * 3 if v.mean is None else v.mean if isinstance(v.mean, tuple) else (v.mean,) * 3
        sd = v.std if isinstance(v.std, tuple) else (v.std,) * 3
        if any(not math.isfinite(abs(m) + NORMAL_Z_MAX * s) for m, s in zip(mean, sd)):
            raise ConfigError(f"{key}.std: a draw mean + std z (|z| up to {NORMAL_Z_MAX:g}) overflows for mean "
                              f"{describe(v.mean if v.mean is not None else 0.0)}, std {describe(v.std)}; expected "
                              f"|mean| + {NORMAL_Z_MAX:g} std to be a finite number")
    if v.distribution == "grid":
        vals = v.values if v.values is not None else v.levels
        what = "values" if v.values is not None else "levels"
        if not vals:
            raise ConfigError(f"{key}.{what}: expected a non-empty list")
        seen = [repr(x) for x in vals]
        dup = next((j for j, x in enumerate(seen) if x in seen[:j]), None)
        if dup is not None:  # two identical cells, run and reported twice
            raise ConfigError(f"{key}.{what}[{dup}]: {describe(vals[dup])} is given twice; expected distinct levels")
        if v.levels is not None:
            for j, lev in enumerate(v.levels):
                if len(lev) != len(v.parameters):
                    raise ConfigError(f"{key}.levels[{j}]: expected {len(v.parameters)} values (one per parameter "
                                      f"{v.parameters}), got {len(lev)}")


def _numeric(x: Any) -> bool:
    """A number or a (nested) list of numbers, not a boolean or a string."""
    if isinstance(x, (list, tuple)):
        return len(x) > 0 and all(_numeric(e) for e in x)
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _check_scale(key: str, v: VarySpec, base: dict) -> None:
    """``apply = "scale"`` multiplies a numeric ``[base]`` value by the draw or grid level:
    the base value must be given and numeric, and so must every grid level."""
    if v.apply != "scale":
        return
    names = [v.parameter] if v.parameter is not None else list(v.parameters)
    for pi, name in enumerate(names):
        cur: Any = base
        for k in name.split("."):
            cur = cur.get(k) if isinstance(cur, dict) else None
        if cur is None:
            raise ConfigError(f"{key}.apply: 'scale' multiplies the base value of {name}, but [base] gives none; "
                              f"expected {name} in [base] or apply = 'set'")
        if not _numeric(cur):
            raise ConfigError(f"{key}.apply: 'scale' needs a numeric parameter; {name} is {describe(cur)} in [base]")
        shape = _shape(cur)
        if v.values is not None:
            levels = [(f"values[{j}]", val) for j, val in enumerate(v.values)]
        elif v.levels is not None:
            levels = [(f"levels[{j}][{pi}]", lev[pi]) for j, lev in enumerate(v.levels) if len(lev) == len(names)]
        else:  # a draw: a number, or a 3-vector with vector bounds
            levels = [(k, getattr(v, k)) for k in ("low", "high", "mean", "std") if getattr(v, k) is not None]
        for where, val in levels:
            if not _numeric(val):
                raise ConfigError(f"{key}.{where}: apply = 'scale' multiplies {name} by this level; expected a "
                                  f"number (or a list of numbers), got {describe(val)}")
            if shape is not None and _shape(val) is not None:
                try:
                    np.broadcast_shapes(shape, _shape(val))
                    continue
                except ValueError:
                    pass
            raise ConfigError(f"{key}.{where}: apply = 'scale' multiplies {name} = {describe(cur)} (shape {shape}) "
                              f"by {describe(val)}; expected a factor of a shape that broadcasts to it")


def _shape(x: Any) -> tuple[int, ...] | None:
    """The array shape of a number or a nested list, None when ragged."""
    try:
        return np.shape(np.asarray(x, float))
    except (TypeError, ValueError):
        return None


def study_from_dict(data: dict, origin: str = "<study>", folder: str | Path = ".", text: str = "") -> Study:
    """Validate parsed study tables; the base scenario and every grid level are checked
    (as scenario files are) before anything runs."""
    if not isinstance(data, dict):
        raise ConfigError(f"{origin}: expected the study's tables as a dict, got {type(data).__name__}")
    for reserved in ("folder", "text"):
        if reserved in data:
            raise ConfigError(f"{origin}: {reserved}: unknown key")
    from ..errors import InputFileError
    from ..io.files import as_path

    as_path("folder", folder, error=InputFileError, kind="folder")  # not NaN, None or bytes (str() of anything)
    try:
        st = Study.model_validate({**data, "folder": str(folder), "text": text})
    except ValidationError as exc:
        raise ConfigError(_format(exc, origin)) from None
    if "output" in st.base:  # set and then ignored: a sweep writes its store, never a run's files
        raise ConfigError(f"{origin}: base.output: a study writes only its store (sweep -o FOLDER); "
                          f"expected no [base.output] table")
    base = resolve_base(st.base, st.folder, origin)
    st = st.model_copy(update={"base": base})
    controller = base.get("controller", {}).get("type", "geometric") if isinstance(base.get("controller"), dict) else None
    if st.saddles is not None and st.saddles.enabled and controller not in (None, "geometric"):
        raise ConfigError(f"{origin}: saddles: the saddles of Lemma 1 are critical points of the geometric law's "
                          f"attitude potential; base.controller.type = {describe(controller)} has none. Expected "
                          f"controller.type = 'geometric' or no [saddles] table")
    seen = set()
    for i, v in enumerate(st.vary):
        _check_entry(i, v, base)
        _check_scale(f"{origin}: vary[{i}]", v, base)
        for name in ([v.parameter] if v.parameter else v.parameters):
            if name in seen:
                raise ConfigError(f"{origin}: vary[{i}].parameter: {describe(name)} is varied twice")
            seen.add(name)
    if st.study.runs is None and st.random_entries:
        raise ConfigError(f"{origin}: study.runs: missing required key (the study has random [[vary]] entries)")
    # every grid cell and one random draw must make a valid scenario
    from .sampling import check_design

    check_design(st, origin)
    return st


def resolve_base(base: dict, folder: str, origin: str) -> dict:
    """The ``[base]`` table as a complete scenario dict: ``scenario = "<name or path>"`` is
    loaded and the other sections of ``[base]`` are merged over it (table by table)."""
    base = copy.deepcopy(base)
    ref = base.pop("scenario", None)
    if isinstance(ref, dict):  # a full scenario: [base.scenario] is the scenario's own [scenario] table
        base["scenario"] = ref
        ref = None
    if ref is not None:
        if not isinstance(ref, str):
            raise ConfigError(f"{origin}: base.scenario: expected a bundled scenario name or a path, got {describe(ref)}")
        from ..sim.scenario import bundled_scenario_path, bundled_scenarios

        p = Path(ref)
        if not p.is_absolute():
            p = Path(folder) / p
        if not p.exists() and not Path(ref).suffix and "/" not in ref:
            p = bundled_scenario_path(ref, must_exist=False)
            if not p.is_file():
                raise InputFileError(f"{origin}: base.scenario {describe(ref)}: no such file and no bundled scenario of that "
                                     f"name (bundled: {bundled_scenarios()})")
        from ..io.files import MAX_SCENARIO_BYTES, parse_toml, read_text

        loaded = parse_toml(read_text(p, "base.scenario", MAX_SCENARIO_BYTES), f"{origin}: base.scenario {str(p)!r}")
        for k, v in base.items():
            if isinstance(v, dict) and isinstance(loaded.get(k), dict):
                loaded[k] = {**loaded[k], **v}
            else:
                loaded[k] = v
        base = loaded
    base.setdefault("scenario", {"name": "base"})
    return base


def _format(exc: ValidationError, origin: str) -> str:
    lines = []
    for err in exc.errors():
        parts = []
        for p in err["loc"]:
            if isinstance(p, int) and parts:
                parts[-1] = f"{parts[-1]}[{p}]"
            elif p in ("float", "tuple[float, float, float]", "list[any]", "str", "int") or "[" in str(p):
                continue
            else:
                parts.append(str(p))
        key = ".".join(parts)
        if err["type"] == "extra_forbidden":
            lines.append(f"{key}: unknown key")
        elif err["type"] == "missing":
            lines.append(f"{key}: missing required key")
        else:
            lines.append(f"{key}: {err['msg']} (got {describe(err.get('input'))})")
    seen = list(dict.fromkeys(lines))  # in order, once each: a list's `in` had been quadratic (170,000 levels)
    if len(seen) > _MAX_LISTED:
        seen = seen[:_MAX_LISTED] + [f"... and {len(seen) - _MAX_LISTED} more"]
    return f"{origin}: invalid study:\n  " + "\n  ".join(seen)


#: most problems a study's message lists (10,000 invalid levels had printed 10,001 lines)
_MAX_LISTED = 20


def parse_study(text: str, origin: str = "<study>", folder: str | Path = ".") -> Study:
    if not isinstance(text, str):
        raise ConfigError(f"{origin}: expected the study as TOML text (str), got {type(text).__name__}")
    if len(text) > MAX_STUDY_BYTES:
        raise ConfigError(f"{origin}: {len(text)} characters, more than the limit of {MAX_STUDY_BYTES}")
    from ..io.files import parse_toml

    return study_from_dict(parse_toml(text, origin), origin, folder, text)


def bundled_studies() -> list[str]:
    from importlib import resources

    folder = resources.files("auvtrack.studies") / "bundled"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def bundled_study_path(name: str) -> Path:
    from importlib import resources

    return Path(str(resources.files("auvtrack.studies") / "bundled" / f"{name}.toml"))


def load_study(path: str | PathLike) -> Study:
    """Read and validate a study file, or a bundled study by name (``almost_global``)."""
    from ..io.files import as_path, read_text

    if not isinstance(path, (str, PathLike)) or str(path) == "":
        raise ConfigError(f"study: expected a file path or a bundled study name, got {describe(path)} "
                          f"(bundled: {bundled_studies()})")
    # a str, or a PathLike giving one (not bytes or an int); NUL, too long: before p.exists() raises
    p = as_path("study", path, error=InputFileError)
    if not p.exists() and not p.suffix and "/" not in str(p):
        cand = bundled_study_path(str(p))
        if not cand.is_file():
            raise InputFileError(f"study {describe(str(p))}: no such file and no bundled study of that name "
                                 f"(bundled: {bundled_studies()})")
        p = cand
    text = read_text(p, "study", MAX_STUDY_BYTES)
    return parse_study(text, str(p), p.parent)
