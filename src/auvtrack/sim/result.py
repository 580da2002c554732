"""The typed result of a simulation and its summary."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterable, Iterator, Mapping

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentTypeError, ConfigError, DimensionError, ParameterError, describe, int_digits
from ..geometry import rotation_angle
from ..models.frozen_mapping import FrozenMapping
from ..validation import as_bool, as_float, as_int, as_text, is_iterable, real_array, set_field
from ..schema import RESULT_VARIABLES, RUN_VARIABLES, sample_shape
from ..conventions import NOT_NUMBERS

__all__ = ["SimulationResult", "TrackingSummary", "ThrusterUse", "RunInfo", "DeclaredBound", "ARRAY_FIELDS",
           "SummaryAccumulator", "run_metadata", "PIECE_KEYS", "WALL_TIME_KEYS", "STATUSES", "check_metadata",
           "RUN_INFO_KEYS"]

#: the statuses of a result: a run's ("completed", "diverged") and of a streamed piece before the last ("running")
STATUSES = ("completed", "diverged", "running")

#: name -> (unit, frame, description) of every array over time (from :mod:`auvtrack.schema`)
ARRAY_FIELDS: dict[str, tuple[str, str, str]] = {k: (v.unit, v.frame, v.description) for k, v in RESULT_VARIABLES.items()}

# the critical points of tr(K - KQ) other than I (Lemma 1): rotations by pi about e1, e2, e3
_SADDLES = {"diag(1,-1,-1)": np.diag([1.0, -1.0, -1.0]), "diag(-1,1,-1)": np.diag([-1.0, 1.0, -1.0]),
            "diag(-1,-1,1)": np.diag([-1.0, -1.0, 1.0])}


@dataclass(frozen=True)
class DeclaredBound:
    """A disturbance model's own statement of its bound, as recorded for a run.

    Attributes
    ----------
    source : str
        Which component declared it: ``"disturbance"`` (the wrench, eq. 15) or
        ``"current"``.
    text : str
        The model's ``declared_bound()``, e.g. ``"|v_c| <= 0.5 m/s"``.
    """

    source: str
    text: str

    def __post_init__(self) -> None:
        if self.source not in _BOUND_KEYS:
            raise ConfigError(f"DeclaredBound.source: expected one of {sorted(_BOUND_KEYS)}, got {describe(self.source)}")
        if not isinstance(self.text, str):
            raise ArgumentTypeError(f"DeclaredBound.text: expected text, got {describe(self.text)}")


class UnknownVariableError(ConfigError, AttributeError):
    """A keyword of :meth:`SimulationResult.replace` that names no result variable."""


#: metadata key of each DeclaredBound source (the serialised form in result files)
_BOUND_KEYS = {"disturbance": "disturbance_bound", "current": "current_bound"}

#: the metadata keys of :class:`RunInfo` (``to_metadata``): numbers, the rest text
_INFO_NUMBERS = ("dt", "control_rate_hz", "duration", "wall_time_s")
RUN_INFO_KEYS = ("auvtrack_version", "vehicle", "controller_model", "controller", "actuators", "trajectory",
                 "compensator", "measurement_noise", "control_mode", *_INFO_NUMBERS, *_BOUND_KEYS.values())
_INT64 = 2 ** 63


def check_metadata(owner: str, metadata: Any) -> dict[str, Any]:
    """``metadata`` as a dict that a results file stores and gives back exactly.

    Keys are non-empty strings without NUL; values are None, bool, int (within int64), float
    or str (without NUL), numpy scalars as their Python numbers. :class:`RunInfo`'s keys
    (:data:`RUN_INFO_KEYS`) hold text, except ``dt``, ``control_rate_hz``, ``duration`` and
    ``wall_time_s``, which are real numbers (NaN: not known). Anything else (an array, bytes,
    a list, a bool where a number is meant) is a :class:`~auvtrack.errors.ConfigError`
    naming ``<owner>: metadata[<key>]``: it used to be stored as its ``str()`` and read back
    as a different value.
    """
    if metadata is None:
        return {}
    if not isinstance(metadata, Mapping):
        raise ArgumentTypeError(f"{owner}: metadata: expected a mapping of names to values, got {describe(metadata)}")
    out: dict[str, Any] = {}
    for key, value in metadata.items():
        if not isinstance(key, str) or not key or "\0" in key:
            raise ConfigError(f"{owner}: metadata: expected non-empty text keys, got the key {describe(key)}")
        where = f"{owner}: metadata[{key!r}]"
        if isinstance(value, np.generic) and value.dtype.kind in "biuf":
            value = value.item()
        if key in _INFO_NUMBERS:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{where}: expected a number, got {describe(value)}")
            try:
                value = float(value)
            except OverflowError:  # dt = 10**400
                raise ParameterError(f"{where}: expected a number within the float range, got an integer of "
                                     f"{int_digits(value)} digits") from None
            if value < 0.0:
                raise ParameterError(f"{where}: expected a non-negative number (or NaN: not known), got {describe(value)}")
        elif key in RUN_INFO_KEYS:
            if not isinstance(value, str):
                raise ConfigError(f"{where}: expected text, got {describe(value)}")
        if value is not None and not isinstance(value, (bool, int, float, str)):
            raise ConfigError(f"{where}: expected None, a bool, a number or text (what a results file stores), "
                              f"got {describe(value)}")
        if isinstance(value, int) and not isinstance(value, bool) and not -_INT64 <= value < _INT64:
            raise ParameterError(f"{where}: expected an integer within int64 (what a results file stores), "
                                 f"got {describe(value)}")
        if isinstance(value, str) and "\0" in value:
            raise ConfigError(f"{where}: expected text without NUL characters (netCDF drops them)")
        for text in (key, value) if isinstance(value, str) else (key,):
            try:
                text.encode("utf-8")
            except UnicodeEncodeError:  # a lone surrogate: refused only when saved, by a codec, unnamed
                raise ConfigError(f"{where}: expected text in UTF-8 (what a results file stores), got "
                                  f"{describe(text)}") from None
        out[key] = value
    return out


@dataclass(frozen=True)
class RunInfo:
    """What ran: the facts of one simulation that the summary and the CLI report.

    Built by :func:`~auvtrack.sim.simulate` from the components themselves; written to
    result files as metadata strings (:meth:`to_metadata`, the keys files always had) and
    rebuilt from them when a file is loaded (:meth:`from_metadata`).

    Attributes
    ----------
    vehicle, controller_model : str
        Keys of the plant's and of the controller's :class:`~auvtrack.models.VehicleParams`.
    controller, actuators, trajectory : str
        The components' ``describe()``.
    compensator, measurement_noise : str
        Their ``describe()`` / ``declared_bound()``, or ``"none"``.
    control_mode : str
        ``"zero-order hold"`` or ``"continuous"``.
    control_rate_hz : float
        Controller sample rate [Hz]; 0 in continuous mode.
    dt, duration, wall_time_s : float
        Integration step, simulated time and wall-clock time of the run [s].
    bounds : tuple of DeclaredBound
        The declared bounds of the disturbance and the current (only those declared).
    auvtrack_version : str
    """

    vehicle: str = ""
    controller_model: str = ""
    controller: str = ""
    actuators: str = ""
    trajectory: str = ""
    compensator: str = "none"
    measurement_noise: str = "none"
    control_mode: str = ""
    control_rate_hz: float = 0.0
    dt: float = float("nan")
    duration: float = float("nan")
    wall_time_s: float = float("nan")
    bounds: tuple[DeclaredBound, ...] = ()
    auvtrack_version: str = ""

    def __post_init__(self) -> None:
        """Text fields are text, the numbers real (NaN: not known), ``bounds`` DeclaredBounds."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "bounds":
                if isinstance(v, (str, bytes)) or not isinstance(v, (tuple, list)) or \
                        not all(isinstance(b, DeclaredBound) for b in v):
                    raise ArgumentTypeError(f"RunInfo.bounds: expected a tuple of DeclaredBound, got {describe(v)}")
                object.__setattr__(self, "bounds", tuple(v))
            elif f.name in _INFO_NUMBERS:
                if isinstance(v, NOT_NUMBERS) or not isinstance(v, (int, float, np.integer, np.floating)):
                    raise ArgumentTypeError(f"RunInfo.{f.name}: expected a number, got {describe(v)}")
                if isinstance(v, int) and abs(v) >= 2 ** 1024:  # float(10**400): a bare OverflowError
                    raise ArgumentTypeError(f"RunInfo.{f.name}: expected a number in the float range, got an integer "
                                            f"of {int_digits(v)} digits")
                object.__setattr__(self, f.name, float(v))
            elif not isinstance(v, str):
                raise ArgumentTypeError(f"RunInfo.{f.name}: expected text, got {describe(v)}")

    @property
    def compensated(self) -> bool:
        """True when a compensator ran."""
        return self.compensator != "none"

    @property
    def has_disturbances(self) -> bool:
        """True when a compensator ran or a disturbance or current declared a bound."""
        return self.compensated or bool(self.bounds)

    def bound_text(self) -> str:
        """The declared bounds joined by ``"; "`` ("" when none)."""
        return "; ".join(b.text for b in self.bounds)

    def to_metadata(self) -> dict[str, Any]:
        """The serialised form: the metadata keys result files have always had."""
        meta: dict[str, Any] = {
            "auvtrack_version": self.auvtrack_version,
            "vehicle": self.vehicle,
            "controller_model": self.controller_model,
            "controller": self.controller,
            "actuators": self.actuators,
            "trajectory": self.trajectory,
            "dt": self.dt,
            "control_rate_hz": self.control_rate_hz,
            "control_mode": self.control_mode,
            "duration": self.duration,
            "wall_time_s": self.wall_time_s,
            "compensator": self.compensator,
        }
        texts = {b.source: b.text for b in self.bounds}
        for source, key in _BOUND_KEYS.items():
            meta[key] = texts.get(source, "")
        meta["measurement_noise"] = self.measurement_noise
        return meta

    @classmethod
    def from_metadata(cls, meta: Mapping[str, Any]) -> "RunInfo":
        """Rebuild the record from a result's metadata (missing keys take the defaults,
        so files written before a key existed still load)."""
        if not isinstance(meta, Mapping):
            raise ArgumentTypeError(f"RunInfo.from_metadata: meta: expected a mapping of names to values, "
                                    f"got {describe(meta)}")
        def text(key: str, default: str = "") -> str:
            v = meta.get(key, default)
            return default if v is None else str(v)

        def number(key: str, default: float) -> float:
            try:
                return float(meta.get(key, default))
            except (TypeError, ValueError):
                return default

        bounds = tuple(DeclaredBound(source, text(key)) for source, key in _BOUND_KEYS.items() if text(key))
        nan = float("nan")
        return cls(vehicle=text("vehicle"), controller_model=text("controller_model"), controller=text("controller"),
                   actuators=text("actuators"), trajectory=text("trajectory"),
                   compensator=text("compensator", "none") or "none",
                   measurement_noise=text("measurement_noise", "none") or "none",
                   control_mode=text("control_mode"), control_rate_hz=number("control_rate_hz", 0.0),
                   dt=number("dt", nan), duration=number("duration", nan), wall_time_s=number("wall_time_s", nan),
                   bounds=bounds, auvtrack_version=text("auvtrack_version"))


@dataclass(frozen=True)
class ThrusterUse:
    """Thruster use over a run: peak command against each limit and time saturated."""

    names: tuple[str, ...]
    peak_forward: tuple[float, ...]  # N, max thrust of each thruster (>= 0 part)
    peak_reverse: tuple[float, ...]  # N, min thrust of each thruster (<= 0 part)
    thrust_max: tuple[float, ...]
    thrust_min: tuple[float, ...]
    saturated_fraction: float  # fraction of samples where the demand was out of reach
    peak_use: float  # max over thrusters of |thrust| / |limit on that side| (1 = at the limit)

    def __post_init__(self) -> None:
        """``names`` text; the per-thruster tuples one real number per name; the fraction in
        [0, 1] and the peak use >= 0 (NaN: an empty run)."""
        if isinstance(self.names, (str, bytes)) or not isinstance(self.names, (tuple, list)) or \
                not all(isinstance(n, str) for n in self.names):
            raise ArgumentTypeError(f"ThrusterUse.names: expected a tuple of thruster names, got {describe(self.names)}")
        object.__setattr__(self, "names", tuple(self.names))
        for name in ("peak_forward", "peak_reverse", "thrust_max", "thrust_min"):
            try:
                vals = real_array(getattr(self, name))
            except TypeError:
                vals = None
            if vals is None or vals.shape != (len(self.names),):
                raise ConfigError(f"ThrusterUse.{name}: expected {len(self.names)} real numbers (one per thruster), "
                                  f"got {describe(getattr(self, name))}")
            object.__setattr__(self, name, tuple(float(v) for v in vals))
        for name, hi in (("saturated_fraction", 1.0), ("peak_use", math.inf)):
            v = getattr(self, name)
            if isinstance(v, NOT_NUMBERS) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ArgumentTypeError(f"ThrusterUse.{name}: expected a number, got {describe(v)}")
            if not (0.0 <= v <= hi or v != v):
                raise ParameterError(f"ThrusterUse.{name}: expected a number in [0, {hi:g}] (or NaN), got {describe(v)}")
            object.__setattr__(self, name, float(v))

    @property
    def demand_exceeded(self) -> bool:
        """True when the demanded wrench was outside the thrusters' reach at some sample."""
        return self.saturated_fraction > 0.0


#: the error and effort measures of a TrackingSummary: real numbers >= 0, or NaN when not recorded
_SUMMARY_MEASURES = ("final_position_error", "rms_position_error", "peak_position_error", "final_attitude_error_deg",
                     "rms_attitude_error_deg", "peak_attitude_error_deg", "peak_force", "peak_torque",
                     "final_force_comp_error", "peak_force_comp_error", "final_torque_comp_error",
                     "peak_torque_comp_error", "peak_force_demand", "peak_torque_demand")


def _summary_number(name: str, value: Any, *, nonnegative: bool = False) -> float:
    """A field of TrackingSummary as a float: a real number (not a bool, a string or None),
    NaN or +inf allowed (no samples, a diverged run), with ``nonnegative`` not below 0."""
    if isinstance(value, NOT_NUMBERS) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ArgumentTypeError(f"TrackingSummary.{name}: expected a real number, got {describe(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise ParameterError(f"TrackingSummary.{name}: expected a real number in the float range, got an integer "
                             f"beyond it") from None
    if nonnegative and x < 0.0:  # NaN passes: not recorded
        raise ParameterError(f"TrackingSummary.{name}: expected a number >= 0 (or NaN when not recorded), got "
                             f"{describe(value)}")
    return x


@dataclass(frozen=True)
class TrackingSummary:
    """Scalar figures of merit of a run (SI; attitude in degrees for reading)."""

    final_position_error: float  # m
    rms_position_error: float  # m
    peak_position_error: float  # m
    final_attitude_error_deg: float
    rms_attitude_error_deg: float
    peak_attitude_error_deg: float
    settling_time: float | None  # s; first time after which both errors stay within tolerance
    position_tolerance: float  # m
    attitude_tolerance_deg: float
    peak_force: float  # N, max |phi_c| applied
    peak_torque: float  # N m, max |tau_c| applied
    V_initial: float
    V_final: float
    max_V_increase: float  # largest V[k+1] - V[k] (<= 0 up to rounding when V is non-increasing)
    status: str
    final_force_comp_error: float = 0.0  # N, |phi_u - phi_u^c| at the end
    peak_force_comp_error: float = 0.0
    final_torque_comp_error: float = 0.0  # N m
    peak_torque_comp_error: float = 0.0
    declared_bounds: tuple[DeclaredBound, ...] = ()  # the disturbance models' own statements of their bounds
    peak_bound_ratio: float | None = None  # max size / bound over the run (> 1: violated)
    bound_held: bool | None = None
    compensator: str = "none"
    peak_force_demand: float = 0.0  # N, max |demanded force|
    peak_torque_demand: float = 0.0  # N m
    thrusters: ThrusterUse | None = None  # None: ideal actuation
    critical_point: str | None = None  # a saddle of Lemma 1 (other than I) where the run ended at rest
    n_samples: int = 0

    def __post_init__(self) -> None:
        """Check the fields (ArgumentTypeError / ConfigError / ParameterError naming
        ``TrackingSummary.<field>``): the error measures are real numbers ``>= 0`` or NaN
        (no samples, or a diverged run), the tolerances positive finite numbers, the
        settling time None or a finite number, ``V`` real (NaN when not recorded)."""
        for name in _SUMMARY_MEASURES:
            set_field(self, name, _summary_number(name, getattr(self, name), nonnegative=True))
        for name in ("V_initial", "V_final", "max_V_increase"):
            set_field(self, name, _summary_number(name, getattr(self, name)))
        for name in ("position_tolerance", "attitude_tolerance_deg"):
            set_field(self, name, as_float(f"TrackingSummary.{name}", getattr(self, name), positive=True))
        if self.settling_time is not None:
            set_field(self, "settling_time", as_float("TrackingSummary.settling_time", self.settling_time))
        if not isinstance(self.status, str) or self.status not in STATUSES:
            raise ConfigError(f"TrackingSummary.status: expected one of {STATUSES}, got {describe(self.status)}")
        if not isinstance(self.declared_bounds, (tuple, list)) or not all(
                isinstance(b, DeclaredBound) for b in self.declared_bounds):
            raise ArgumentTypeError(f"TrackingSummary.declared_bounds: expected a tuple of DeclaredBound, got "
                                    f"{describe(self.declared_bounds)}")
        set_field(self, "declared_bounds", tuple(self.declared_bounds))
        if self.peak_bound_ratio is not None:
            set_field(self, "peak_bound_ratio", as_float("TrackingSummary.peak_bound_ratio", self.peak_bound_ratio,
                                                         nonnegative=True))
        if self.bound_held is not None:
            set_field(self, "bound_held", as_bool("TrackingSummary.bound_held", self.bound_held))
        if (self.bound_held is None) != (self.peak_bound_ratio is None):
            raise ConfigError(f"TrackingSummary.bound_held: expected None exactly when peak_bound_ratio is None, got "
                              f"bound_held={describe(self.bound_held)}, peak_bound_ratio={describe(self.peak_bound_ratio)}")
        as_text("TrackingSummary.compensator", self.compensator)
        if self.thrusters is not None and not isinstance(self.thrusters, ThrusterUse):
            raise ArgumentTypeError(f"TrackingSummary.thrusters: expected a ThrusterUse or None (ideal actuation), "
                                    f"got {describe(self.thrusters)}")
        if self.critical_point is not None and self.critical_point not in _SADDLES:
            raise ConfigError(f"TrackingSummary.critical_point: expected None or one of {tuple(_SADDLES)}, got "
                              f"{describe(self.critical_point)}")
        set_field(self, "n_samples", as_int("TrackingSummary.n_samples", self.n_samples, minimum=0))

    @property
    def declared_bound(self) -> str:
        """The declared bounds' texts joined by ``"; "`` ("" when none)."""
        return "; ".join(b.text for b in self.declared_bounds)

    @property
    def converged(self) -> bool:
        """Completed and within the tolerances at the end."""
        return (self.status == "completed" and self.final_position_error <= self.position_tolerance
                and self.final_attitude_error_deg <= self.attitude_tolerance_deg)

    def rows(self) -> list[tuple[str, str]]:
        if self.n_samples == 0:
            return [("samples", "none recorded"), ("status", self.status)]
        st = "not settled" if self.settling_time is None else f"{self.settling_time:.2f} s"
        rows = [
            ("position error final / RMS / peak [m]",
             f"{self.final_position_error:.3g} / {self.rms_position_error:.3g} / {self.peak_position_error:.3g}"),
            ("attitude error final / RMS / peak [deg]",
             f"{self.final_attitude_error_deg:.3g} / {self.rms_attitude_error_deg:.3g} / {self.peak_attitude_error_deg:.3g}"),
            (f"settling time ({self.position_tolerance:g} m, {self.attitude_tolerance_deg:g} deg)", st),
            ("peak force [N] / torque [N m]", f"{self.peak_force:.3g} / {self.peak_torque:.3g}"),
        ]
        if self.thrusters is not None:
            th = self.thrusters
            rows.append(("peak demand force [N] / torque [N m]",
                         f"{self.peak_force_demand:.3g} / {self.peak_torque_demand:.3g}"))
            rows.append(("thrust peak use of limit", f"{100 * th.peak_use:.0f} %"))
            rows.append(("time saturated", f"{100 * th.saturated_fraction:.1f} %"
                         + (" (demand exceeded the thrusters' limits)" if th.demand_exceeded else "")))
        rows.append(("V initial -> final [J]", f"{self.V_initial:.4g} -> {self.V_final:.3g}"))
        rows += self._disturbance_rows()
        if self.critical_point is not None:
            rows.append(("critical point", f"ended at rest at Q = {self.critical_point}, a saddle of Lemma 1 "
                                           f"(an unstable equilibrium), not at Q = I"))
        return rows + [("status", self.status)]

    def _disturbance_rows(self) -> list[tuple[str, str]]:
        rows = []
        if self.compensator != "none" or self.declared_bounds:
            rows.append(("compensation", self.compensator))
            rows.append(("force comp. error |phi_u - phi_u^c| final / peak [N]",
                         f"{self.final_force_comp_error:.3g} / {self.peak_force_comp_error:.3g}"))
            rows.append(("torque comp. error |tau_u - tau_u^c| final / peak [N m]",
                         f"{self.final_torque_comp_error:.3g} / {self.peak_torque_comp_error:.3g}"))
        if self.declared_bounds:
            rows.append(("declared bound", self.declared_bound))
            if self.peak_bound_ratio is None:  # no finite size / bound recorded
                rows.append(("bound: peak size / bound", "not recorded"))
            else:
                verdict = "held" if self.bound_held else "VIOLATED"
                rows.append(("bound: peak size / bound", f"{self.peak_bound_ratio:.3g} ({verdict})"))
        return rows

    def table(self) -> str:
        rows = self.rows()
        w = max(len(k) for k, _ in rows)
        return "\n".join(f"{k:<{w}}  {v}" for k, v in rows)


#: metadata keys that describe one piece of a streamed run (``auvtrack.kernels`` adds them), not the run
PIECE_KEYS = ("piece", "first_record", "final")
#: wall times [s] each piece of a run reports for itself; the run's are their sums
WALL_TIME_KEYS = ("wall_time_s", "run_wall_time_s", "derive_wall_time_s")


def run_metadata(last: Mapping[str, Any], wall_sums: Mapping[str, float]) -> dict[str, Any]:
    """The metadata of a run given in pieces, from its last piece's.

    A piece streamed by ``auvtrack.kernels`` has ``piece`` in its metadata and reports its
    own wall times: the run's metadata is then the last piece's without :data:`PIECE_KEYS`,
    each of :data:`WALL_TIME_KEYS` replaced by its sum over such pieces (``wall_sums``). A
    piece without ``piece`` (a whole result, or a slice ``res[i:j]`` of one) carries the
    run's metadata already: it is returned as it is."""
    if "piece" not in last:
        return dict(last)
    meta = {k: v for k, v in last.items() if k not in PIECE_KEYS}
    for k in WALL_TIME_KEYS:
        if k in meta and k in wall_sums:
            meta[k] = wall_sums[k]
    return meta


def _wall_sums(sums: dict[str, float], meta: Mapping[str, Any]) -> None:
    if "piece" not in meta:  # not a streamed piece: its wall times are the run's (run_metadata)
        return
    for k in WALL_TIME_KEYS:
        try:
            sums[k] = sums.get(k, 0.0) + float(meta[k])
        except (KeyError, TypeError, ValueError):
            pass


def _max(a: NDArray, default: float = float("nan")) -> float:
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else default


class SimulationResult:
    """Time histories of one closed-loop run, sampled at the recording instants ``t``.

    Every array of :data:`auvtrack.schema.RESULT_VARIABLES` is an attribute (``res.p_n``,
    ``res.force_demand_b``, ``res.thrust``, ...) with a leading time axis of length n:
    vectors (n, 3), matrices (n, 3, 3), ``thrust`` (n, n_thrusters); the unit, frame and
    meaning of each are in that table. ``thrusters`` holds the thruster names and limits
    (``thrust_max``, ``thrust_min`` [N]); empty for ideal actuation. ``status`` is
    ``"completed"`` or ``"diverged"``; ``metadata`` holds the run's settings (and the
    scenario text when run from a file), the serialised form written to files; ``info``
    (:class:`RunInfo`) holds the same facts typed, as the summary and the CLI use them
    (built by :func:`~auvtrack.sim.simulate`, or rebuilt from ``metadata`` when not given,
    e.g. for a result read from a file). All arrays are read-only.

    Pieces: ``res[i:j]`` is the result of samples ``i`` to ``j - 1`` (views, same metadata),
    :meth:`pieces` cuts a result into consecutive pieces, :meth:`concatenate` joins
    consecutive pieces of one run back into one result, and :class:`SummaryAccumulator`
    computes the :meth:`summary` of a run given piece by piece (a streamed run).

    ``copy=False`` takes float64 arrays as they are (read-only views of them) instead of
    copying; the caller must not change them afterwards.
    """

    __slots__ = ("t", "arrays", "thrusters", "status", "message", "metadata", "info")

    def __init__(self, t, arrays: Mapping[str, Any], *, attitude_error=None, thrusters: Mapping[str, Any] | None = None,
                 status: str = "completed", message: str = "", metadata: Mapping[str, Any] | None = None,
                 info: RunInfo | None = None, copy: bool = True) -> None:
        copy = as_bool("SimulationResult.copy", copy)  # "no" is truthy: not a flag
        def ro(name, a):
            raw = a if isinstance(a, np.ndarray) else np.asarray(a)
            if raw.dtype.kind not in "fiu":  # "1", True, 1+0j and objects are not samples
                raise ConfigError(f"SimulationResult.{name}: expected real numbers, got {describe(a)}")
            arr = np.array(raw, dtype=float) if copy else np.asarray(raw, dtype=float).view()
            arr.setflags(write=False)
            return arr

        t = ro("t", t)
        if t.ndim != 1:
            raise DimensionError(f"SimulationResult.t: expected a 1-D array of sample times [s], got shape {t.shape}")
        n = len(t)
        if n and not (np.all(np.isfinite(t)) and (n == 1 or np.all(t[1:] > t[:-1]))):
            bad = np.flatnonzero(~np.isfinite(t))
            k = int(bad[0]) if bad.size else int(np.flatnonzero(~(t[1:] > t[:-1]))[0]) + 1
            raise ParameterError(f"SimulationResult.t: expected finite sample times in strictly increasing order [s], "
                                 f"got t[{k}] = {describe(float(t[k]))}" + (f" after t[{k - 1}] = {describe(float(t[k - 1]))}" if k else ""))
        if not isinstance(arrays, Mapping):
            raise ConfigError(f"SimulationResult.arrays: expected a mapping of variable names to arrays, "
                              f"got {describe(arrays)}")
        unknown = sorted(set(arrays) - set(RESULT_VARIABLES), key=str)
        if unknown:
            raise ConfigError(f"SimulationResult.arrays: {describe(unknown)}: expected names of "
                              f"auvtrack.schema.RESULT_VARIABLES")
        if thrusters is not None and not isinstance(thrusters, Mapping):
            raise ConfigError(f"SimulationResult.thrusters: expected a mapping (names, thrust_max, thrust_min), "
                              f"got {describe(thrusters)}")
        if not isinstance(status, str) or status not in STATUSES:
            raise ConfigError(f"SimulationResult.status: expected one of {STATUSES}, got {describe(status)}")
        as_text("SimulationResult.message", message, nonempty=False)
        if metadata is not None and not isinstance(metadata, Mapping):
            raise ConfigError(f"SimulationResult.metadata: expected a mapping of names to values, "
                              f"got {describe(metadata)}")
        out: dict[str, NDArray] = {}
        th = dict(thrusters or {})
        raw_names = th.get("names", ())
        if not is_iterable(raw_names):
            raise ConfigError(f"SimulationResult.thrusters['names']: expected a sequence of thruster names, "
                              f"got {describe(raw_names)}")
        names = tuple(str(x) for x in raw_names)
        for name, var in RESULT_VARIABLES.items():
            val = arrays.get(name)
            if name == "attitude_error":  # derived: the rotation angle of Q
                val = attitude_error if attitude_error is not None else val
                if val is None and arrays.get("Q") is not None and n:
                    val = rotation_angle(np.asarray(arrays["Q"], dtype=float))
            shape = (n,) + sample_shape(var, len(names))
            # a variable not given (a partial load) is NaN without memory: a read-only broadcast view
            if val is None:
                out[name] = np.broadcast_to(np.float64(np.nan), shape)
                continue
            arr = ro(name, val)
            if arr.shape != shape and (arr.size != int(np.prod(shape)) or arr.shape[:1] != shape[:1]):
                raise DimensionError(f"SimulationResult.{name}: expected shape {shape} ({n} samples of "
                                     f"{sample_shape(var, len(names)) or 'a scalar'}), got shape {arr.shape}")
            out[name] = arr.reshape(shape)
        th_out = {"names": names}
        for name in RUN_VARIABLES:
            arr = ro(f"thrusters[{name!r}]", th.get(name, np.zeros(len(names))))
            if arr.shape != (len(names),):
                raise DimensionError(f"SimulationResult.thrusters[{describe(name)}]: expected shape ({len(names)},) (one per "
                                     f"thruster), got shape {arr.shape}")
            th_out[name] = arr
        set_ = object.__setattr__
        set_(self, "t", t)
        set_(self, "arrays", MappingProxyType(out))
        set_(self, "thrusters", MappingProxyType(th_out))
        set_(self, "status", status)
        set_(self, "message", message)
        set_(self, "metadata", FrozenMapping(check_metadata("SimulationResult", metadata)))  # read-only, picklable
        if info is not None and not isinstance(info, RunInfo):  # a TypeError too (tests/test_seams)
            raise ArgumentTypeError(f"SimulationResult: info: expected a RunInfo, got {describe(info)}")
        set_(self, "info", info if info is not None else RunInfo.from_metadata(self.metadata))

    def __getattr__(self, name: str):
        arrays = object.__getattribute__(self, "arrays")
        try:
            return arrays[name]
        except KeyError:
            raise AttributeError(f"SimulationResult has no variable {describe(name)}; see auvtrack.schema.RESULT_VARIABLES"
                                 ) from None

    def __setattr__(self, name, value):
        raise AttributeError("SimulationResult is read-only")

    def __reduce__(self):  # pickling (e.g. to and from Dask workers) through the constructor
        return (_rebuild, (self.t, dict(self.arrays), dict(self.thrusters), self.status, self.message, self.metadata,
                           self.info))

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(RESULT_VARIABLES))

    def __repr__(self) -> str:
        return (f"SimulationResult({len(self.t)} samples, t = {self.t[-1] if len(self.t) else 0:g} s, "
                f"status={self.status!r}, thrusters={len(self.thrusters['names'])})")

    def __getitem__(self, key) -> "SimulationResult":
        """The samples ``key`` selects along time (a slice, or increasing integer indices)
        as a result with the same thrusters, status, message, metadata and info; a slice
        gives read-only views (no copy)."""
        n = len(self.t)
        if isinstance(key, slice):
            for part in ("start", "stop", "step"):
                v = getattr(key, part)
                if v is not None and (isinstance(v, NOT_NUMBERS) or not isinstance(v, (int, np.integer))):
                    raise ArgumentTypeError(f"SimulationResult[...]: slice {part}: expected an integer or None, "
                                            f"got {describe(v)}")
            if key.step is not None and key.step <= 0:  # times must stay increasing
                raise ParameterError(f"SimulationResult[...]: slice step: expected a positive step (the samples "
                                     f"stay in time order), got {key.step}")
            idx: Any = key
        else:
            try:
                idx = np.asarray(key)
            except (ValueError, OverflowError):
                idx = np.asarray(None)
            if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
                raise ArgumentTypeError(f"SimulationResult[...]: expected a slice or 1-D integer indices, "
                                        f"got {describe(key)}")
            if idx.size and (idx.min() < -n or idx.max() >= n):
                raise ParameterError(f"SimulationResult[...]: expected sample indices in [-{n}, {n}) (the result has "
                                     f"{n} samples), got {describe(key)}")
            idx = np.where(idx < 0, idx + n, idx)
            if idx.size > 1 and not np.all(np.diff(idx) > 0):
                raise ParameterError(f"SimulationResult[...]: expected strictly increasing sample indices (the "
                                     f"samples stay in time order), got {describe(key)}")
        return SimulationResult(self.t[idx], {k: v[idx] for k, v in self.arrays.items()}, thrusters=self.thrusters,
                                status=self.status, message=self.message, metadata=self.metadata, info=self.info,
                                copy=False)

    def pieces(self, samples: int) -> Iterator["SimulationResult"]:
        """Consecutive pieces of at most ``samples`` samples each (views), in order; an empty
        result gives one empty piece. ``SimulationResult.concatenate(res.pieces(k))`` equals ``res``."""
        samples = as_int("SimulationResult.pieces: samples", samples, minimum=1)
        n = len(self.t)
        if n == 0:
            yield self
            return
        for start in range(0, n, int(samples)):
            yield self[start:start + int(samples)]

    @classmethod
    def concatenate(cls, pieces: Iterable["SimulationResult"]) -> "SimulationResult":
        """One result from consecutive pieces of one run (the samples of each in order).

        The pieces must have the same thrusters (names and limits) and increasing times
        across them; the status and message are the last piece's (a run's status is known
        at its end), the metadata too (:func:`run_metadata`: the wall times summed over the
        pieces, the per-piece keys dropped) and the info is rebuilt from it. Raises
        ConfigError (a ValueError) otherwise."""
        if isinstance(pieces, SimulationResult) or not is_iterable(pieces):
            raise ConfigError(f"SimulationResult.concatenate: pieces: expected an iterable of SimulationResult, "
                              f"got {describe(pieces)}")
        pieces = list(pieces)
        if not pieces:
            raise ConfigError("SimulationResult.concatenate: pieces: expected at least one piece, got none")
        for i, p in enumerate(pieces):
            if not isinstance(p, SimulationResult):  # before piece 0's thrusters are read
                raise ConfigError(f"SimulationResult.concatenate: piece {i}: expected a SimulationResult, "
                                  f"got {describe(p)}")
        if len(pieces) == 1:
            return pieces[0]
        first, last = pieces[0], pieces[-1]
        names = tuple(first.thrusters["names"])
        t_prev = None
        for i, p in enumerate(pieces):
            if not isinstance(p, SimulationResult):
                raise ConfigError(f"SimulationResult.concatenate: piece {i}: expected a SimulationResult, "
                                f"got {type(p).__name__}")
            if tuple(p.thrusters["names"]) != names or any(
                    not np.array_equal(p.thrusters[k], first.thrusters[k]) for k in RUN_VARIABLES):
                raise ConfigError(f"SimulationResult.concatenate: piece {i}: expected the thrusters of piece 0 "
                                 f"({names}), got {tuple(p.thrusters['names'])}")
            if len(p.t):
                if t_prev is not None and not p.t[0] > t_prev:
                    raise ConfigError(f"SimulationResult.concatenate: piece {i}: expected its first time after "
                                     f"{t_prev:.9g} s (the previous piece's last), got {p.t[0]:.9g} s")
                t_prev = float(p.t[-1])
        t = np.concatenate([p.t for p in pieces])
        arrays = {k: np.concatenate([p.arrays[k] for p in pieces]) for k in RESULT_VARIABLES}
        sums: dict[str, float] = {}
        for p in pieces:
            _wall_sums(sums, p.metadata)
        meta = run_metadata(last.metadata, sums)
        info = _run_info(last.info, meta) if "piece" in last.metadata else last.info
        return cls(t, arrays, thrusters=first.thrusters, status=last.status, message=last.message,
                   metadata=meta, info=info, copy=False)

    def with_metadata(self, **updates: Any) -> "SimulationResult":
        """The same samples (read-only views, no copy), thrusters, status and message with
        ``updates`` merged into the (read-only) ``metadata`` (values checked by
        :func:`check_metadata`); ``info`` is rebuilt from the metadata when an update
        touches one of its keys, so that it is what a saved and re-read file gives."""
        meta = check_metadata("SimulationResult.with_metadata", {**self.metadata, **updates})
        info = None if set(updates) & set(RUN_INFO_KEYS) else self.info
        return SimulationResult(self.t, self.arrays, thrusters=self.thrusters, status=self.status,
                                message=self.message, metadata=meta, info=info, copy=False)

    def replace(self, **changes) -> "SimulationResult":
        """A copy with some arrays (by schema name) or ``status``/``message``/``metadata``/``info``
        changed (new ``metadata`` without ``info`` rebuilds ``info`` from it)."""
        meta = {k: changes.pop(k) for k in ("status", "message", "metadata", "info") if k in changes}
        unknown = sorted(set(changes) - set(RESULT_VARIABLES))
        if unknown:  # a ConfigError (a wrong keyword), and an AttributeError as it always was
            raise UnknownVariableError(f"SimulationResult.replace: {unknown[0]}: not a result variable nor status, "
                                       f"message, metadata or info; see auvtrack.schema.RESULT_VARIABLES")
        arrays = {**self.arrays, **changes}
        return SimulationResult(self.t, arrays, thrusters=self.thrusters,
                                status=meta.get("status", self.status), message=meta.get("message", self.message),
                                metadata=meta.get("metadata", self.metadata),
                                info=meta.get("info", None if "metadata" in meta else self.info))

    @property
    def phi_tilde(self) -> NDArray[np.float64]:
        """Force compensation error ``phi_u - phi_u^c`` [N] (body)."""
        return self.phi_u - self.phi_comp

    @property
    def tau_tilde(self) -> NDArray[np.float64]:
        """Moment compensation error ``tau_u - tau_u^c`` [N m] (body)."""
        return self.tau_u - self.tau_comp

    @property
    def position_error(self) -> NDArray[np.float64]:
        """``|b - b_r| = |x|`` [m]."""
        return np.linalg.norm(self.x, axis=1)

    def thruster_use(self) -> ThrusterUse | None:
        """Peak thrust against each limit and the fraction of time saturated (None: ideal)."""
        return SummaryAccumulator().add(self).thruster_use()

    def thrust_use_over_time(self) -> NDArray[np.float64] | None:
        """At each sample the largest ``thrust / limit`` over the thrusters, against the
        upper limit for forward and the lower for reverse thrust (1 = at a limit), shape
        (n,); None for ideal actuation. A limit of zero on a side counts as no use there
        (as :meth:`thruster_use`'s peak)."""
        if not self.thrusters["names"]:
            return None
        hi, lo = np.asarray(self.thrusters["thrust_max"]), np.asarray(self.thrusters["thrust_min"])
        u = np.asarray(self.thrust)
        with np.errstate(divide="ignore", invalid="ignore"):
            fwd = np.where(hi > 0, np.maximum(u, 0) / hi, 0.0)
            rev = np.where(lo < 0, np.minimum(u, 0) / lo, 0.0)
        return np.maximum(fwd, rev).max(axis=1)

    def critical_point(self, tol: float = 1e-3) -> str | None:
        """The saddle of Lemma 1 (``diag(1,-1,-1)``, ...) at which the run ended at rest, if any."""
        tol = as_float("SimulationResult.critical_point: tol", tol, positive=True)
        if len(self.t) == 0:
            return None
        Q, w, v = self.Q[-1], self.w[-1], self.v[-1]
        if not (np.all(np.isfinite(Q)) and np.linalg.norm(w) < tol and np.linalg.norm(v) < tol):
            return None
        for name, Qc in _SADDLES.items():
            if np.abs(Q - Qc).max() < tol:
                return name
        return None

    def summary(self, position_tolerance: float = 0.05, attitude_tolerance_deg: float = 2.0) -> TrackingSummary:
        """Final, RMS and peak errors, settling time, peak force and torque, thruster use
        (:class:`SummaryAccumulator` with this one piece)."""
        return SummaryAccumulator(position_tolerance, attitude_tolerance_deg).add(self).summary()

    # -- files ----------------------------------------------------------------------
    def to_dataset(self):
        """The result as a self-describing :class:`xarray.Dataset` (CF-style attributes)."""
        from ..io.netcdf import result_to_dataset

        return result_to_dataset(self)

    def save(self, path: str | Path, *, compress: bool | int = False) -> Path:
        """Write a netCDF file atomically (a failed write leaves no file behind);
        ``compress``: zlib, lossless (``True`` or a level 0-9)."""
        from ..io.netcdf import save_result

        return save_result(self, path, compress=compress)

    @classmethod
    def load(cls, path: str | Path, *, variables: Iterable[str] | None = None,
             max_points: int | None = None) -> "SimulationResult":
        """Read a results file written by :meth:`save` (or streamed by
        :class:`~auvtrack.io.writer.ResultWriter`). ``variables``: read only these (the
        others are NaN); ``max_points``: about that many samples, every k-th and the last
        (see :func:`auvtrack.io.read_result`)."""
        from ..errors import ResultFileError
        from ..io.netcdf import read_result

        parts = read_result(path, variables=variables, max_points=max_points)
        try:
            return cls(**parts, copy=False)
        except Exception as exc:  # wrong shapes or values: the file is not what save() wrote
            raise ResultFileError(f"results file {describe(str(path))}: inconsistent contents: {exc}") from None


def _run_info(info: RunInfo, meta: Mapping[str, Any]) -> RunInfo:
    """``info`` with the run's wall time from ``meta`` (the pieces' sum)."""
    import dataclasses

    try:
        return dataclasses.replace(info, wall_time_s=float(meta["wall_time_s"]))
    except (KeyError, TypeError, ValueError):
        return info


class _BlockSum:
    """A sum that does not depend on how its terms are cut into pieces: the terms are
    summed by numpy in fixed blocks of :attr:`BLOCK` consecutive terms, and the block sums
    added in order, so a run given whole or piece by piece gives the same float."""

    BLOCK = 4096

    def __init__(self) -> None:
        self.total = 0.0
        self._buf: list[NDArray] = []
        self._n = 0

    def add(self, a: NDArray) -> None:
        while len(a):
            take = min(self.BLOCK - self._n, len(a))
            self._buf.append(a[:take])
            self._n += take
            a = a[take:]
            if self._n == self.BLOCK:
                self.total += float(np.sum(np.concatenate(self._buf)))
                self._buf, self._n = [], 0

    def value(self) -> float:
        return self.total + (float(np.sum(np.concatenate(self._buf))) if self._buf else 0.0)


class SummaryAccumulator:
    """The :meth:`SimulationResult.summary` of a run given as consecutive pieces.

    ``add`` each piece in order (:meth:`SimulationResult.pieces`, or the pieces of a
    streamed run), then call :meth:`summary`: it equals the summary of the concatenated
    result exactly (every number; tests/test_streaming.py), while keeping O(1) memory:
    maxima and final values per piece, the mean squares as block sums
    (:class:`_BlockSum`), the settling time from the last sample outside the tolerances,
    the last sample for the critical point. ``summary()`` of a whole result is this with
    one piece. The run's ``status``, ``message``, :meth:`metadata` and ``info`` are the
    last piece's, with the wall times summed over the pieces (:func:`run_metadata`).

    Parameters
    ----------
    position_tolerance : float
        [m], for the settling time.
    attitude_tolerance_deg : float
        [deg].
    """

    def __init__(self, position_tolerance: float = 0.05, attitude_tolerance_deg: float = 2.0) -> None:
        self.position_tolerance = as_float("position_tolerance", position_tolerance, positive=True)
        self.attitude_tolerance_deg = as_float("attitude_tolerance_deg", attitude_tolerance_deg, positive=True)
        self.n = 0
        self._pe2, self._ae2 = _BlockSum(), _BlockSum()
        self._peaks: dict[str, list[float]] = {k: [] for k in ("pe", "ae", "force", "torque", "pt", "tt", "fd", "td",
                                                              "dV", "ratio")}
        self._final: dict[str, float] = {}
        self._V0 = self._V_last = float("nan")
        self._settle: float | None = None
        self._settle_pending = False
        self._fwd = self._rev = None
        self._sat_sum, self._sat_count = 0.0, 0
        self._names: tuple[str, ...] = ()
        self._limits: tuple[NDArray, NDArray] | None = None
        self._last: SimulationResult | None = None  # the last sample (for the critical point)
        self._status, self._message, self._info = "completed", "", RunInfo()
        self._meta: dict[str, Any] = {}
        self._walls: dict[str, float] = {}
        self.pieces = 0

    def add(self, piece: SimulationResult) -> "SummaryAccumulator":
        """Take the next piece; returns self."""
        if not isinstance(piece, SimulationResult):
            raise ConfigError(f"SummaryAccumulator.add: piece: expected a SimulationResult, got {describe(piece)}")
        if self._limits is None:
            self._names = tuple(piece.thrusters["names"])
            self._limits = (piece.thrusters["thrust_max"], piece.thrusters["thrust_min"])
        self._status, self._message, self._meta = piece.status, piece.message, piece.metadata
        self._info = piece.info
        _wall_sums(self._walls, piece.metadata)
        self.pieces += 1
        k = len(piece.t)
        if k == 0:
            return self
        norm = lambda a: np.linalg.norm(a, axis=1)  # noqa: E731
        pe = piece.position_error
        ae = np.degrees(piece.attitude_error)
        pt, tt = norm(piece.phi_tilde), norm(piece.tau_tilde)
        self._pe2.add(pe**2)
        self._ae2.add(ae**2)
        V = piece.V
        dV = np.diff(V) if self.n == 0 else np.diff(np.concatenate([[self._V_last], V]))
        for key, a in (("pe", pe), ("ae", ae), ("force", norm(piece.force_b)), ("torque", norm(piece.torque_b)),
                       ("pt", pt), ("tt", tt), ("fd", norm(piece.force_demand_b)), ("td", norm(piece.torque_demand_b)),
                       ("dV", dV), ("ratio", np.concatenate([piece.disturbance_bound_ratio, piece.current_bound_ratio]))):
            self._peaks[key].append(_max(a))
        # settling: the time of the sample after the last one outside the tolerances
        if self.n == 0:
            self._settle = float(piece.t[0])
        elif self._settle_pending:
            self._settle, self._settle_pending = float(piece.t[0]), False
        outside = np.nonzero(~((pe <= self.position_tolerance) & (ae <= self.attitude_tolerance_deg)))[0]
        if len(outside):
            j = int(outside[-1])
            if j + 1 < k:
                self._settle = float(piece.t[j + 1])
            else:
                self._settle_pending = True
        if self._names:
            u = piece.thrust
            fwd = np.fmax.reduce(np.maximum(u, 0.0), axis=0)  # NaN only where every sample is NaN
            rev = np.fmin.reduce(np.minimum(u, 0.0), axis=0)
            self._fwd = fwd if self._fwd is None else np.fmax(self._fwd, fwd)
            self._rev = rev if self._rev is None else np.fmin(self._rev, rev)
            sat = piece.saturated[np.isfinite(piece.saturated)]
            self._sat_sum += float(np.sum(sat))  # 0/1 flags: an exact integer sum
            self._sat_count += sat.size
        if self.n == 0:
            self._V0 = float(V[0])
        self._V_last = float(V[-1])
        self._final = {"pe": float(pe[-1]), "ae": float(ae[-1]), "pt": float(pt[-1]), "tt": float(tt[-1])}
        self._last = piece[[k - 1]]  # a copy of the last sample: the piece itself is not kept
        self.n += k
        return self

    @property
    def status(self) -> str:
        """The run's status (the last piece's)."""
        return self._status

    @property
    def message(self) -> str:
        """The run's message (the last piece's)."""
        return self._message

    def metadata(self) -> dict[str, Any]:
        """The run's metadata (:func:`run_metadata`: the last piece's, wall times summed)."""
        return run_metadata(self._meta, self._walls)

    @property
    def info(self) -> RunInfo:
        """The run's :class:`RunInfo` (the last piece's, with the run's wall time)."""
        return _run_info(self._info, self.metadata()) if "piece" in self._meta else self._info

    def thruster_use(self) -> ThrusterUse | None:
        """Peak thrust against each limit and the fraction of time saturated (None: ideal
        actuation or no samples)."""
        if not self._names or self.n == 0:
            return None
        hi, lo = self._limits
        fwd, rev = np.nan_to_num(self._fwd), np.nan_to_num(self._rev)
        with np.errstate(divide="ignore", invalid="ignore"):
            use = np.maximum(np.where(hi > 0, fwd / hi, 0.0), np.where(lo < 0, rev / lo, 0.0))
        frac = self._sat_sum / self._sat_count if self._sat_count else 0.0
        return ThrusterUse(self._names, tuple(map(float, fwd)), tuple(map(float, rev)), tuple(map(float, hi)),
                           tuple(map(float, lo)), float(frac), float(use.max()))

    def summary(self) -> TrackingSummary:
        """The run's :class:`TrackingSummary` (as :meth:`SimulationResult.summary`)."""
        n = self.n
        nan = float("nan")
        ptol, atol = self.position_tolerance, self.attitude_tolerance_deg
        info = self.info
        if n == 0:
            return TrackingSummary(nan, nan, nan, nan, nan, nan, None, ptol, atol, nan, nan, nan, nan, nan, self._status,
                                   compensator=info.compensator, declared_bounds=info.bounds, n_samples=0)
        peak = {k: _max(np.array(v)) for k, v in self._peaks.items()}
        ratios = np.array(self._peaks["ratio"])
        ratios = ratios[np.isfinite(ratios)]
        peak_ratio = float(ratios.max()) if len(ratios) else None
        return TrackingSummary(
            final_position_error=self._final["pe"],
            rms_position_error=float(np.sqrt(self._pe2.value() / n)),
            peak_position_error=peak["pe"],
            final_attitude_error_deg=self._final["ae"],
            rms_attitude_error_deg=float(np.sqrt(self._ae2.value() / n)),
            peak_attitude_error_deg=peak["ae"],
            settling_time=None if self._settle_pending else self._settle,
            position_tolerance=ptol,
            attitude_tolerance_deg=atol,
            peak_force=peak["force"],
            peak_torque=peak["torque"],
            V_initial=self._V0,
            V_final=self._V_last,
            max_V_increase=_max(np.array(self._peaks["dV"]), 0.0) if n > 1 else 0.0,
            status=self._status,
            final_force_comp_error=self._final["pt"],
            peak_force_comp_error=peak["pt"],
            final_torque_comp_error=self._final["tt"],
            peak_torque_comp_error=peak["tt"],
            declared_bounds=info.bounds,
            peak_bound_ratio=peak_ratio,
            bound_held=None if peak_ratio is None else bool(peak_ratio <= 1.0 + 1e-9),
            compensator=info.compensator,
            peak_force_demand=peak["fd"],
            peak_torque_demand=peak["td"],
            thrusters=self.thruster_use(),
            critical_point=self._last.critical_point(),
            n_samples=n,
        )


def _rebuild(t, arrays, thrusters, status, message, metadata, info=None) -> SimulationResult:
    return SimulationResult(t, arrays, thrusters=thrusters, status=status, message=message, metadata=metadata,
                            info=info)
