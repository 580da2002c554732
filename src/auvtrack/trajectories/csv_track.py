"""A reference interpolated from a table of timed poses (e.g. a planner's or survey log).

Position: ``scipy.interpolate.CubicSpline`` (C^2, not-a-knot ends). Attitude:
``scipy.spatial.transform.RotationSpline`` (C^2 in angular rate, i.e. continuous angular
acceleration). Frame finding (checked numerically, scipy 1.17, and by the test suite):
``RotationSpline(t, 1)`` and ``RotationSpline(t, 2)`` return the angular rate and
acceleration in the *body* frame - the spline is ``R(t) = R_i exp(hat(r(t)))`` with the
increment on the right, and ``R^T R' = hat(RotationSpline(t, 1))`` to rounding. So they
are eq. (3)'s ``omega_r`` and ``omega_r'`` directly, with no rotation applied. Then

    nu_r0 = R^T p',   nu_r0' = R^T p'' - omega_r x nu_r0        (eq. (3))

Sparse rows. A C^2 cubic spline through rows that are sparse compared with the turns of
the track (a lawnmower given by its corners only) overshoots: it swings wide of the
polygon through the knots and demands large accelerations. The interpolant's largest
distance from that polygon (:attr:`CsvTrajectory.knot_deviation`, sampled 16 times per
interval) is compared with ``max_deviation`` [m] and a :class:`SparseTrackWarning` names
it and where it occurs. ``interpolation = "pchip"`` uses ``scipy.interpolate.
PchipInterpolator`` per axis instead (Fritsch & Carlson 1980: monotone between knots, so
each coordinate stays between its values at the interval's two knots and the path stays
in their bounding box - on the legs of an axis-aligned lawnmower, on the polygon). PCHIP
is only C^1: the acceleration, hence ``nu_r0'``, jumps at the knots (a bounded step in the
feed-forward). For a smooth mission from corners use ``type = "waypoints"`` instead.
"""

from __future__ import annotations

import csv
import math
import warnings
from dataclasses import dataclass, field
from os import PathLike
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, DimensionError, InputFileError, ParameterError, apart, describe
from ..geometry import cross, euler_zyx_to_matrix, is_rotation, project_so3, rotation_angle
from ..validation import as_float, as_text, check_time, readonly, set_field
from .base import MAX_COORDINATE, MAX_RATE, MAX_TIME, ReferenceSample, Trajectory, check_limit, check_t_end, real_values

__all__ = ["CsvTrajectory", "CSV_COLUMNS", "SparseTrackWarning", "INTERPOLATIONS"]

_POSITION_COLUMNS = ("t", "x", "y", "z")
_QUAT_COLUMNS = ("qw", "qx", "qy", "qz")
_EULER_COLUMNS = ("roll_deg", "pitch_deg", "yaw_deg")
CSV_COLUMNS = _POSITION_COLUMNS + _QUAT_COLUMNS + _EULER_COLUMNS
"""Every column name :meth:`CsvTrajectory.from_csv` accepts."""

_MIN_ROWS = 4
INTERPOLATIONS = ("cubic", "pchip")


class SparseTrackWarning(UserWarning):
    """The interpolated CSV track strays from the polygon through its rows by more than
    ``max_deviation``: the rows are too sparse for a cubic spline (module docstring)."""
_MAX_STEP_ANGLE = 0.9 * math.pi  # consecutive attitudes must be unambiguous for the spline
_MAX_RATE_GAIN = 100.0  # a converged attitude spline's knot rates stay within ~3x the steepest step's


@dataclass(frozen=True, eq=False)
class CsvTrajectory(Trajectory):
    """Smooth interpolation of timed poses; exact derivatives of the interpolant.

    Parameters
    ----------
    t : array_like, shape (N,)
        Knot times [s], strictly increasing, N >= 4.
    p_n : array_like, shape (N, 3)
        Positions, NED [m].
    R_nr : array_like, shape (N, 3, 3)
        Attitudes, reference -> NED (re-projected onto SO(3)). Consecutive attitudes
        must differ by less than 0.9 pi rad, and the attitude spline's knot rates be within
        MAX_RATE and 100 times the steepest step's rate (else scipy's solver had diverged).
    source : str, optional
        Where the data came from (for :meth:`describe`).
    interpolation : {"cubic", "pchip"}, optional
        Position interpolant: C^2 cubic spline (default) or shape-preserving C^1 PCHIP.
    max_deviation : float or None, optional
        Warn (:class:`SparseTrackWarning`) when the position interpolant is farther than
        this from the polygon through the knots [m]; ``None``: no check. Default 0.25.

    Attributes
    ----------
    knot_deviation : float
        Largest distance of the position interpolant from the polygon through the knots
        [m] (16 samples per interval; module docstring).
    knot_deviation_time : float
        Where it occurs [s].

    Notes
    -----
    The reference passes through every knot pose; its twist is that of the splines (see
    the module docstring for the frames). Queries outside ``[t[0], t[-1]]`` raise
    :class:`~auvtrack.errors.ConfigError`. Build from a file with :meth:`from_csv`.

    Examples
    --------
    >>> import numpy as np
    >>> from auvtrack.trajectories import CsvTrajectory
    >>> t = np.arange(5.0)
    >>> p = np.stack([0.5 * t, 0 * t, 2 + 0 * t], axis=1)
    >>> ref = CsvTrajectory(t, p, np.repeat(np.eye(3)[None], 5, axis=0))
    >>> np.round(ref.sample(1.5).nu_r0, 12).tolist()
    [0.5, 0.0, 0.0]
    """

    kind: ClassVar[str] = "csv"

    t: NDArray[np.float64]
    p_n: NDArray[np.float64]
    R_nr: NDArray[np.float64]
    source: str = "<arrays>"
    interpolation: str = "cubic"
    max_deviation: float | None = 0.25
    _pos: Any = field(init=False, repr=False)
    _rot: Any = field(init=False, repr=False)
    _reach: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = real_values("t", self.t, "knot times [s]")
        if t.ndim != 1 or t.size < _MIN_ROWS:
            raise DimensionError(f"t: expected at least {_MIN_ROWS} knot times in a 1-D array, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ConfigError(f"t: expected finite times, got {describe(t.tolist())}")
        bad = np.flatnonzero(np.diff(t) <= 0.0)
        if bad.size:
            i = int(bad[0]) + 1
            raise ConfigError(
                f"t: expected strictly increasing times, got t[{i}]={describe(float(t[i]))} "
                f"after t[{i - 1}]={describe(float(t[i - 1]))}"
            )
        check_limit("t", t, MAX_TIME, "s")
        gaps = np.diff(t)
        # knots 1e-300 s apart had overflowed the spline (a bare ValueError); 1e-9: rounding of t[i] - t[i-1]
        if not gaps.min() >= (1.0 - 1e-9) / MAX_RATE:
            i = int(np.argmin(gaps)) + 1
            raise ParameterError(
                f"t: expected knots at least {1.0 / MAX_RATE:g} s apart (a time scale of at most MAX_RATE = "
                f"{MAX_RATE:g} 1/s), got t[{i}]={describe(float(t[i]))} after t[{i - 1}]={describe(float(t[i - 1]))}")
        n = t.size
        p = real_values("p_n", self.p_n, "positions [m]")
        if p.shape != (n, 3):
            raise DimensionError(f"p_n: expected shape ({n}, 3) to match t, got {p.shape}")
        if not np.all(np.isfinite(p)):
            row = int(np.flatnonzero(~np.all(np.isfinite(p), axis=1))[0])
            raise ConfigError(f"p_n: expected finite positions, got {describe(p[row].tolist())} at row {row}")
        check_limit("p_n", p, MAX_COORDINATE, "m")  # with the knot spacing: finite spline derivatives
        R = real_values("R_nr", self.R_nr, "rotation matrices")
        if R.shape != (n, 3, 3):
            raise DimensionError(f"R_nr: expected shape ({n}, 3, 3) to match t, got {R.shape}")
        for i in range(n):
            if not is_rotation(R[i], atol=1e-6):
                raise ConfigError(f"R_nr: expected rotation matrices, got {describe(R[i].tolist())} at row {i}")
        R = project_so3(R)
        steps = rotation_angle(np.swapaxes(R[:-1], -1, -2) @ R[1:])
        if np.any(steps >= _MAX_STEP_ANGLE):
            i = int(np.argmax(steps >= _MAX_STEP_ANGLE))
            raise ConfigError(
                f"R_nr: expected consecutive attitudes less than {_MAX_STEP_ANGLE:.3f} rad apart, got "
                f"{steps[i]:.3f} rad between rows {i} and {i + 1} (sample the attitude more densely)"
            )
        # the knots' own speeds and turn rates within MAX_RATE, as every reference's (a 8e5 m jump in
        # 0.07 s beside knots 2.6e-6 s apart had made scipy's splines NaN: a bare ValueError)
        for key, rate, unit in (("p_n", np.linalg.norm(np.diff(p, axis=0), axis=1) / gaps, "m/s"),
                                ("R_nr", steps / gaps, "rad/s")):
            if not np.all(rate <= MAX_RATE):
                i = int(np.argmax(~(rate <= MAX_RATE)))
                got, most = apart(float(rate[i]), MAX_RATE)  # 1.001e6 had read "1e+06 ... at most 1e+06"
                raise ParameterError(
                    f"{key}: rows {i} and {i + 1} are {got} {unit} apart (t = {describe(float(t[i]))} to "
                    f"{describe(float(t[i + 1]))} s); expected at most MAX_RATE = {most} {unit} between knots")
        set_field(self, "t", readonly(t))
        set_field(self, "p_n", readonly(p))
        set_field(self, "R_nr", readonly(R))
        set_field(self, "source", as_text("source", self.source))
        if not isinstance(self.interpolation, str) or self.interpolation not in INTERPOLATIONS:
            raise ConfigError(f"interpolation: expected one of {list(INTERPOLATIONS)}, "
                              f"got {describe(self.interpolation)}")
        if self.max_deviation is not None:
            try:
                md = as_float("max_deviation", self.max_deviation, positive=True)
            except ConfigError:
                raise ConfigError(f"max_deviation: expected a positive number [m] or None, "
                                  f"got {describe(self.max_deviation)}") from None
            set_field(self, "max_deviation", md)
        from scipy.interpolate import CubicSpline, PchipInterpolator  # lazily: scipy.interpolate ~0.4 s to import
        from scipy.spatial.transform import Rotation, RotationSpline

        try:
            with np.errstate(all="ignore"):
                pos = CubicSpline(t, p, axis=0) if self.interpolation == "cubic" else PchipInterpolator(t, p, axis=0)
                set_field(self, "_pos", pos)
                set_field(self, "_rot", RotationSpline(t, Rotation.from_matrix(R)))
                dev, t_dev, reach = self._knot_deviation()
                knot_rates = np.linalg.norm(np.asarray(self._rot(t, 1), dtype=float), axis=1)
        except ValueError as exc:  # scipy's "array must not contain infs or NaNs": knots too uneven
            raise ConfigError(f"t: the {self.interpolation} position and attitude splines through these knots are "
                              f"not finite ({exc}); expected more evenly spaced knot times") from None
        if not math.isfinite(dev):
            raise ConfigError(f"t: the {self.interpolation} interpolation through these knots is not finite; "
                              f"expected more evenly spaced knot times")
        # scipy's RotationSpline solves for the knot rates by a fixed-point iteration (10 steps) that can
        # diverge on uneven knots: rates of 1e137 rad/s had made domega_r NaN, inf a bare "zero norm
        # quaternions" ValueError. Within MAX_RATE every sample of the spline stays finite.
        steepest = float(np.max(steps / gaps))
        limit = min(MAX_RATE, _MAX_RATE_GAIN * max(steepest, 1e-3))
        if not np.all(knot_rates <= limit):
            i = int(np.argmax(~(knot_rates <= limit)))
            raise ConfigError(
                f"R_nr: the attitude spline's angular rate at row {i} (t = {describe(float(t[i]))} s) is "
                f"{float(knot_rates[i]):.3g} rad/s, more than {limit:.3g} rad/s (min(MAX_RATE, {_MAX_RATE_GAIN:g} x "
                f"the steepest step between rows, {steepest:.3g} rad/s)): scipy's RotationSpline did not converge "
                f"for these knots; expected more evenly spaced knot times or attitudes sampled more densely")
        set_field(self, "knot_deviation", dev)
        set_field(self, "_reach", readonly(reach))
        set_field(self, "knot_deviation_time", t_dev)
        if self.max_deviation is not None and dev > self.max_deviation:
            i = int(np.searchsorted(t, t_dev, side="right"))
            warnings.warn(SparseTrackWarning(
                f"{self.source}: the {self.interpolation} interpolation strays {dev:.3g} m from the polygon through "
                f"the rows (at t = {t_dev:.3g} s, between rows {i - 1} and {i}), more than max_deviation = "
                f"{self.max_deviation:g} m: the rows are too sparse for the turns; use interpolation = 'pchip' "
                f"(shape-preserving), more rows, or a 'waypoints' mission"), stacklevel=3)

    def _knot_deviation(self) -> tuple[float, float]:
        """Largest distance [m] of the interpolant (16 samples per interval) from the polygon
        through the knots (segments within two intervals), the time [s] where it occurs, and
        the largest ``|coordinate|`` [m] of each interval's knots and samples."""
        t, p = self.t, self.p_n
        k = 16
        u = (np.arange(1, k) / k)[None, :]
        ts = (t[:-1, None] + u * np.diff(t)[:, None]).reshape(-1)  # (m (k-1),)
        P = np.asarray(self._pos(ts)).reshape(t.size - 1, k - 1, 3)
        a, ab = p[:-1], np.diff(p, axis=0)
        ab2 = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
        best = np.full(P.shape[:2], np.inf)
        m = t.size - 1
        for off in range(-2, 3):
            j = np.clip(np.arange(m) + off, 0, m - 1)  # segment index near each interval
            d = P - a[j][:, None, :]
            w = np.clip(np.einsum("ikc,ic->ik", d, ab[j]) / ab2[j][:, None], 0.0, 1.0)  # closest point parameter
            dist = np.linalg.norm(d - w[..., None] * ab[j][:, None, :], axis=2)
            best = np.minimum(best, dist)
        idx = int(np.argmax(best))
        knots = np.max(np.abs(p), axis=1)
        reach = np.maximum(np.maximum(knots[:-1], knots[1:]), np.max(np.abs(P), axis=(1, 2)))  # per interval
        return float(best.reshape(-1)[idx]), float(ts[idx]), reach

    # -- construction from a file ---------------------------------------------------
    @classmethod
    def from_csv(cls, path: str | PathLike[str], interpolation: str = "cubic",
                 max_deviation: float | None = 0.25) -> "CsvTrajectory":
        """Read a CSV file with a header row.

        Columns: ``t, x, y, z`` [s, m, NED] and either ``qw, qx, qy, qz`` (scalar-first
        quaternion, reference -> NED; normalised here, non-zero) or
        ``roll_deg, pitch_deg, yaw_deg`` (ZYX Euler angles in degrees - the only place
        degrees are accepted). Lines starting with ``#`` and blank lines are ignored.
        Column order is free; unknown or duplicated columns are rejected.
        ``interpolation`` and ``max_deviation`` are those of the class.
        """
        from ..io.files import MAX_CSV_BYTES, MAX_CSV_ROWS, csv_number, read_text

        try:
            text = read_text(path, "CSV track", MAX_CSV_BYTES)  # missing, not a regular file, too large, not UTF-8
        except InputFileError as exc:
            raise InputFileError(
                f"path: expected a readable CSV file, got {describe(str(path))} ({str(exc).split(': ', 1)[-1]})"
            ) from None
        lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        if len(lines) > MAX_CSV_ROWS + 1:
            raise ConfigError(
                f"{path}: {len(lines) - 1} data rows, more than the limit of {MAX_CSV_ROWS} (docs/failures.md); "
                f"resample the track"
            )
        try:
            rows = list(csv.reader(lines))
        except csv.Error as exc:
            raise ConfigError(f"{path}: not a valid CSV file ({exc})") from None
        if not rows:
            raise ConfigError(f"{path}: expected a header row and data rows, got an empty file")
        header = [h.strip() for h in rows[0]]
        unknown = [h for h in header if h not in CSV_COLUMNS]
        if unknown:
            raise ConfigError(
                f"{path}: columns: unknown column(s) {unknown}; expected only {list(CSV_COLUMNS)}"
            )
        dup = sorted({h for h in header if header.count(h) > 1})
        if dup:
            raise ConfigError(f"{path}: columns: expected each column once, got duplicates {dup}")
        missing = [h for h in _POSITION_COLUMNS if h not in header]
        if missing:
            raise ConfigError(f"{path}: columns: missing required column(s) {missing}; header is {header}")
        has_q = [h in header for h in _QUAT_COLUMNS]
        has_e = [h in header for h in _EULER_COLUMNS]
        if any(has_q) and any(has_e):
            raise ConfigError(
                f"{path}: columns: expected either {list(_QUAT_COLUMNS)} or {list(_EULER_COLUMNS)}, got both"
            )
        if not any(has_q) and not any(has_e):
            raise ConfigError(
                f"{path}: columns: expected attitude columns {list(_QUAT_COLUMNS)} or {list(_EULER_COLUMNS)}, "
                f"got header {header}"
            )
        att_cols = _QUAT_COLUMNS if any(has_q) else _EULER_COLUMNS
        missing = [h for h in att_cols if h not in header]
        if missing:
            raise ConfigError(f"{path}: columns: missing attitude column(s) {missing}; header is {header}")

        data = np.empty((len(rows) - 1, len(header)))
        for r, row in enumerate(rows[1:], start=1):
            if len(row) != len(header):
                raise ConfigError(
                    f"{path}: data row {r}: expected {len(header)} values to match the header, got {len(row)}"
                )
            for c, cell in enumerate(row):
                try:
                    data[r - 1, c] = csv_number(cell)
                except ValueError:
                    raise ConfigError(
                        f"{path}: data row {r}, column {header[c]}: expected a number, got {describe(cell.strip())}"
                    ) from None
                if not math.isfinite(data[r - 1, c]):
                    raise ConfigError(
                        f"{path}: data row {r}, column {header[c]}: expected a finite number, got {describe(cell.strip())}"
                    )
        col = {h: data[:, i] for i, h in enumerate(header)}
        if data.shape[0] < _MIN_ROWS:
            raise ConfigError(f"{path}: expected at least {_MIN_ROWS} data rows, got {data.shape[0]}")
        t = col["t"]
        p = np.stack([col["x"], col["y"], col["z"]], axis=1)
        if att_cols is _QUAT_COLUMNS:
            q = np.stack([col[h] for h in _QUAT_COLUMNS], axis=1)
            with np.errstate(over="ignore"):
                norms = np.linalg.norm(q, axis=1)
            if not np.all(np.isfinite(norms)):  # cells past ~1.3e154: the norm overflows, scipy's "zero norm"
                r = int(np.argmax(~np.isfinite(norms))) + 1
                raise ConfigError(f"{path}: data row {r}: qw, qx, qy, qz: expected a quaternion whose norm is a "
                                  f"finite number, got {describe(q[r - 1].tolist())}")
            if np.any(norms < 1e-9):
                r = int(np.argmax(norms < 1e-9)) + 1
                raise ConfigError(
                    f"{path}: data row {r}: qw, qx, qy, qz: expected a non-zero quaternion, got {q[r - 1].tolist()}"
                )
            q = q / norms[:, None]
            from scipy.spatial.transform import Rotation

            R = Rotation.from_quat(q, scalar_first=True).as_matrix()
        else:
            rpy = np.radians(np.stack([col[h] for h in _EULER_COLUMNS], axis=1))  # degrees only at this edge
            R = euler_zyx_to_matrix(rpy)
        try:
            return cls(t, p, R, source=str(path), interpolation=interpolation, max_deviation=max_deviation)
        except ConfigError as exc:
            raise type(exc)(f"{path}: {exc}") from None

    # -------------------------------------------------------------------------------
    @property
    def t_start(self) -> float:
        """First knot time [s]."""
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        """Last knot time [s]."""
        return float(self.t[-1])

    def position_bound(self, t_end: float | None = None) -> float:
        """The largest ``|coordinate|`` [m] of the knots and of the spline at 16 points per
        interval (the samples of :attr:`knot_deviation`) over the intervals that start before
        ``t_end`` [s] (all of them for None): a sampled maximum, within ~2 % of the spline's own
        between its samples (well inside the margin of ``sim.simulate.REFERENCE_REACH``, half
        the divergence limit). A run of 4 s is not refused for where the file goes at 8 s."""
        t_end = check_t_end(self, t_end)
        if t_end is None or t_end >= self.t_end:
            return float(np.max(self._reach))
        full = int(np.searchsorted(self.t, t_end, side="right")) - 1  # intervals wholly before t_end
        part = np.asarray(self._pos(np.linspace(self.t[max(full, 0)], max(t_end, self.t_start), 17)))
        # the interval t_end falls in, sampled up to t_end only (a 4.5 s run had been refused for 60 s)
        return max(float(np.max(self._reach[:full])) if full > 0 else 0.0, float(np.max(np.abs(part))))

    def time_span(self) -> tuple[float, float]:
        """``(t_start, t_end)``: the knots' span, outside which the track is not defined."""
        return self.t_start, self.t_end

    def sample(self, t: float) -> ReferenceSample:
        t = check_time("CsvTrajectory.sample: t", t, self.t_start, self.t_end)
        p = self._pos(t)
        dp = self._pos(t, 1)
        ddp = self._pos(t, 2)
        R = project_so3(self._rot(t).as_matrix())
        omega = np.asarray(self._rot(t, 1), dtype=float)  # body rate: R^T R' = hat(omega_r), eq. (3)
        domega = np.asarray(self._rot(t, 2), dtype=float)  # body angular acceleration (see module docstring)
        nu = R.T @ dp  # eq. (3): p' = R nu_r0
        dnu = R.T @ ddp - cross(omega, nu)  # d/dt (R^T p') with R' = R hat(omega_r), eq. (3)
        return ReferenceSample(np.asarray(p, dtype=float), R, nu, omega, dnu, domega)

    def describe(self) -> str:
        return (f"interpolated track from {self.source} ({self.t.size} knots, {self.t_start:g}-{self.t_end:g} s"
                + (", pchip)" if self.interpolation == "pchip" else ")"))
