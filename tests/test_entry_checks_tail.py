"""Bad arguments to the remaining public calls of disturbances, report, geometry, the
paper's rejection law and TrackingSummary give a specific auvtrack error naming the
argument, the value and what was expected (issue 7, the tail).

The probe table: (label, bad call, error type, regex on the message). Each entry was a
bare TypeError / ValueError / LinAlgError, or silently accepted, before the checks; the
test fails if the call is accepted or raises anything else. The tests after the table
show that the checks leave valid calls and their numbers as they were.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import auvtrack.disturbances as D
from auvtrack.control import PaperRejection, minimal_vbar_weight
from auvtrack.errors import ArgumentTypeError, ConfigError, DimensionError, GainError, InputFileError, ParameterError
from auvtrack.geometry import is_rotation, rot_z
from auvtrack.report import QUICK, FULL, ReportSettings, write_report
from auvtrack.sim import DeclaredBound, SimulationResult, TrackingSummary

NAN, INF = float("nan"), float("inf")
Z3, I3 = np.zeros(3), np.eye(3)
PROFILE = D.DepthProfileCurrent([0.0, 10.0], [[0.3, 0, 0], [0.1, 0, 0]])
FORCE = D.ConingChannel(P=np.eye(3) * 0.01, estimate0=[1.0, 0, 0])
MODEL = D.InternalModel(FORCE, D.ConingChannel(P=1.0, estimate0=[0, 0, 0.2], eps=0.05, name="torque"))
NOISE = D.MeasurementNoise(0.01, 0.002, 0.005, 0.001, seed=3)
SUMMARY = SimulationResult(np.arange(4) * 0.1, {"p_n": np.zeros((4, 3))}).summary()
SETTINGS = dict(quick=True, max_duration=30.0, dt=0.01, study_runs=300, newton_starts=100)


def _corrupt(**bad):
    args = dict(p_n=Z3, R_nb=I3, nu_b=Z3, omega_b=Z3)
    args.update(bad)
    return lambda: NOISE.sampler().corrupt(**args)


def _summary(**changes):
    return lambda: dataclasses.replace(SUMMARY, **changes)


def _report(**kw):
    return lambda: write_report("/nonexistent-folder-fix-tail7/report", **kw)


# (label, bad call, error type, message regex)
DEFECTS = [
    # -- DepthProfileCurrent ----------------------------------------------------------------
    ("velocity(None)", lambda: PROFILE.velocity(None), ConfigError,
     r"^DepthProfileCurrent\.velocity: z: expected a finite number, got None$"),
    ("velocity('5')", lambda: PROFILE.velocity("5"), ConfigError, r"^DepthProfileCurrent\.velocity: z: .*'5'"),
    ("velocity(nan)", lambda: PROFILE.velocity(NAN), ParameterError, r"^DepthProfileCurrent\.velocity: z: .*nan"),
    ("gradient([1, 2])", lambda: PROFILE.gradient([1.0, 2.0]), ConfigError, r"^DepthProfileCurrent\.gradient: z"),
    ("call p_n None", lambda: PROFILE(0.0, None, Z3), ConfigError,
     r"^DepthProfileCurrent: p_n: expected real numbers of shape \(3,\), got None$"),
    ("call p_n '123'", lambda: PROFILE(0.0, "123", Z3), ConfigError, r"^DepthProfileCurrent: p_n: .*'123'"),
    ("call dp_n (2,)", lambda: PROFILE(0.0, Z3, [1.0, 2.0]), DimensionError,
     r"^DepthProfileCurrent: dp_n: expected shape \(3,\)"),
    ("bound_ratio p_n None", lambda: PROFILE.bound_ratio(0.0, None), ConfigError,
     r"^DepthProfileCurrent\.bound_ratio: p_n"),
    ("from_csv bytes", lambda: D.DepthProfileCurrent.from_csv(b"current_profile.csv"), InputFileError,
     r"^depth profile: expected a file path \(a str or os\.PathLike\), got b'current_profile\.csv'$"),
    ("from_csv None", lambda: D.DepthProfileCurrent.from_csv(None), InputFileError, r"^depth profile: .*None"),
    # -- wrenches and noise ---------------------------------------------------------------------
    ("ConstantWorldForce R None", lambda: D.ConstantWorldForce([1.0, 0, 0])(0.0, Z3, None), ConfigError,
     r"^ConstantWorldForce: R_nb: expected real numbers of shape \(3, 3\), got None$"),
    ("ConstantWorldForce R (3,)", lambda: D.ConstantWorldForce([1.0, 0, 0])(0.0, Z3, Z3), DimensionError,
     r"^ConstantWorldForce: R_nb: expected shape \(3, 3\)"),
    ("corrupt complex p_n", _corrupt(p_n=np.array([1 + 0j, 0, 0])), ConfigError,
     r"^NoiseSampler\.corrupt: p_n: expected real numbers of shape \(3,\), got array\(\[1\.\+0\.j"),
    ("corrupt complex scalar", _corrupt(nu_b=1 + 0j), ConfigError, r"^NoiseSampler\.corrupt: nu_b: .*\(1\+0j\)"),
    ("corrupt R 'eye'", _corrupt(R_nb="eye"), ConfigError, r"^NoiseSampler\.corrupt: R_nb: .*'eye'"),
    ("corrupt bool omega", _corrupt(omega_b=[True, 0, 0]), ConfigError, r"^NoiseSampler\.corrupt: omega_b"),
    ("corrupt R (3,)", _corrupt(R_nb=Z3), DimensionError, r"^NoiseSampler\.corrupt: R_nb: expected shape \(3, 3\)"),
    # -- report ---------------------------------------------------------------------------
    ("QUICK.duration(None)", lambda: QUICK.duration(None), ConfigError,
     r"^ReportSettings\.duration: full: expected a positive finite number, got None$"),
    ("FULL.duration('10')", lambda: FULL.duration("10"), ConfigError, r"^ReportSettings\.duration: full: .*'10'"),
    ("QUICK.duration(nan)", lambda: QUICK.duration(NAN), ParameterError, r"^ReportSettings\.duration: full"),
    ("QUICK.duration(5, cap=-1)", lambda: QUICK.duration(5.0, -1.0), ParameterError,
     r"^ReportSettings\.duration: cap: expected a positive finite number, got -1\.0$"),
    ("ReportSettings quick=1", lambda: ReportSettings(**{**SETTINGS, "quick": 1}), ConfigError,
     r"^ReportSettings\.quick: expected true or false, got 1$"),
    ("ReportSettings dt=0", lambda: ReportSettings(**{**SETTINGS, "dt": 0.0}), ParameterError,
     r"^ReportSettings\.dt: expected a positive finite number, got 0\.0$"),
    ("ReportSettings study_runs=2.5", lambda: ReportSettings(**{**SETTINGS, "study_runs": 2.5}), ConfigError,
     r"^ReportSettings\.study_runs: expected an integer >= 1, got 2\.5$"),
    ("ReportSettings newton_starts=None", lambda: ReportSettings(**{**SETTINGS, "newton_starts": None}), ConfigError,
     r"^ReportSettings\.newton_starts"),
    ("write_report only=True", _report(only=True), ArgumentTypeError,
     r"^write_report: only: expected a list of section keys, some of \['lemma1'.*, or None, got True$"),
    ("write_report only='lemma1'", _report(only="lemma1"), ArgumentTypeError, r"^write_report: only: .*got 'lemma1'$"),
    ("write_report only=[1]", _report(only=[1]), ConfigError, r"^write_report: only: unknown section 1;"),
    ("write_report only=[]", _report(only=[]), ConfigError, r"^write_report: only: expected at least one section"),
    ("write_report quick='yes'", _report(quick="yes"), ConfigError,
     r"^write_report: quick: expected true or false, got 'yes'$"),
    ("write_report log='stderr'", _report(log="stderr"), ArgumentTypeError,
     r"^write_report: log: expected a callable log\(line\) or None, got 'stderr'$"),
    # -- the paper's rejection law ----------------------------------------------------------
    ("PaperRejection estimates=ones(2)", lambda: PaperRejection(MODEL, estimates=np.ones(2)), ConfigError,
     r"^rejection\.estimates: expected 'generator' or 'observer', got array\(\[1\., 1\.\]\)$"),
    ("PaperRejection model=FORCE", lambda: PaperRejection(FORCE), ArgumentTypeError,
     r"^rejection\.model: expected an InternalModel, got "),
    ("PaperRejection observer='x'", lambda: PaperRejection(MODEL, estimates="observer", observer="x"),
     ArgumentTypeError, r"^rejection\.observer: expected a MomentumObserver or None, got 'x'$"),
    ("minimal_vbar_weight L None", lambda: minimal_vbar_weight(FORCE, None), GainError,
     r"^minimal_vbar_weight: L: expected a number, 3 numbers or a 3x3 matrix, got None$"),
    ("minimal_vbar_weight L negative", lambda: minimal_vbar_weight(FORCE, -1.0), GainError,
     r"^minimal_vbar_weight: L: expected a positive definite matrix"),
    ("minimal_vbar_weight L not symmetric", lambda: minimal_vbar_weight(FORCE, [[1, 1, 0], [0, 1, 0], [0, 0, 1]]),
     GainError, r"^minimal_vbar_weight: L: expected a symmetric matrix"),
    ("minimal_vbar_weight L (2,2)", lambda: minimal_vbar_weight(FORCE, np.eye(2)), DimensionError,
     r"^minimal_vbar_weight: L: expected a number, 3 diagonal entries or a 3x3 matrix, got shape \(2, 2\)$"),
    ("minimal_vbar_weight ch None", lambda: minimal_vbar_weight(None, I3), ArgumentTypeError,
     r"^minimal_vbar_weight: ch: expected a ConingChannel, got None$"),
    # -- geometry -------------------------------------------------------------------------
    ("is_rotation atol nan", lambda: is_rotation(I3, atol=NAN), ParameterError,
     r"^is_rotation: atol: expected a finite non-negative number, got nan$"),
    ("is_rotation atol -1e-9", lambda: is_rotation(I3, atol=-1e-9), ParameterError, r"^is_rotation: atol: .*-1e-09$"),
    ("is_rotation atol inf", lambda: is_rotation(2 * I3, atol=INF), ParameterError, r"^is_rotation: atol: .*inf$"),
    ("is_rotation atol 10**400", lambda: is_rotation(I3, atol=10**400), ParameterError, r"^is_rotation: atol"),
    ("is_rotation atol '1e-6'", lambda: is_rotation(I3, atol="1e-6"), ConfigError, r"^is_rotation: atol: .*'1e-6'$"),
    ("is_rotation atol None", lambda: is_rotation(I3, atol=None), ConfigError, r"^is_rotation: atol: .*None$"),
    ("is_rotation atol True", lambda: is_rotation(I3, atol=True), ConfigError, r"^is_rotation: atol: .*True$"),
    # -- TrackingSummary ------------------------------------------------------------------
    ("summary error '1'", _summary(final_position_error="1"), ArgumentTypeError,
     r"^TrackingSummary\.final_position_error: expected a real number, got '1'$"),
    ("summary error None", _summary(peak_force=None), ArgumentTypeError, r"^TrackingSummary\.peak_force: .*None$"),
    ("summary error negative", _summary(rms_attitude_error_deg=-0.5), ParameterError,
     r"^TrackingSummary\.rms_attitude_error_deg: expected a number >= 0 \(or NaN when not recorded\), got -0\.5$"),
    ("summary error bool", _summary(peak_torque=True), ArgumentTypeError, r"^TrackingSummary\.peak_torque"),
    ("summary V complex", _summary(V_initial=1 + 0j), ArgumentTypeError, r"^TrackingSummary\.V_initial"),
    ("summary tolerance 0", _summary(position_tolerance=0.0), ParameterError,
     r"^TrackingSummary\.position_tolerance: expected a positive finite number, got 0\.0$"),
    ("summary tolerance nan", _summary(attitude_tolerance_deg=NAN), ParameterError,
     r"^TrackingSummary\.attitude_tolerance_deg"),
    ("summary settling inf", _summary(settling_time=INF), ParameterError, r"^TrackingSummary\.settling_time: .*inf$"),
    ("summary status 'done'", _summary(status="done"), ConfigError,
     r"^TrackingSummary\.status: expected one of \('completed', 'diverged', 'running'\), got 'done'$"),
    ("summary bounds str", _summary(declared_bounds="|F| <= 1 N"), ArgumentTypeError,
     r"^TrackingSummary\.declared_bounds: expected a tuple of DeclaredBound, got '\|F\| <= 1 N'$"),
    ("summary ratio -1", _summary(peak_bound_ratio=-1.0, bound_held=True), ParameterError,
     r"^TrackingSummary\.peak_bound_ratio: expected a non-negative finite number, got -1\.0$"),
    ("summary bound_held 'yes'", _summary(peak_bound_ratio=0.5, bound_held="yes"), ConfigError,
     r"^TrackingSummary\.bound_held: expected true or false, got 'yes'$"),
    ("summary bound_held without ratio", _summary(bound_held=True), ConfigError,
     r"^TrackingSummary\.bound_held: expected None exactly when peak_bound_ratio is None"),
    ("summary compensator None", _summary(compensator=None), ConfigError, r"^TrackingSummary\.compensator"),
    ("summary thrusters dict", _summary(thrusters={}), ArgumentTypeError,
     r"^TrackingSummary\.thrusters: expected a ThrusterUse or None"),
    ("summary critical point 'I'", _summary(critical_point="I"), ConfigError,
     r"^TrackingSummary\.critical_point: expected None or one of \('diag\(1,-1,-1\)'"),
    ("summary n_samples -1", _summary(n_samples=-1), ConfigError,
     r"^TrackingSummary\.n_samples: expected an integer >= 0, got -1$"),
    ("summary n_samples 4.0", _summary(n_samples=4.0), ConfigError, r"^TrackingSummary\.n_samples: .*4\.0$"),
]


@pytest.mark.parametrize("call, error, match", [pytest.param(c, e, m, id=i) for i, c, e, m in DEFECTS])
def test_defect_table(call, error, match):
    with pytest.raises(error, match=match):
        call()


# -- what stays accepted, with the same numbers --------------------------------------------------

@pytest.mark.parametrize("L, matrix", [pytest.param(40.0, 40.0 * I3, id="scalar"),
                                        pytest.param([20.0, 30.0, 40.0], np.diag([20.0, 30.0, 40.0]), id="diagonal")])
def test_minimal_vbar_weight_takes_L_as_the_gains_do(L, matrix):
    """A scalar or 3 diagonal entries (as GeometricGains accepts L_nu) give the weight of
    the matrix they stand for, and that c is the smallest with c eps P - L^-1/4 >= 0 (errata)."""
    c = minimal_vbar_weight(FORCE, L)
    assert c == minimal_vbar_weight(FORCE, matrix)
    M = c * FORCE.eps * FORCE.P - np.linalg.inv(matrix) / 4
    assert np.linalg.eigvalsh(M).min() == pytest.approx(0.0, abs=1e-12)


def test_is_rotation_keeps_its_answers_for_valid_tolerances():
    """0 and ints are tolerances; the verdict on a rotation perturbed by 1e-7 flips between
    atol = 1e-8 and 1e-6 exactly as before."""
    R = rot_z(0.3)
    S = R + 1e-7 * np.outer([1, 0, 0], [0, 1, 0])
    assert is_rotation(I3, atol=0) and is_rotation(I3, atol=np.float32(1e-3)) and is_rotation(R, atol=1)
    assert is_rotation(S, atol=1e-6) and not is_rotation(S, atol=1e-8)
    assert not is_rotation(np.full((3, 3), NAN), atol=1e-6)  # a matrix that is not a rotation is still False


def test_depth_profile_numbers_are_unchanged():
    """numpy scalars and ints are depths; velocity is the linear interpolant v(0) + z dv/dz
    inside the table, and the call along a path is (v(z), dv/dz dz/dt)."""
    z = np.float64(2.5)
    v = PROFILE.velocity(z)
    assert v.tolist() == PROFILE.velocity(2.5).tolist() == pytest.approx([0.3 - 0.02 * 2.5, 0, 0], abs=1e-15)
    assert PROFILE.velocity(20).tolist() == [0.1, 0.0, 0.0]
    vc, ac = PROFILE(0.0, [0, 0, 2.5], [0, 0, 0.5])
    assert vc.tolist() == v.tolist() and ac.tolist() == (PROFILE.gradient(2.5) * 0.5).tolist()


def test_hot_calls_let_a_nan_state_through():
    """A diverging state must reach the loop's divergence check, not raise in the current,
    the wrench or the noise."""
    vc, ac = PROFILE(0.0, np.array([0.0, 0.0, NAN]), np.array([0.0, 0.0, NAN]))
    assert vc.shape == ac.shape == (3,)
    f, _ = D.ConstantWorldForce([1.0, 0, 0])(0.0, Z3, np.full((3, 3), NAN))
    assert np.isnan(f).all()
    p, R, _, _ = NOISE.sampler().corrupt(np.full(3, NAN), I3, Z3, Z3)
    assert np.isnan(p).all() and is_rotation(R, atol=1e-9)


def test_lists_and_arrays_give_the_same_numbers():
    """The checks convert real lists exactly: the same noise draws and the same world force."""
    x = ([0.5, 1, 2], rot_z(0.4).tolist(), [0.1, 0, 0], [0, 0, 0.2])
    a = NOISE.sampler().corrupt(*x)
    b = NOISE.sampler().corrupt(*(np.array(v, dtype=float) for v in x))
    assert all(np.array_equal(u, w) for u, w in zip(a, b))
    w = D.ConstantWorldForce([1.0, 2.0, 0.0])
    assert np.array_equal(w(0.0, Z3, rot_z(0.4).tolist())[0], rot_z(0.4).T @ np.array([1.0, 2.0, 0.0]))


def test_summaries_of_runs_stay_valid():
    """The summaries SimulationResult.summary builds (NaN measures without samples) pass the
    checks, and a numpy integer count and a list of bounds are normalised."""
    empty = SimulationResult(np.zeros(0), {"p_n": np.zeros((0, 3))}).summary()
    assert empty.n_samples == 0 and math.isnan(empty.final_position_error)
    s = dataclasses.replace(SUMMARY, n_samples=np.int64(4), declared_bounds=[DeclaredBound("current", "|v_c| <= 1 m/s")],
                            peak_bound_ratio=np.float64(0.5), bound_held=np.True_, critical_point="diag(-1,-1,1)")
    assert (s.n_samples, type(s.n_samples), s.declared_bounds, s.bound_held) == (
        4, int, (DeclaredBound("current", "|v_c| <= 1 m/s"),), True)
    assert ReportSettings(**SETTINGS).duration(50.0) == QUICK.duration(50) == 30.0 and FULL.duration(50) == 50.0
