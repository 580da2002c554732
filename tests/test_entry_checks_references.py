"""Bad arguments to the public entry points of trajectories, geometry, disturbances and
control.gains give an auvtrack error naming the argument (issue 7: every bad input a
clean error, no silently accepted nonsense).

Three layers:

* ``CASES``: one valid call of every public constructor / function, with the kind of each
  argument. ``test_nonsense_is_refused`` feeds every argument the values that can never
  mean anything (None where None is not a default, ``"1"``, ``True``, ``1+0j``, NaN, inf,
  an object) and requires an :class:`~auvtrack.errors.AuvtrackError` whose message names
  the argument. ``test_edge_values_are_accepted_or_refused_cleanly`` feeds -1, 0, +-1e308,
  empty lists and wrong shapes and requires either acceptance or such an error - never a
  raw TypeError / ValueError / OverflowError from numpy.
* ``DEFECTS``: the explicit table ``(callable, expected error, match)`` of the defects the
  API fuzz found, and of the value rules (estimate0 inside P, tether length > 0, ...).
* ``sample(t)`` / ``__call__(t, ...)`` with a time that is not a finite real number.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import auvtrack.disturbances as D
import auvtrack.geometry as G
import auvtrack.trajectories as T
from auvtrack.control import GeometricGains, LogShaping, SaturatedPotential
from auvtrack.control.gains import GAIN_RANGE, morse_gradient_max
from auvtrack.errors import AuvtrackError, ConfigError, DimensionError, GainError, ParameterError
from auvtrack.models import load_vehicle

VEH = load_vehicle("bluerov2_heavy")
E = np.eye(3)
NAN, INF = float("nan"), float("inf")


class _Obj:
    def __repr__(self) -> str:
        return "<obj>"


# -- the valid calls ----------------------------------------------------------------------
# (id, factory, valid kwargs, {argument: (kind, text the message must contain)})
# kinds: "num" scalar, "vec" array, "bool", "str", "obj" (an object of a given type)
_T11 = np.arange(6.0)
_CSV = dict(t=_T11, p_n=np.c_[_T11, 0 * _T11, 0 * _T11 + 1], R_nr=np.repeat(E[None], 6, 0))
_WP = dict(waypoints=[[0, 0, 1], [5, 0, 1], [5, 5, 1]], max_speed=0.5, max_acceleration=0.2, tolerance=0.3)
_CH = dict(P=[1e-2, 1e-2, 1e-2], estimate0=[5.0, 0, 0], eps=0.05, name="force")
_IM = D.InternalModel(D.ConingChannel(**_CH), D.ConingChannel(P=1.0, estimate0=[0, 0, 0.2], eps=0.05, name="torque"))
_GM = D.GaussMarkovChannel(mean=0.2, sigma=0.05, mu=0.1, min=0.0, max=0.5)


def _n(*names, kind="num"):
    return {n: (kind, n) for n in names}


def _v(*names):
    return _n(*names, kind="vec")


CASES = [
    ("StationKeeping", T.StationKeeping, dict(p_n=[1, 2, 3], R_nr=E), _v("p_n", "R_nr")),
    ("ConstantTwist", T.ConstantTwist, dict(p0_n=[0, 0, 0], R0_nr=E, nu_r0=[1, 0, 0], omega_r=[0, 0, 0.1]),
     _v("p0_n", "R0_nr", "nu_r0", "omega_r")),
    ("ConstantTwist.line", T.ConstantTwist.line, dict(p0_n=[0, 0, 0], R0_nr=E, speed=1.0),
     {**_v("p0_n", "R0_nr"), **_n("speed")}),
    ("ConstantTwist.helix", T.ConstantTwist.helix,
     dict(center_n=[0, 0, 0], radius=2.0, speed=0.3, climb_rate=0.0, heading=0.0, clockwise=True),
     {**_v("center_n"), **_n("radius", "speed", "climb_rate", "heading"), "clockwise": ("bool", "clockwise")}),
    ("ConstantTwist.circle", T.ConstantTwist.circle, dict(center_n=[0, 0, 0], radius=2.0, speed=0.3),
     {**_v("center_n"), **_n("radius", "speed")}),
    ("Helix", T.Helix, dict(radius=2.0, angular_rate=0.1, climb_rate=0.0, center=[0, 0], z0=0.0, phase=0.0),
     {**_n("radius", "angular_rate", "climb_rate", "z0", "phase"), **_v("center")}),
    ("FigureEight", T.FigureEight, dict(amplitude_x=8.0, amplitude_y=8.0, angular_rate=0.04, center=[0, 0, 5],
                                        depth_amplitude=1.0),
     {**_n("amplitude_x", "amplitude_y", "angular_rate", "depth_amplitude"), **_v("center")}),
    ("Sinusoid", T.Sinusoid, dict(amplitude=0.1, frequency=0.02, phase=0.0, offset=0.0, rate=0.0),
     _n("amplitude", "frequency", "phase", "offset", "rate")),
    ("CurveTrajectory", T.CurveTrajectory, dict(curve=T.Helix(2.0, 0.1), yaw_offset=0.0),
     {"curve": ("obj", "curve"), **_n("yaw_offset")}),
    ("figure_eight", T.figure_eight, dict(),
     {**_n("amplitude_x", "amplitude_y", "angular_rate", "depth_amplitude", "roll_frequency", "pitch_frequency",
           "yaw_offset"), **_v("center_n")}),
    ("helix_with_attitude", T.helix_with_attitude, dict(),
     {**_n("radius", "speed", "climb_rate", "roll_frequency", "pitch_frequency", "z0", "yaw_offset"),
      **_v("center"), "clockwise": ("bool", "clockwise")}),
    ("AttitudeFlip", T.AttitudeFlip, dict(p0_n=[0, 0, 0], R0_nr=E, axis=[1, 0, 0], duration=5.0, theta_final=1.0,
                                          t_start=0.0, velocity_n=[0, 0, 0]),
     {**_v("p0_n", "R0_nr", "axis", "velocity_n"), **_n("duration", "theta_final", "t_start")}),
    ("septic_profile", T.septic_profile, dict(tau=0.5), _n("tau")),
    ("ThrustSchedule", T.ThrustSchedule,
     dict(params=VEH, p0_n=[0, 0, 0], R0_nr=E, nu0=[0, 0, 0], omega0=[0, 0, 0],
          schedule=[(0.0, [1.0, 0, 0], [0, 0, 0])], duration=0.5),
     {**_v("p0_n", "R0_nr", "nu0", "omega0"), **_n("duration"), "params": ("obj", "params"),
      "schedule": ("vec", "schedule")}),
    ("CsvTrajectory", T.CsvTrajectory, _CSV, _v("t", "p_n", "R_nr")),
    ("WaypointMission", T.WaypointMission, _WP,
     {**_v("waypoints"), **_n("max_speed", "max_acceleration", "tolerance", "turn_radius", "max_lateral_acceleration",
                              "max_yaw_rate", "yaw"), "speeds": ("vec", "speeds"), "heading": ("str", "heading")}),
    ("lawnmower_waypoints", T.lawnmower_waypoints, dict(origin=[0, 0], length=10, width=4, line_spacing=2, depth=3),
     {**_v("origin"), **_n("length", "width", "line_spacing", "depth", "orientation", "side")}),
    ("survey", T.survey, dict(origin=[0, 0], length=20, width=8, line_spacing=4, depth=3, max_speed=0.4,
                              max_acceleration=0.05, tolerance=0.5, turn_radius=1.0),
     {**_v("origin"), **_n("length", "width", "line_spacing", "depth", "max_speed", "max_acceleration",
                           "tolerance", "turn_radius")}),
    ("attitudes_from_headings", T.attitudes_from_headings, dict(headings=[0.0, 1.0]), _v("headings")),
    ("sample_many", T.sample_many, dict(traj=T.StationKeeping([0, 0, 0]), times=[0.0, 1.0]),
     {"traj": ("obj", "traj"), **_v("times")}),
    # geometry
    *[(f"geometry.{f}", getattr(G, f), dict(w=[0.1, 0.2, 0.3]), {"w": ("vec", "")}) for f in ("hat", "exp_so3")],
    ("geometry.cross", G.cross, dict(a=[1.0, 0, 0], b=[0, 1.0, 0]), {"a": ("vec", "a"), "b": ("vec", "b")}),
    ("geometry.dexp_inv_so3", G.dexp_inv_so3, dict(u=[0.1, 0, 0], w=[0, 0.1, 0]), _v("u", "w")),
    ("geometry.vee", G.vee, dict(W=G.hat([1, 2, 3])), {"W": ("vec", "")}),
    *[(f"geometry.{f}", getattr(G, f), dict(R=G.rot_z(0.3)), {"R": ("vec", "")})
      for f in ("log_so3", "rotation_angle", "matrix_to_quat_wxyz", "matrix_to_euler_zyx")],
    ("geometry.project_so3", G.project_so3, dict(A=E), {"A": ("vec", "")}),
    ("geometry.euler_zyx_to_matrix", G.euler_zyx_to_matrix, dict(rpy=[0.1, 0.2, 0.3]), {"rpy": ("vec", "")}),
    ("geometry.quat_wxyz_to_matrix", G.quat_wxyz_to_matrix, dict(q=[1.0, 0, 0, 0]), {"q": ("vec", "quaternion")}),
    *[(f"geometry.{f}", getattr(G, f), dict(angle=0.3), {"angle": ("num", "angle")}) for f in ("rot_x", "rot_y", "rot_z")],
    ("geometry.random_rotations", G.random_rotations, dict(n=2, rng=np.random.default_rng(0)),
     {"n": ("num", "n"), "rng": ("obj", "rng")}),
    ("geometry.exp_se3", G.exp_se3, dict(omega=[0.1, 0, 0], v=[1.0, 0, 0]), _v("omega", "v")),
    *[(f"geometry.{f}", getattr(G, f), dict(R=G.rot_z(0.3), p=[1.0, 0, 0]), {"R": ("vec", "R"), "p": ("vec", "p")})
      for f in ("log_se3", "se3_matrix", "se3_inverse")],
    # disturbances
    ("ConstantCurrent", D.ConstantCurrent, dict(v_c_n=[0.1, 0, 0], max_speed=0.2),
     {"v_c_n": ("vec", "velocity_n"), **_n("max_speed")}),
    ("GaussMarkovChannel", D.GaussMarkovChannel, dict(mean=0.2, sigma=0.05, mu=0.1, min=0.0, max=0.5),
     _n("mean", "sigma", "mu", "min", "max")),
    ("GaussMarkovCurrent", D.GaussMarkovCurrent, dict(speed=_GM, duration=1.0, seed=1, step=0.1),
     {**_n("duration", "step", "seed"), "speed": ("obj", "speed")}),
    ("DepthProfileCurrent", D.DepthProfileCurrent, dict(depths=[0.0, 10.0], velocities_n=[[0.1, 0, 0], [0.2, 0, 0]],
                                                         max_speed=0.3),
     {"depths": ("vec", "current."), "velocities_n": ("vec", "velocities_n"), **_n("max_speed")}),
    ("ConingChannel", D.ConingChannel, dict(**_CH, Xi0=[0, 0, 0.1], zeta=[0, 0, 0.01], kappa=0.0),
     {**_v("P", "estimate0", "Xi0", "zeta"), **_n("eps", "kappa"), "name": ("str", "name")}),
    ("InternalModel", D.InternalModel, dict(force=_IM.force, torque=_IM.torque),
     {"force": ("obj", "force"), "torque": ("obj", "torque")}),
    ("InternalModelDisturbance", D.InternalModelDisturbance, dict(model=_IM, b_amplitude=0.1, b_frequency=0.01),
     {"model": ("obj", "model"), **_n("b_amplitude", "b_frequency", "scale"),
      **_v("transient_force", "transient_torque")}),
    ("InternalModelDisturbance.violating", D.InternalModelDisturbance.violating, dict(model=_IM, margin=0.1),
     _n("margin")),
    ("mismatched", D.mismatched, dict(params=VEH, M=0.1, J=0.1, damping=0.1, W=0.01, B=0.01, r_B=0.1),
     {"params": ("obj", "params"), **_n("M", "J", "damping", "W", "B", "r_B")}),
    ("mismatch_report", D.mismatch_report, dict(plant=VEH, model=VEH), {"plant": ("obj", "plant"),
                                                                       "model": ("obj", "model")}),
    ("MeasurementNoise", D.MeasurementNoise,
     dict(position_std=0.01, attitude_std=0.0, velocity_std=0.0, angular_velocity_std=0.0, seed=1),
     {**_v("position_std", "attitude_std", "velocity_std", "angular_velocity_std"), **_n("seed")}),
    ("NoiseSampler", D.NoiseSampler, dict(noise=D.MeasurementNoise(0.01, 0.0, 0.0, 0.0, seed=1)),
     {"noise": ("obj", "noise")}),
    ("ConstantWrench", D.ConstantWrench, dict(force_b=[1.0, 0, 0], torque_b=[0, 0, 0.1], max_force=2.0, max_torque=1.0),
     {**_v("force_b", "torque_b"), **_n("max_force", "max_torque")}),
    ("ConstantWorldForce", D.ConstantWorldForce, dict(force_n=[1.0, 0, 0], torque_b=[0, 0, 0.1]),
     _v("force_n", "torque_b")),
    ("StepWrench", D.StepWrench, dict(steps=[(0.0, [1.0, 0, 0], [0, 0, 0]), (1.0, [0, 0, 0], [0, 0, 0])]),
     {"steps": ("vec", "steps")}),
    ("SinusoidWrench", D.SinusoidWrench, dict(force_amplitude=[1.0, 0, 0], torque_amplitude=[0, 0, 0], frequency=0.1,
                                              phase=0.0, bias_force=[0, 0, 0], bias_torque=[0, 0, 0]),
     {**_v("force_amplitude", "torque_amplitude", "bias_force", "bias_torque"), **_n("frequency", "phase")}),
    ("TetherDrag", D.TetherDrag, dict(attachment_b=[-0.5, 0, 0], diameter=0.01, length=50.0, drag_coefficient=1.2,
                                      rho=1025.0, max_speed=1.0),
     {**_v("attachment_b"), **_n("diameter", "length", "drag_coefficient", "rho", "max_speed")}),
    ("SumOfWrenches", D.SumOfWrenches, dict(parts=[D.ConstantWrench([1.0, 0, 0])]), {"parts": ("vec", "parts")}),
    # control.gains
    ("LogShaping", LogShaping, dict(scale=1.0), _n("scale")),
    ("SaturatedPotential", SaturatedPotential, dict(scale=1.0), _n("scale")),
    ("SaturatedPotential.for_force_bound", SaturatedPotential.for_force_bound, dict(force=10.0, N=20.0),
     {**_n("force"), "N": ("vec", "N")}),
    ("GeometricGains", GeometricGains, dict(K=[2, 3, 4], L_nu=40, L_omega=4, N=20),
     {**_v("K", "L_nu", "L_omega", "N"), "shaping": ("obj", "shaping"), "potential": ("obj", "potential")}),
    ("morse_gradient_max", morse_gradient_max, dict(K=[1.0, 2.0, 3.0]), _v("K")),
]

# Geometry messages describe the argument ("rotation vector", "hat argument"): an empty
# expected text only requires some message.
_NONSENSE = {
    "None": None, "str": "1", "bool": True, "complex": 1 + 0j, "nan": NAN, "inf": INF, "object": _Obj(),
}
_NONSENSE_VEC = {
    "strs": ["1", "0", "0"], "bools": [True, False, True], "complex array": [1j, 0, 0],
    "nan entry": [NAN, 0, 0], "inf entry": [0, INF, 0], "ragged": [1.0, [2.0], 3.0], "dict": {"a": 1},
}
# ("mixed bool" [True, 0, 0] and the int 10**400 are probed in test_shared_validator_gaps:
# validation.real_array / as_float, not files of this change, let them through.)
_EDGE = {"-1": -1, "0": 0, "1e308": 1e308, "-1e308": -1e308, "empty": [], "len2": [1.0, 2.0],
         "(1,3)": [[1.0, 2.0, 3.0]]}
# The maps the integrators call every step let NaN/inf through (a diverging state must reach
# the simulator's divergence check): for them NaN and inf are edge values, not nonsense.
_HOT = {"geometry.hat", "geometry.exp_so3", "geometry.cross", "geometry.dexp_inv_so3", "geometry.vee",
        "geometry.log_so3", "geometry.rotation_angle", "geometry.matrix_to_quat_wxyz"}
_NONFINITE = {"nan": NAN, "inf": INF, "nan entry": [NAN, 0, 0], "inf entry": [0, INF, 0]}


def _defaults(fn):
    import inspect

    try:
        return {k: p.default for k, p in inspect.signature(fn).parameters.items()}
    except (TypeError, ValueError):
        return {}


def _nonsense_params():
    out = []
    for cid, fn, kw, args in CASES:
        defaults = _defaults(fn)
        for arg, (kind, text) in args.items():
            values = dict(_NONSENSE)
            if defaults.get(arg, 0) is None:  # None is the documented "not given"
                values.pop("None")
            if kind == "bool":
                values.pop("bool")
            if kind == "vec":
                values.update(_NONSENSE_VEC)
            if kind == "obj":
                values = {"None": None, "str": "1", "object": _Obj(), "int": 5}
                if defaults.get(arg, 0) is None:
                    values.pop("None")
            if kind == "str":
                values = {k: v for k, v in values.items() if k != "str"}
            if cid in _HOT:
                values = {k: v for k, v in values.items() if k not in _NONFINITE}
            for vid, v in values.items():
                out.append(pytest.param(fn, kw, arg, v, text, id=f"{cid}.{arg}={vid}"))
    return out


def _edge_params():
    out = []
    for cid, fn, kw, args in CASES:
        for arg, (kind, text) in args.items():
            if kind in ("obj", "str"):
                continue
            for vid, v in {**_EDGE, **(_NONFINITE if cid in _HOT else {})}.items():
                out.append(pytest.param(fn, kw, arg, v, text, id=f"{cid}.{arg}={vid}"))
    return out


def _call(fn, kw, arg, value):
    return fn(**{**kw, arg: value})


@pytest.mark.parametrize("fn, kw", [pytest.param(fn, kw, id=cid) for cid, fn, kw, _ in CASES])
def test_every_valid_call_of_the_table_is_accepted(fn, kw):
    """The probes below change one argument of a call that works."""
    fn(**kw)


@pytest.mark.parametrize("fn, kw, arg, value, text", _nonsense_params())
def test_nonsense_is_refused(fn, kw, arg, value, text):
    with pytest.raises(AuvtrackError) as exc:
        _call(fn, kw, arg, value)
    assert text in str(exc.value), str(exc.value)
    assert ": expected " in str(exc.value), str(exc.value)


@pytest.mark.parametrize("fn, kw, arg, value, text", _edge_params())
def test_edge_values_are_accepted_or_refused_cleanly(fn, kw, arg, value, text):
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        try:
            _call(fn, kw, arg, value)
        except AuvtrackError as exc:
            assert text in str(exc), str(exc)
    # an overflow on the way in these modules is not "accepted" (validation.spd_matrix warns
    # on inf * I before it refuses: not a file of this change)
    ours = [w for w in caught if any(f"auvtrack/{d}/" in w.filename for d in ("trajectories", "geometry",
                                                                             "disturbances"))]
    assert not ours, [f"{w.filename}:{w.lineno}: {w.message}" for w in ours]


def test_shared_validator_mixed_bool():
    with pytest.raises(ConfigError, match="p_n"):
        T.StationKeeping([True, 0, 0])


def test_shared_validator_huge_int():
    with pytest.raises(ParameterError, match="speed"):
        T.ConstantTwist.line([0, 0, 0], E, 10**400)


# -- the explicit table ---------------------------------------------------------------------

def _flip():
    return T.AttitudeFlip(np.zeros(3), E, [1, 0, 0], 5.0)


DEFECTS = [
    # strings, booleans, complex values silently converted (last session's fuzz)
    ("csv t strings", lambda: T.CsvTrajectory(**{**_CSV, "t": [str(x) for x in _T11]}), ConfigError,
     r"^t: expected knot times \[s\] \(real numbers\), got \['0.0'"),
    ("waypoints strings", lambda: T.WaypointMission(**{**_WP, "waypoints": [["0", "0", "1"], [5, 0, 1]]}),
     ConfigError, r"^waypoints: expected positions"),
    ("speeds bool", lambda: T.WaypointMission(**_WP, speeds=[True, 0.3]), ConfigError, r"^speeds: expected"),
    ("wrench complex", lambda: D.ConstantWrench(np.array([1 + 0j, 0, 0])), ConfigError, r"disturbance\.force_b"),
    ("current strings", lambda: D.ConstantCurrent(["1", "2", "3"]), ConfigError, r"current\.velocity_n"),
    ("noise string", lambda: D.MeasurementNoise("1", 0.0, 0.0, 0.0, seed=1), ConfigError,
     r"^noise\.position_std: expected a number or 3 numbers, got '1'"),
    ("noise bool", lambda: D.MeasurementNoise(True, 0.0, 0.0, 0.0, seed=1), ConfigError, r"^noise\.position_std"),
    ("depth profile strings", lambda: D.DepthProfileCurrent(["0", "10"], [[0.1, 0, 0], [0.2, 0, 0]]), ConfigError,
     r"current\.depths"),
    ("mismatch M string", lambda: D.mismatched(VEH, M="0.1"), ConfigError,
     r"^mismatch\.M: expected a finite number, got '0\.1'"),
    ("internal model P strings", lambda: D.ConingChannel(P=["1", "1", "1"], estimate0=[0, 0, 0]), ParameterError,
     r"^force\.P: expected"),
    ("hat strings", lambda: G.hat(["1", "0", "0"]), ConfigError, r"^hat argument: expected shape \(\.\.\., 3\) \(real"),
    ("exp_so3 bools", lambda: G.exp_so3([True, 0, 0]), ConfigError, r"^rotation vector: expected"),
    ("vee mixed bool", lambda: G.vee([[1, 0, 0], [0, 1, False], [0, 0, 1]]), ConfigError, r"^vee argument"),
    ("csv p_n mixed bool", lambda: T.CsvTrajectory(**{**_CSV, "p_n": [[True, 0, 0]] + _CSV["p_n"][1:].tolist()}),
     ConfigError, r"^p_n: expected positions"),
    ("exp_se3 inf", lambda: G.exp_se3([INF, 0, 0], [0, 0, 0]), ParameterError, r"^omega: expected"),
    ("thrust duration 1e308", lambda: T.ThrustSchedule(VEH, [0, 0, 0], E, [0, 0, 0], [0, 0, 0],
                                                       [(0.0, [1, 0, 0], [0, 0, 0])], 1e308), ConfigError,
     r"^duration: expected at most 100000 s"),
    ("Gauss-Markov duration 1e308", lambda: D.GaussMarkovCurrent(speed=_GM, duration=1e308, seed=1), ConfigError,
     r"^current\.step: expected at most 5e7 grid steps"),
    ("tether max_speed 1e308", lambda: D.TetherDrag([0, 0, 0], 0.01, 1.0, max_speed=1e308), ParameterError,
     r"^disturbance\.max_speed: expected a speed whose declared force bound"),
    ("waypoint turn_radius 1e308", lambda: T.WaypointMission(**_WP, turn_radius=1e308), ConfigError,
     r"^turn_radius: expected at most 1e\+07 m"),
    ("waypoint max_acceleration 1e308", lambda: T.WaypointMission(**{**_WP, "max_acceleration": 1e308}),
     ConfigError, r"^max_acceleration: expected at most 1e\+06 m/s\^2"),
    ("survey depth 1e308", lambda: T.lawnmower_waypoints([0, 0], 10, 4, 2, 1e308), ConfigError, r"^depth: expected"),
    ("violating margin 1e308", lambda: D.InternalModelDisturbance.violating(_IM, 1e308), ParameterError,
     r"^disturbance\.margin: expected at most 1e6"),
    ("random_rotations(1e400)", lambda: G.random_rotations(10**400, np.random.default_rng(0)), ConfigError,
     r"^n: expected an integer in \[0, 1e7\]"),
    ("figure_eight roll_frequency", lambda: T.figure_eight(roll_frequency="1"), ConfigError, r"^roll_frequency"),
    ("figure_eight center_n", lambda: T.figure_eight(center_n=[0, 0]), DimensionError, r"^center_n"),
    ("euler strings", lambda: G.euler_zyx_to_matrix("abc"), ConfigError, r"^Euler angles"),
    ("rot_x None", lambda: G.rot_x(None), ConfigError, r"^angle: expected an angle in rad"),
    ("helix clockwise 'no'", lambda: T.ConstantTwist.helix([0, 0, 0], 2.0, 0.3, 0.0, clockwise="no"), ConfigError,
     r"^clockwise: expected true or false, got 'no'"),
    ("helix_with_attitude clockwise 1", lambda: T.helix_with_attitude(clockwise=1), ConfigError, r"^clockwise"),
    ("survey side True", lambda: T.lawnmower_waypoints([0, 0], 10, 4, 2, 3, side=True), ConfigError, r"^side: "),
    # raw deep errors
    ("LogShaping(None)", lambda: LogShaping(None), GainError,
     r"^LogShaping\.scale: expected a positive finite number \[same unit as K\], got None"),
    ("LogShaping(True)", lambda: LogShaping(True), GainError, r"^LogShaping\.scale"),
    ("for_force_bound(None)", lambda: SaturatedPotential.for_force_bound(None, 20.0), GainError,
     r"^SaturatedPotential\.for_force_bound\.force: expected a positive finite number \[N\], got None"),
    ("SaturatedPotential(b'1')", lambda: SaturatedPotential(b"1"), GainError, r"^SaturatedPotential\.scale"),
    ("ConstantTwist.sample(1e300)", lambda: T.ConstantTwist.helix(np.zeros(3), 2.0, 0.3, 0.0).sample(1e300),
     ParameterError, r"^ConstantTwist\.sample: t: expected a finite time in s with \|t\| <= 1e\+12, got 1e\+300"),
    ("matrix_to_euler_zyx(nan)", lambda: G.matrix_to_euler_zyx(np.full((3, 3), NAN)), ParameterError,
     r"^rotation matrix: expected shape \(\.\.\., 3, 3\) of finite numbers"),
    ("matrix_to_euler_zyx(det -1)", lambda: G.matrix_to_euler_zyx(np.diag([1.0, 1, -1])), ParameterError,
     r"^rotation matrix: expected rotation matrices"),
    ("project_so3(nan)", lambda: G.project_so3(np.full((3, 3), NAN)), ParameterError, r"^matrix to project"),
    ("random_rotations(-1)", lambda: G.random_rotations(-1, np.random.default_rng(0)), ConfigError,
     r"^n: expected an integer in \[0, 1e7\], got -1"),
    ("random_rotations(rng=None)", lambda: G.random_rotations(2, None), ConfigError, r"^rng: expected"),
    ("cross strings", lambda: G.cross("abc", np.ones(3)), ConfigError, r"^cross: a: expected"),
    # accepted values that mean nothing
    ("thrust schedule t = -1", lambda: T.ThrustSchedule(VEH, [0, 0, 0], E, [0, 0, 0], [0, 0, 0],
                                                        [(-1.0, [1, 0, 0], [0, 0, 0])], 1.0), ConfigError,
     r"^schedule\[0\]\.t: expected the first switch time to be 0\.0 s, got -1\.0"),
    ("step wrench t = -1", lambda: D.StepWrench([(-1.0, [1, 0, 0], [0, 0, 0])]), ParameterError,
     r"^disturbance\.steps\[0\]\.t: expected a non-negative finite number, got -1\.0"),
    ("tether length 0", lambda: D.TetherDrag([0, 0, 0], 0.01, 0.0, max_speed=1.0), ParameterError,
     r"^disturbance\.length: expected a positive finite number, got 0\.0"),
    ("tether drag coefficient 0", lambda: D.TetherDrag([0, 0, 0], 0.01, 1.0, 0.0, max_speed=1.0), ParameterError,
     r"^disturbance\.drag_coefficient: expected a positive"),
    ("tether diameter 1e300", lambda: D.TetherDrag([0, 0, 0], 1e300, 1e300, max_speed=1.0), ParameterError,
     r"^disturbance\.diameter: expected 0\.0001 to 1 m, got 1e\+300"),
    ("mismatch J = 1e308", lambda: D.mismatched(VEH, J=1e308), ParameterError,
     r"^mismatch\.J: expected a fraction in \(-1, 1000\], got 1e\+308"),
    ("mismatch J = True", lambda: D.mismatched(VEH, J=True), ConfigError, r"^mismatch\.J: expected"),
    ("estimate0 outside P", lambda: D.ConingChannel(P=[1e-2, 1e-2, 1e-2], estimate0=[10.0, 1.0, 0.0]), ParameterError,
     r"^force\.estimate0: expected an estimate inside the bound set \(15\), estimate0' P estimate0 <= 1, "
     r"got \[10\.0, 1\.0, 0\.0\] with sqrt\(estimate0' P estimate0\) = 1\.00499"),
    ("torque estimate0 outside P", lambda: D.ConingChannel(P=4.0, estimate0=[0, 0, 0.6], name="torque"),
     ParameterError, r"^torque\.estimate0: expected an estimate inside the bound set \(15\)"),
    ("gains 1e308", lambda: GeometricGains(K=[2, 3, 4], L_nu=np.eye(3) * 1e308, L_omega=4, N=20), GainError,
     r"^GeometricGains\.L_nu: expected eigenvalues in \[1e-12, 1e\+12\] N s/m, got \[1e\+308"),
    ("gains subnormal", lambda: GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=1e-320, N=20), GainError,
     r"^GeometricGains\.L_omega: expected eigenvalues"),
    ("gains K huge", lambda: GeometricGains(K=[2, 3, 1e300], L_nu=40, L_omega=4, N=20), GainError,
     r"^GeometricGains\.K: expected positive finite numbers in \[1e-12, 1e\+12\] N m"),
    ("shaping class", lambda: GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20, shaping=LogShaping), GainError,
     r"^GeometricGains\.shaping: expected an instance"),
    ("sum of wrenches with a current", lambda: D.SumOfWrenches([D.ConstantCurrent([0.1, 0, 0])]), ConfigError,
     r"^disturbance\.parts\[0\]: expected a wrench disturbance"),
    ("CSV source None", lambda: T.CsvTrajectory(**_CSV, source=None), ConfigError, r"^source: expected"),
    ("headings empty", lambda: T.attitudes_from_headings([]), ConfigError, r"^headings: expected at least one"),
    ("InternalModel of wrenches", lambda: D.InternalModel(D.ConstantWrench([1, 0, 0]), _IM.torque), ConfigError,
     r"^InternalModel\.force: expected a ConingChannel"),
]


@pytest.mark.parametrize("call, error, match", [pytest.param(c, e, m, id=i) for i, c, e, m in DEFECTS])
def test_defect_table(call, error, match):
    with pytest.raises(error, match=match):
        call()


# -- what stays accepted ---------------------------------------------------------------------

def test_boundary_values_stay_accepted():
    """The rules refuse nonsense, not the boundary of the valid set."""
    # estimate0 on the ellipsoid (15): sqrt(e' P e) = 1 exactly
    ch = D.ConingChannel(P=[1e-2, 1e-2, 1e-2], estimate0=[6.0, 8.0, 0.0])
    assert ch.ellipsoid_ratio(ch.estimate0) == pytest.approx(1.0, abs=1e-15)
    # the extreme accepted gains
    lo, hi = GAIN_RANGE
    g = GeometricGains(K=[1e4, 2e4, hi], L_nu=hi, L_omega=lo, N=[lo, 1.0, hi])
    assert np.linalg.eigvalsh(g.N).tolist() == pytest.approx([lo, 1.0, hi], rel=1e-12)
    assert GeometricGains(K=[lo, 2 * lo, 3 * lo], L_nu=1, L_omega=1, N=1).K.tolist() == [lo, 2 * lo, 3 * lo]
    assert D.mismatched(VEH, J=1000.0).J == pytest.approx(1001.0 * VEH.J, rel=1e-12)
    assert D.StepWrench([(0.0, [1, 0, 0], [0, 0, 0])])(0.0, None, None, None, None)[0].tolist() == [1.0, 0.0, 0.0]
    assert T.StationKeeping([0, 0, 0]).sample(1e12).p_n.tolist() == [0.0, 0.0, 0.0]
    assert T.StationKeeping([0, 0, 0]).sample(-1e12).p_n.tolist() == [0.0, 0.0, 0.0]
    assert T.septic_profile(np.float64(0.5)) == T.septic_profile(0.5) == T.septic_profile(1 / 2)
    assert T.septic_profile(1) == (1.0, 0.0, 0.0)
    # a 0-d real array is a number (np.array([1.0]) of shape (1,) is not; see _BAD_T)
    assert np.array_equal(T.helix_with_attitude().sample(np.array(1.5)).R_nr, T.helix_with_attitude().sample(1.5).R_nr)
    with pytest.raises(ConfigError, match=r"^StationKeeping\.sample: t"):
        T.StationKeeping([0, 0, 0]).sample(np.array("1"))
    assert LogShaping(2).scale == 2.0 and isinstance(LogShaping(2).scale, float)
    # numpy integer and float scalars, and a 0-d... no: plain lists of ints are real numbers
    assert G.hat([1, 2, 3]).tolist() == G.hat(np.array([1.0, 2.0, 3.0])).tolist()
    assert np.array_equal(G.cross([1, 0, 0], [0, 1, 0]), [0.0, 0.0, 1.0])


def test_the_hot_maps_still_let_nan_through():
    """A diverging state must reach the simulator's divergence check as NaN (sim.simulate
    reports status "diverged"), not raise inside the integrator's exp / dexp^-1 / hat."""
    w = np.array([NAN, 0.0, 0.0])
    for out in (G.exp_so3(w), G.hat(w), G.dexp_inv_so3(w, w), G.log_so3(np.full((3, 3), NAN)), G.cross(w, w)):
        assert np.isnan(out).any()


def test_estimate0_rule_is_the_ellipsoid_of_15_for_a_full_P():
    """The refusal boundary of estimate0 is sqrt(e' P e) = 1 for a non-diagonal P: points
    just inside are accepted, just outside refused (1e-12 relative tolerance)."""
    P = np.array([[0.01, 0.002, 0.0], [0.002, 0.012, 0.0], [0.0, 0.0, 0.009]])
    rng = np.random.default_rng(5)
    for _ in range(20):
        d = rng.standard_normal(3)
        d /= math.sqrt(d @ P @ d)  # on the ellipsoid
        D.ConingChannel(P=P, estimate0=d * (1 - 1e-9))
        with pytest.raises(ParameterError, match=r"force\.estimate0"):
            D.ConingChannel(P=P, estimate0=d * (1 + 1e-9))


# -- sample(t) and __call__(t, ...) -------------------------------------------------------

def _trajectories():
    return {
        "StationKeeping": T.StationKeeping([0, 0, 0]),
        "ConstantTwist": T.ConstantTwist.helix([0, 0, 0], 2.0, 0.3, 0.1),
        "CurveTrajectory": T.helix_with_attitude(),
        "AttitudeFlip": _flip(),
        "ThrustSchedule": T.ThrustSchedule(VEH, [0, 0, 0], E, [0, 0, 0], [0, 0, 0], [(0.0, [1, 0, 0], [0, 0, 0])], 0.5),
        "CsvTrajectory": T.CsvTrajectory(**_CSV),
        "WaypointMission": T.WaypointMission(**_WP),
    }


TRAJ = _trajectories()
_BAD_T = {"nan": (NAN, ParameterError), "inf": (INF, ParameterError), "1e300": (1e300, ParameterError),
          "-1e13": (-1e13, ParameterError), "str": ("1", ConfigError), "None": (None, ConfigError),
          "bool": (True, ConfigError), "complex": (1 + 0j, ConfigError), "array": (np.array([1.0]), ConfigError)}


@pytest.mark.parametrize("name", sorted(TRAJ))
@pytest.mark.parametrize("bad", sorted(_BAD_T))
def test_sample_refuses_a_bad_time(name, bad):
    t, error = _BAD_T[bad]
    with pytest.raises(error, match=rf"^{name}\.sample: t: expected a finite time in s"):
        TRAJ[name].sample(t)


_STATE = (np.zeros(3), E, np.array([0.2, 0, 0]), np.zeros(3))


def _disturbances():
    wrenches = {
        "ConstantWrench": D.ConstantWrench([1.0, 0, 0]),
        "ConstantWorldForce": D.ConstantWorldForce([1.0, 0, 0]),
        "StepWrench": D.StepWrench([(0.0, [1.0, 0, 0], [0, 0, 0])]),
        "SinusoidWrench": D.SinusoidWrench([1.0, 0, 0], [0, 0, 0], 0.1),
        "TetherDrag": D.TetherDrag([-0.5, 0, 0], 0.01, 50.0, max_speed=1.0),
        "SumOfWrenches": D.SumOfWrenches([D.ConstantWrench([1.0, 0, 0])]),
        "InternalModelDisturbance": D.InternalModelDisturbance(_IM),
    }
    currents = {
        "ConstantCurrent": D.ConstantCurrent([0.1, 0, 0]),
        "GaussMarkovCurrent": D.GaussMarkovCurrent(speed=_GM, duration=10.0, seed=1),
        "DepthProfileCurrent": D.DepthProfileCurrent([0.0, 10.0], [[0.1, 0, 0], [0.2, 0, 0]]),
    }
    calls = {k: (lambda t, w=w: w(t, *_STATE)) for k, w in wrenches.items()}
    calls.update({k: (lambda t, c=c: c(t, np.zeros(3), np.zeros(3))) for k, c in currents.items()})
    return calls


DIST = _disturbances()


@pytest.mark.parametrize("name", sorted(DIST))
@pytest.mark.parametrize("bad", sorted(_BAD_T))
def test_disturbance_call_refuses_a_bad_time(name, bad):
    t, error = _BAD_T[bad]
    with pytest.raises(error, match=rf"^{name}: t: expected a finite time in s"):
        DIST[name](t)


@pytest.mark.parametrize("name", sorted(DIST))
def test_disturbance_call_same_value_for_every_real_time_type(name):
    ref = DIST[name](1.0)
    for t in (1, np.float64(1.0), np.int64(1)):
        for a, b in zip(ref, DIST[name](t)):
            assert np.array_equal(a, b)


def test_curve_and_profile_helpers_check_their_time():
    curve = T.Helix(2.0, 0.1)
    with pytest.raises(ConfigError, match=r"^Helix\.derivatives: t: expected a finite time"):
        curve.derivatives("1")
    with pytest.raises(ParameterError, match=r"^FigureEight\.derivatives: t: expected a finite time"):
        T.FigureEight(1.0, 1.0, 0.1).derivatives(NAN)
    with pytest.raises(ConfigError, match=r"^Sinusoid\.evaluate: t"):
        T.Sinusoid(0.1, 0.1).evaluate(None)
    with pytest.raises(ParameterError, match=r"^septic_profile: tau: expected a finite number, got nan"):
        T.septic_profile(NAN)
    with pytest.raises(ConfigError, match=r"^AttitudeFlip\.angle: t"):
        _flip().angle("2")
    with pytest.raises(ConfigError, match=r"^force\.closed_form: t"):
        _IM.force.closed_form(None)


def test_sample_is_the_guarded_body():
    """The guard wraps the unguarded body (its cost: benchmarks/bench_time_check.py, not a
    timed test: it failed under load)."""
    ref = T.StationKeeping([0, 0, 0])
    raw = T.StationKeeping.sample.__wrapped__
    a, b = ref.sample(1.5), raw(ref, 1.5)
    assert np.array_equal(a.p_n, b.p_n) and np.array_equal(a.R_nr, b.R_nr)
    with pytest.raises(ConfigError):
        ref.sample(float("nan"))


def test_overflowing_rotation_vectors_give_no_exception_in_a_step():
    """The integrator's maps get diverging states: an angle whose square overflows is not an
    exception in the middle of a step (sin of it had raised "math domain error"). exp_so3 gives
    the rotation (session 8: it had been NaN, which the fourth fuzz run flagged; the loop's
    divergence check is |state| > 1e6, not this NaN); dexp_inv_so3 still gives NaN."""
    R = G.exp_so3([1e300, 1e300, 0.0])
    assert G.is_rotation(R) and np.allclose(R @ [1.0, 1.0, 0.0], [1.0, 1.0, 0.0])  # about its own axis
    assert np.all(np.isnan(G.exp_so3([np.inf, 0.0, 0.0])))  # a non-finite vector: NaN for the divergence check
    assert np.all(np.isnan(G.dexp_inv_so3([1e300, 1e300, 0], [0, 0, 0])))
