"""Bad arguments to the public entry points of models, actuators, the geometric controller,
the observer, the baselines, SimulationResult, read_result/save_result and the kernels'
front ends give a specific auvtrack error naming the argument (issue 7).

The probe table: (label, callable, expected error type, regex on the message). Each
callable is a bad call; the test fails if it is accepted or raises anything else.
"""

from __future__ import annotations

import numpy as np
import pytest

from auvtrack import GeometricController, GeometricGains, VehicleState, load_vehicle
from auvtrack.actuators import (IdealActuation, PseudoInverseAllocator, SaturatingAllocator, ThrusterActuators,
                                ThrusterLayout, thrusters_from_vehicle, weighted_error)
from auvtrack.control import MomentumObserver, ObserverCompensation
from auvtrack.control.baselines import CONTROLLERS, SlidingModeController
from auvtrack.control.geometric import ReferenceBounds
from auvtrack.errors import AuvtrackError, ConfigError, DimensionError, ParameterError, ResultFileError
from auvtrack.io import read_result, save_result
from auvtrack.models import (Provenance, Thruster, VehicleParams, body_accelerations, bundled_vehicles,
                             kinetic_energy, plant_rhs, spatial_impulse)
from auvtrack.models.params import check_rigid_inertia, vehicle_from_dict
from auvtrack.sim import SimulationResult
from auvtrack.sim.result import STATUSES, SummaryAccumulator
from auvtrack.trajectories import StationKeeping

ROV = load_vehicle("bluerov2_heavy")
GAINS = GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20)
CTRL = GeometricController(ROV, GAINS)
REF = StationKeeping(np.zeros(3))
SAMPLE = REF.sample(0.0)
INIT = VehicleState.make(p_n=[1.0, 0, 0])
ACT = thrusters_from_vehicle(ROV)
B12 = np.hstack([np.eye(6), np.eye(6)])
Z3 = np.zeros(3)
I3 = np.eye(3)
TH = ROV.thrusters[0]


def _res(t=None, **kw):
    t = np.arange(4) * 0.1 if t is None else t
    kw.setdefault("arrays", {"p_n": np.zeros((4, 3))})
    return SimulationResult(t, **kw)


RES = _res()


def _thruster(**kw):
    base = dict(name="T", position_b=[0, 0, 0], direction_b=[1, 0, 0], max_forward=1.0, max_reverse=1.0)
    base.update(kw)
    return Thruster(**base)


# (label, bad call, error type, message regex)
PROBES = [
    # -- models: VehicleParams --------------------------------------------------------
    ("VehicleParams thrusters='abc'", lambda: ROV.replace(thrusters="abc"), ConfigError,
     r"VehicleParams.thrusters: expected a sequence of Thruster, got 'abc'"),
    ("VehicleParams thrusters=[1]", lambda: ROV.replace(thrusters=[1]), ConfigError,
     r"VehicleParams.thrusters\[0\]: expected a Thruster, got 1"),
    ("VehicleParams thrusters=None", lambda: ROV.replace(thrusters=None), ConfigError, r"VehicleParams.thrusters"),
    ("VehicleParams duplicate thruster names", lambda: ROV.replace(thrusters=(TH, TH)), ParameterError,
     r"VehicleParams.thrusters: expected distinct thruster names, got \['T1'\]"),
    ("VehicleParams key=None", lambda: ROV.replace(key=None), ConfigError,
     r"VehicleParams.key: expected a non-empty string, got None"),
    ("VehicleParams key=''", lambda: ROV.replace(key=""), ConfigError, r"VehicleParams.key"),
    ("VehicleParams name=1", lambda: ROV.replace(name=1), ConfigError, r"VehicleParams.name: expected"),
    ("VehicleParams description=None", lambda: ROV.replace(description=None), ConfigError,
     r"VehicleParams.description: expected a string"),
    ("VehicleParams approximate='no'", lambda: ROV.replace(approximate="no"), ConfigError,
     r"VehicleParams.approximate: expected true or false, got 'no'"),
    ("VehicleParams approximate=1", lambda: ROV.replace(approximate=1), ConfigError, r"VehicleParams.approximate"),
    ("VehicleParams provenance=[]", lambda: ROV.replace(provenance=[1]), ConfigError,
     r"VehicleParams.provenance: expected a mapping"),
    ("VehicleParams sources={'a': 1}", lambda: ROV.replace(sources={"a": 1}), ConfigError,
     r"VehicleParams.sources: expected a mapping of names to strings"),
    ("VehicleParams mass='1'", lambda: ROV.replace(mass="1"), ConfigError, r"VehicleParams.mass: expected a positive"),
    ("VehicleParams mass=True", lambda: ROV.replace(mass=True), ConfigError, r"VehicleParams.mass"),
    ("VehicleParams mass=1+0j", lambda: ROV.replace(mass=1 + 0j), ConfigError, r"VehicleParams.mass"),
    ("VehicleParams mass=nan", lambda: ROV.replace(mass=float("nan")), ParameterError, r"VehicleParams.mass"),
    ("VehicleParams mass=inf", lambda: ROV.replace(mass=float("inf")), ParameterError, r"VehicleParams.mass"),
    ("VehicleParams mass=1e308", lambda: ROV.replace(mass=1e308), ParameterError, r"W = mass g.*finite"),
    ("VehicleParams mass=-1", lambda: ROV.replace(mass=-1), ParameterError, r"VehicleParams.mass"),
    ("VehicleParams mass=0", lambda: ROV.replace(mass=0), ParameterError, r"VehicleParams.mass"),
    ("VehicleParams inertia triangle", lambda: ROV.replace(inertia_cg=[1.0, 1.0, 3.0]), ParameterError,
     r"VehicleParams.inertia_cg: expected the inertia of a rigid body.*J1 \+ J2 >= J3.*\[1.0, 1.0, 3.0\]"),
    ("VehicleParams inertia []", lambda: ROV.replace(inertia_cg=[]), DimensionError, r"VehicleParams.inertia_cg"),
    ("VehicleParams inertia ['1']*3", lambda: ROV.replace(inertia_cg=["1", "2", "3"]), ParameterError,
     r"VehicleParams.inertia_cg"),
    ("VehicleParams r_B shape", lambda: ROV.replace(r_B=[0.0, 0.0]), DimensionError, r"VehicleParams.r_B"),
    ("VehicleParams damping -1", lambda: ROV.replace(linear_damping=[-1.0] * 6), ParameterError,
     r"VehicleParams.linear_damping"),
    # -- models: Thruster, Provenance -------------------------------------------------
    ("Thruster name=None", lambda: _thruster(name=None), ConfigError, r"Thruster.name: expected a non-empty string"),
    ("Thruster name=''", lambda: _thruster(name=" "), ConfigError, r"Thruster.name"),
    ("Thruster source=1", lambda: _thruster(source=1), ConfigError, r"Thruster.source: expected a string"),
    ("Thruster status=[]", lambda: _thruster(status=[]), ParameterError, r"Thruster.status"),
    ("Thruster direction '1'", lambda: _thruster(direction_b=["1", "0", "0"]), ConfigError, r"Thruster.direction_b"),
    ("Thruster max_forward=nan", lambda: _thruster(max_forward=float("nan")), ParameterError,
     r"Thruster.max_forward"),
    ("Thruster time_constant_s=0", lambda: _thruster(time_constant_s=0), ParameterError, r"Thruster.time_constant_s"),
    ("Provenance status", lambda: Provenance("kg", "s", "guess"), ConfigError, r"Provenance.status: expected one of"),
    ("Provenance unit=None", lambda: Provenance(None, "s", "measured"), ConfigError, r"Provenance.unit"),
    # -- models: plant functions ------------------------------------------------------
    ("body_accelerations params=None", lambda: body_accelerations(I3, Z3, Z3, Z3, Z3, None), ConfigError,
     r"body_accelerations: params: expected a VehicleParams .*got None"),
    ("body_accelerations R shape", lambda: body_accelerations(np.eye(2), Z3, Z3, Z3, Z3, ROV), DimensionError,
     r"body_accelerations: R_nb: expected shape \(3, 3\)"),
    ("body_accelerations nu strings", lambda: body_accelerations(I3, ["1", "0", "0"], Z3, Z3, Z3, ROV), ConfigError,
     r"body_accelerations: nu_b"),
    ("body_accelerations force []", lambda: body_accelerations(I3, Z3, Z3, [], Z3, ROV), DimensionError,
     r"body_accelerations: force_b"),
    ("plant_rhs x short", lambda: plant_rhs(0.0, np.zeros(17), np.zeros(6), ROV), DimensionError, r"plant_rhs: x"),
    ("plant_rhs u short", lambda: plant_rhs(0.0, np.r_[Z3, I3.ravel(), Z3, Z3], np.zeros(3), ROV), DimensionError,
     r"plant_rhs: u"),
    ("plant_rhs params str", lambda: plant_rhs(0.0, np.zeros(18), np.zeros(6), "rov"), ConfigError,
     r"plant_rhs: params"),
    ("plant_rhs t='1'", lambda: plant_rhs("1", np.r_[Z3, I3.ravel(), Z3, Z3], np.zeros(6), ROV), ConfigError,
     r"plant_rhs: t: expected a finite number"),
    ("kinetic_energy shape", lambda: kinetic_energy(np.zeros(2), Z3, ROV), DimensionError, r"kinetic_energy: nu_b"),
    ("kinetic_energy True", lambda: kinetic_energy(True, Z3, ROV), ConfigError, r"kinetic_energy: nu_b"),
    ("kinetic_energy params", lambda: kinetic_energy(Z3, Z3, None), ConfigError, r"kinetic_energy: params"),
    ("spatial_impulse R shape", lambda: spatial_impulse(Z3, np.zeros(3), Z3, Z3, ROV), DimensionError,
     r"spatial_impulse: R_nb"),
    # -- actuators --------------------------------------------------------------------
    ("thrusters_from_vehicle(None)", lambda: thrusters_from_vehicle(None), ConfigError,
     r"thrusters_from_vehicle: vehicle: expected a VehicleParams.*got None"),
    ("thrusters_from_vehicle force_weight='1'", lambda: thrusters_from_vehicle(ROV, force_weight="1"), ConfigError,
     r"thrusters_from_vehicle: force_weight: expected a positive finite number, got '1'"),
    ("thrusters_from_vehicle torque_weight=-1", lambda: thrusters_from_vehicle(ROV, torque_weight=-1), ParameterError,
     r"torque_weight"),
    ("thrusters_from_vehicle torque_weight=nan", lambda: thrusters_from_vehicle(ROV, torque_weight=np.nan),
     ParameterError, r"torque_weight"),
    ("thrusters_from_vehicle dynamics='no'", lambda: thrusters_from_vehicle(ROV, dynamics="no"), ConfigError,
     r"thrusters_from_vehicle: dynamics: expected true or false"),
    ("thrusters_from_vehicle allocation=None", lambda: thrusters_from_vehicle(ROV, allocation=None), ConfigError,
     r"thrusters_from_vehicle: allocation"),
    ("SaturatingAllocator max_iter=-1", lambda: SaturatingAllocator(B12, -np.ones(12), np.ones(12), max_iter=-1),
     ConfigError, r"SaturatingAllocator.max_iter: expected an integer >= 1, got -1"),
    ("SaturatingAllocator max_iter='3'", lambda: SaturatingAllocator(B12, -np.ones(12), np.ones(12), max_iter="3"),
     ConfigError, r"SaturatingAllocator.max_iter"),
    ("SaturatingAllocator max_iter=2.0", lambda: SaturatingAllocator(B12, -np.ones(12), np.ones(12), max_iter=2.0),
     ConfigError, r"SaturatingAllocator.max_iter"),
    ("SaturatingAllocator regularization='1e-10'",
     lambda: SaturatingAllocator(B12, -np.ones(12), np.ones(12), regularization="1e-10"), ConfigError,
     r"SaturatingAllocator.regularization"),
    ("SaturatingAllocator weights strings",
     lambda: SaturatingAllocator(B12, -np.ones(12), np.ones(12), weights=["1"] * 6), ConfigError,
     r"SaturatingAllocator.weights"),
    ("SaturatingAllocator B strings", lambda: SaturatingAllocator(B12.astype(str), -np.ones(12), np.ones(12)),
     ConfigError, r"configuration matrix B: expected an array of real numbers"),
    ("SaturatingAllocator limits None", lambda: SaturatingAllocator(B12, None, np.ones(12)), ConfigError,
     r"thrust_min"),
    ("PseudoInverseAllocator clip='no'", lambda: PseudoInverseAllocator(B12, -np.ones(12), np.ones(12), clip="no"),
     ConfigError, r"PseudoInverseAllocator.clip: expected true or false"),
    ("SaturatingAllocator.allocate (5,)", lambda: ACT.allocator.allocate(np.zeros(5)), DimensionError,
     r"SaturatingAllocator.allocate: wrench: expected shape \(6,\)"),
    ("PseudoInverseAllocator.allocate strings",
     lambda: PseudoInverseAllocator(B12, -np.ones(12), np.ones(12)).allocate(["1"] * 6), ConfigError,
     r"PseudoInverseAllocator.allocate: wrench"),
    ("weighted_error shapes", lambda: weighted_error(B12, np.zeros(3), np.zeros(6)), DimensionError,
     r"weighted_error"),
    ("ThrusterActuators.command strings", lambda: ACT.command(["1", "2", "3"], Z3), ConfigError,
     r"ThrusterActuators.command: force_b: expected real numbers"),
    ("ThrusterActuators.command (2,)", lambda: ACT.command(np.zeros(2), Z3), DimensionError,
     r"ThrusterActuators.command: force_b: expected shape \(3,\)"),
    ("ThrusterActuators.command None", lambda: ACT.command(Z3, None), ConfigError,
     r"ThrusterActuators.command: torque_b"),
    ("ThrusterActuators.command (3,1)", lambda: ACT.command(np.zeros((3, 1)), Z3), DimensionError,
     r"ThrusterActuators.command: force_b"),
    ("ThrusterActuators.wrench (3,)", lambda: ACT.wrench(Z3), DimensionError,
     r"ThrusterActuators.wrench: thrust: expected shape \(8,\)"),
    ("ThrusterActuators.saturated strings", lambda: ACT.saturated(np.zeros(8), "abcdef"), ConfigError,
     r"ThrusterActuators.saturated: demand"),
    ("ThrusterActuators allocation=None", lambda: ThrusterActuators(ACT.layout, allocation=None), ConfigError,
     r"ThrusterActuators.allocation"),
    ("ThrusterActuators allocation=[]", lambda: ThrusterActuators(ACT.layout, allocation=[]), ConfigError,
     r"ThrusterActuators.allocation"),
    ("ThrusterActuators layout=None", lambda: ThrusterActuators(None), ConfigError, r"ThrusterActuators.layout"),
    ("IdealActuation.command None", lambda: IdealActuation().command(None, Z3), ConfigError,
     r"IdealActuation.command: force_b"),
    ("IdealActuation.wrench (3,)", lambda: IdealActuation().wrench(Z3), DimensionError,
     r"IdealActuation.wrench: thrust"),
    ("ThrusterLayout names='abc'", lambda: ThrusterLayout(ACT.layout.positions, ACT.layout.directions,
                                                          ACT.layout.thrust_min, ACT.layout.thrust_max, names="abc"),
     ConfigError, r"names: expected a sequence of 8 strings"),
    ("ThrusterLayout duplicate names", lambda: ThrusterLayout(ACT.layout.positions, ACT.layout.directions,
                                                              ACT.layout.thrust_min, ACT.layout.thrust_max,
                                                              names=["A"] * 8),
     ParameterError, r"names: expected distinct thruster names, got \['A'\]"),
    ("ThrusterLayout positions strings", lambda: ThrusterLayout(ACT.layout.positions.astype(str),
                                                                ACT.layout.directions, ACT.layout.thrust_min,
                                                                ACT.layout.thrust_max),
     ConfigError, r"thruster positions: expected an array of finite numbers"),
    ("ThrusterLayout vehicle=None", lambda: ThrusterLayout(ACT.layout.positions, ACT.layout.directions,
                                                           ACT.layout.thrust_min, ACT.layout.thrust_max, vehicle=None),
     ConfigError, r"ThrusterLayout.vehicle"),
    ("ThrusterLayout.from_vehicle(None)", lambda: ThrusterLayout.from_vehicle(None), ConfigError,
     r"ThrusterLayout.from_vehicle: params"),
    # -- control: GeometricController, observer, baselines ----------------------------
    ("GeometricController printed=dict", lambda: GeometricController(ROV, GAINS, printed={"buoyancy": 1}),
     ParameterError, r"GeometricController.printed: expected a list of names"),
    ("GeometricController printed=1", lambda: GeometricController(ROV, GAINS, printed=1), ParameterError,
     r"GeometricController.printed"),
    ("GeometricController printed=b'x'", lambda: GeometricController(ROV, GAINS, printed=b"buoyancy"),
     ParameterError, r"GeometricController.printed"),
    ("GeometricController printed unknown", lambda: GeometricController(ROV, GAINS, printed=["typo"]),
     ParameterError, r"unknown printed form"),
    ("GeometricController params=None", lambda: GeometricController(None, GAINS), ConfigError,
     r"GeometricController.params: expected a VehicleParams, got None"),
    ("GeometricController gains=dict", lambda: GeometricController(ROV, {"K": 1}), ConfigError,
     r"GeometricController.gains: expected a GeometricGains"),
    ("GeometricController() p_n None", lambda: CTRL(0.0, None, I3, Z3, Z3, SAMPLE), ConfigError,
     r"GeometricController: p_n: expected real numbers of shape \(3,\), got None"),
    ("GeometricController() p_n nan", lambda: CTRL(0.0, [np.nan, 0, 0], I3, Z3, Z3, SAMPLE), ParameterError,
     r"GeometricController: p_n: expected finite numbers"),
    ("GeometricController() R shape", lambda: CTRL(0.0, Z3, np.eye(2), Z3, Z3, SAMPLE), DimensionError,
     r"GeometricController: R_nb: expected shape \(3, 3\)"),
    ("GeometricController() nu strings", lambda: CTRL(0.0, Z3, I3, ["1", "2", "3"], Z3, SAMPLE), ConfigError,
     r"GeometricController: nu_b"),
    ("GeometricController() omega inf", lambda: CTRL(0.0, Z3, I3, Z3, [np.inf, 0, 0], SAMPLE), ParameterError,
     r"GeometricController: omega_b"),
    ("GeometricController() ref", lambda: CTRL(0.0, Z3, I3, Z3, Z3, None), ConfigError,
     r"GeometricController: ref: expected a ReferenceSample"),
    ("GeometricController() t='0'", lambda: CTRL("0", Z3, I3, Z3, Z3, SAMPLE), ConfigError,
     r"GeometricController: t: expected a finite number"),
    ("GeometricController() phi_comp (2,)", lambda: CTRL(0.0, Z3, I3, Z3, Z3, SAMPLE, phi_comp=[1.0, 2.0]),
     DimensionError, r"GeometricController: phi_comp"),
    ("GeometricController.rate_bound(None)", lambda: CTRL.rate_bound(None), ConfigError,
     r"GeometricController.rate_bound: plant"),
    ("GeometricController.wrench_bound v_max=-1", lambda: CTRL.wrench_bound(-1, 1), ParameterError, r"v_max"),
    ("GeometricController.wrench_bound w_max='1'", lambda: CTRL.wrench_bound(1, "1"), ParameterError, r"w_max"),
    ("GeometricController.wrench_bound ref_bounds", lambda: CTRL.wrench_bound(1, 1, ref_bounds={}), ParameterError,
     r"ref_bounds: expected a ReferenceBounds"),
    ("ReferenceBounds speed=1+0j", lambda: ReferenceBounds(speed=1 + 0j), ParameterError, r"ref_bounds.speed"),
    ("MomentumObserver params=None", lambda: MomentumObserver(None, 2.0, 2.0), ConfigError,
     r"MomentumObserver: params: expected the controller's VehicleParams, got None"),
    ("MomentumObserver k_F='2'", lambda: MomentumObserver(ROV, "2", 2.0), ConfigError, r"k_F"),
    ("MomentumObserver k_T=0", lambda: MomentumObserver(ROV, 2.0, 0), ParameterError, r"k_T"),
    ("MomentumObserver.vbar_weights(None)", lambda: MomentumObserver(ROV, 2.0, 2.0).vbar_weights(None), ConfigError,
     r"vbar_weights: gains"),
    ("ObserverCompensation observer=None", lambda: ObserverCompensation(None), ConfigError,
     r"ObserverCompensation: observer: expected a MomentumObserver"),
    ("ObserverCompensation c_F=nan", lambda: ObserverCompensation(MomentumObserver(ROV, 2.0, 2.0), c_F=np.nan),
     ParameterError, r"c_F"),
    ("SlidingModeController k_pos='1'", lambda: SlidingModeController.default_gains(ROV, k_pos="1"), ConfigError,
     r"SlidingModeController.k_pos"),
    ("SlidingModeController k_pos=True", lambda: SlidingModeController.default_gains(ROV, k_pos=True), ConfigError,
     r"SlidingModeController.k_pos"),
    ("SlidingModeController switching=[]", lambda: SlidingModeController.default_gains(ROV, switching=[]),
     ParameterError, r"SlidingModeController.switching"),
] + [(f"{key}.default_gains(None)", (lambda cls=cls: cls.default_gains(None)), ConfigError,
      r"params: expected a VehicleParams, got None") for key, cls in CONTROLLERS.items()] + [
    # -- sim: SimulationResult --------------------------------------------------------
    ("SimulationResult t strings", lambda: _res(t=["0", "1", "2", "3"]), ConfigError,
     r"SimulationResult.t: expected real numbers"),
    ("SimulationResult t nan", lambda: _res(t=[0.0, np.nan, 0.2, 0.3]), ParameterError,
     r"SimulationResult.t: expected finite sample times in strictly increasing order.*t\[1\] = nan"),
    ("SimulationResult t decreasing", lambda: _res(t=[0.3, 0.2, 0.1, 0.0]), ParameterError,
     r"SimulationResult.t: .*t\[1\] = 0.2 after t\[0\] = 0.3"),
    ("SimulationResult t repeated", lambda: _res(t=[0.0, 0.1, 0.1, 0.2]), ParameterError, r"SimulationResult.t"),
    ("SimulationResult t 2-D", lambda: _res(t=np.zeros((4, 1))), DimensionError, r"SimulationResult.t: expected a 1-D"),
    ("SimulationResult t='abc'", lambda: _res(t="abc"), ConfigError, r"SimulationResult.t"),
    ("SimulationResult status='banana'", lambda: _res(status="banana"), ConfigError,
     r"SimulationResult.status: expected one of \('completed', 'diverged', 'running'\), got 'banana'"),
    ("SimulationResult status=None", lambda: _res(status=None), ConfigError, r"SimulationResult.status"),
    ("SimulationResult message=1", lambda: _res(message=1), ConfigError, r"SimulationResult.message"),
    ("SimulationResult metadata=[]", lambda: _res(metadata=[1]), ConfigError, r"SimulationResult.metadata"),
    ("SimulationResult arrays=None", lambda: _res(arrays=None), ConfigError, r"SimulationResult.arrays"),
    ("SimulationResult arrays unknown name", lambda: _res(arrays={"p_N": np.zeros((4, 3))}), ConfigError,
     r"SimulationResult.arrays: \['p_N'\]: expected names of auvtrack.schema.RESULT_VARIABLES"),
    ("SimulationResult p_n short", lambda: _res(arrays={"p_n": np.zeros((3, 3))}), DimensionError,
     r"SimulationResult.p_n: expected shape \(4, 3\).*got shape \(3, 3\)"),
    ("SimulationResult p_n strings", lambda: _res(arrays={"p_n": np.zeros((4, 3)).astype(str)}), ConfigError,
     r"SimulationResult.p_n: expected real numbers"),
    ("SimulationResult thrusters limits", lambda: _res(thrusters={"names": ("a",), "thrust_max": [1.0, 2.0]}),
     DimensionError, r"SimulationResult.thrusters\['thrust_max'\]: expected shape \(1,\)"),
    ("SimulationResult thrusters names='ab'", lambda: _res(thrusters={"names": "ab"}), ConfigError,
     r"SimulationResult.thrusters\['names'\]"),
    ("summary position_tolerance=nan", lambda: RES.summary(position_tolerance=float("nan")), ParameterError,
     r"position_tolerance: expected a positive finite number, got nan"),
    ("summary position_tolerance='1'", lambda: RES.summary(position_tolerance="1"), ConfigError,
     r"position_tolerance"),
    ("summary attitude_tolerance_deg=-1", lambda: RES.summary(attitude_tolerance_deg=-1), ParameterError,
     r"attitude_tolerance_deg"),
    ("pieces(0)", lambda: list(RES.pieces(0)), ConfigError, r"pieces: samples: expected an integer >= 1, got 0"),
    ("pieces(True)", lambda: list(RES.pieces(True)), ConfigError, r"pieces: samples"),
    ("critical_point(tol=nan)", lambda: RES.critical_point(tol=float("nan")), ParameterError,
     r"critical_point: tol"),
    ("concatenate([])", lambda: SimulationResult.concatenate([]), ConfigError, r"concatenate: pieces"),
    ("concatenate(None)", lambda: SimulationResult.concatenate(None), ConfigError, r"concatenate: pieces"),
    ("concatenate([res, 1])", lambda: SimulationResult.concatenate([RES, 1]), ConfigError,
     r"concatenate: piece 1: expected a SimulationResult"),
    ("SummaryAccumulator.add(None)", lambda: SummaryAccumulator().add(None), ConfigError,
     r"SummaryAccumulator.add: piece"),
    # -- io ---------------------------------------------------------------------------
    ("read_result(None)", lambda: read_result(None), ResultFileError,
     r"results file: expected a file path \(a str or os.PathLike\), got None"),
    ("read_result(b'bytes')", lambda: read_result(b"bytes"), ResultFileError, r"results file: expected a file path"),
    ("read_result('')", lambda: read_result(""), ResultFileError, r"results file: expected a file path"),
    ("read_result(1)", lambda: read_result(1), ResultFileError, r"results file: expected a file path"),
    ("read_result variables='p_n'", lambda: read_result("x.nc", variables="p_n"), ResultFileError,
     r"variables: expected a list of result variable names, got 'p_n'"),
    ("read_result variables=[1]", lambda: read_result(__file__, variables=[1]), ResultFileError,
     r"variables: expected names"),
    ("read_result variables=[[1, 2]]", lambda: read_result(__file__, variables=[[1, 2]]), ResultFileError,
     r"variables: expected names"),
    ("read_result max_points=0", lambda: read_result("x.nc", max_points=0), ConfigError,
     r"max_points: expected a positive integer or None, got 0"),
    ("read_result max_points='5'", lambda: read_result("x.nc", max_points="5"), ConfigError, r"max_points"),
    ("save_result(None, path)", lambda: save_result(None, "/tmp/auvtrack-probe-never-written.nc"), ResultFileError,
     r"result: expected a SimulationResult, got None"),
    ("save_result(res, None)", lambda: save_result(RES, None), ResultFileError, r"results file: expected a file path"),
]


@pytest.mark.parametrize("label, call, error, match", PROBES, ids=[p[0] for p in PROBES])
def test_bad_argument_is_a_specific_auvtrack_error(label, call, error, match):
    with pytest.raises(error, match=match) as info:
        call()
    assert isinstance(info.value, AuvtrackError)
    assert "expected" in str(info.value) or "unknown" in str(info.value)


# -- kernels front ends (no compile: the checks run before the loop) ------------------

KERNEL_PROBES = [
    ("run_zoh plant=None", dict(plant=None), r"run_zoh: plant: expected a VehicleParams"),
    ("run_zoh controller=None", dict(controller=None), r"run_zoh: controller: expected an auvtrack.interfaces.Controller"),
    ("run_zoh controller=str", dict(controller="geometric"), r"run_zoh: controller"),
    ("run_zoh trajectory=None", dict(trajectory=None), r"run_zoh: trajectory: expected an auvtrack.trajectories"),
    ("run_zoh trajectory=sample", dict(trajectory=SAMPLE), r"run_zoh: trajectory"),
    ("run_zoh initial=None", dict(initial=None), r"run_zoh: initial: expected a VehicleState"),
    ("run_zoh initial='abcd'", dict(initial="abcd"), r"run_zoh: initial"),
]


@pytest.mark.parametrize("label, over, match", KERNEL_PROBES, ids=[p[0] for p in KERNEL_PROBES])
def test_run_zoh_checks_its_components(label, over, match):
    from auvtrack.kernels.api import run_zoh

    kw = dict(plant=ROV, controller=CTRL, trajectory=REF, initial=INIT)
    kw.update(over)
    with pytest.raises(ConfigError, match=match):
        run_zoh(kw["plant"], kw["controller"], kw["trajectory"], kw["initial"], 0.05)


@pytest.mark.parametrize("initials, error, match", [
    (5, ConfigError, r"kernels: initials: expected an \(N, 18\) array or a sequence"),
    ("abc", ConfigError, r"kernels: initials"),
    (np.zeros((1, 18)).astype(str), ConfigError, r"kernels: initials: expected real numbers"),
    ([(["1", 0, 0], I3, Z3, Z3)], ConfigError, r"kernels: initials\[0\]"),
    ([(Z3, np.eye(2), Z3, Z3)], DimensionError, r"kernels: initials\[0\].*sizes \[3, 4, 3, 3\]"),
    ([None], ConfigError, r"kernels: initials\[0\]"),
])
def test_pack_initials_checks_the_states(initials, error, match):
    from auvtrack.kernels.api import pack_initials

    with pytest.raises(error, match=match):
        pack_initials(initials)


def test_run_zoh_batch_checks_its_components():
    from auvtrack.kernels.api import run_zoh_batch

    with pytest.raises(ConfigError, match="run_zoh_batch: plant"):
        run_zoh_batch(None, CTRL, REF, [INIT], 0.05)
    with pytest.raises(ConfigError, match="run_zoh_batch: trajectory"):
        run_zoh_batch(ROV, CTRL, None, [INIT], 0.05)


def test_pack_initials_of_states_is_pack_state_bit_for_bit():
    """The real-number packing of a sequence equals the packing of the (N, 18) array."""
    from auvtrack.kernels.api import pack_initials
    from auvtrack.kernels.packing import pack_state

    rng = np.random.default_rng(3)
    states = [VehicleState.make(rng.normal(size=3), None, rng.normal(size=3), rng.normal(size=3)) for _ in range(4)]
    a = pack_initials(states)
    b = pack_initials(np.stack([pack_state(s) for s in states]))
    assert np.array_equal(a, b)


# -- what is still accepted, meaningfully ---------------------------------------------

def test_good_arguments_still_pass_and_numbers_are_unchanged():
    """Float arrays pass the hot-path checks as they are (the same objects), lists and
    integer arrays are converted, NaN demands still give NaN thrusts (the loop reports the
    divergence, not the allocator)."""
    import warnings

    f = np.array([10.0, 0.0, 5.0])
    u = ACT.command(f, Z3)
    assert np.array_equal(u, ACT.command([10, 0, 5], [0, 0, 0]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        assert np.all(np.isnan(ACT.command(np.array([np.nan, 0.0, 0.0]), Z3)))
    w = np.r_[f, Z3]
    assert np.array_equal(IdealActuation().command(f, Z3), w)
    # body_accelerations: lists and integer arrays give the numbers of the float arrays
    a = body_accelerations(I3, np.array([0.1, 0.0, 0.0]), Z3, f, Z3, ROV)
    b = body_accelerations(np.eye(3, dtype=int).tolist(), [0.1, 0, 0], [0, 0, 0], [10, 0, 5], [0, 0, 0], ROV)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    # the controller's __call__ equals its demand (the loop's unchecked path)
    out = CTRL(0.0, [1.0, 0, 0], I3, Z3, Z3, SAMPLE)
    dem = CTRL.demand(0.0, VehicleState.make([1.0, 0, 0]), SAMPLE, np.zeros(0))
    assert np.array_equal(out.force_b, dem[0]) and np.array_equal(out.torque_b, dem[1])
    # printed accepts a name, a list, a set; a SimulationResult every documented status
    assert GeometricController(ROV, GAINS, printed={"buoyancy"}).printed == frozenset({"buoyancy"})
    assert GeometricController(ROV, GAINS, printed="buoyancy").printed == frozenset({"buoyancy"})
    for status in STATUSES:
        assert _res(status=status).status == status
    assert len(SimulationResult([], {}).t) == 0  # an empty result is a result
    assert ROV.replace(approximate=np.bool_(True)).approximate is True


# -- physics: the triangle inequality of a rigid body's inertia -------------------------

def test_rigid_inertia_triangle_inequality_closed_forms():
    """J1 + J2 - J3 = 2 int z^2 dm >= 0: a solid box (a, b, c) has J = m/12 (b^2 + c^2, ...),
    which satisfies it with margin m c^2 / 6; a lamina (c = 0) is the equality case;
    an added inertia that breaks it (a slender body's) is accepted and so is the total J."""
    m, (a, b, c) = 3.0, (0.5, 0.3, 0.2)
    box = m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    J1, J2, J3 = np.sort(np.diag(box))
    assert np.isclose(J1 + J2 - J3, m * c * c / 6)
    check_rigid_inertia("box", box)
    lamina = m / 12 * np.diag([b * b, a * a, a * a + b * b])
    check_rigid_inertia("lamina", lamina)  # equality within rounding
    R = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0]
    check_rigid_inertia("rotated box", R @ box @ R.T)  # principal moments, not the diagonal
    with pytest.raises(ParameterError, match=r"rotated: expected the inertia of a rigid body"):
        check_rigid_inertia("rotated", R @ np.diag([1.0, 1.0, 2.5]) @ R.T)
    v = ROV.replace(added_inertia=[0.0, 0.0, 5.0])  # total J = (0.26, 0.23, 5.37) breaks it: allowed
    J = np.sort(np.linalg.eigvalsh(v.J))
    assert J[0] + J[1] < J[2]


@pytest.mark.parametrize("key", bundled_vehicles())
def test_every_bundled_vehicle_is_a_rigid_body(key):
    v = load_vehicle(key)
    J = np.linalg.eigvalsh(v.inertia_cg)
    assert J[0] + J[1] >= J[2]
    assert len({t.name for t in v.thrusters}) == len(v.thrusters)


def _vehicle_data():
    d = {"vehicle": {"key": "t", "name": "T"}, "sources": {"s": "test"},
         "parameters": {k: {"value": v, "unit": u, "source": "s", "status": "estimate"} for k, v, u in (
             ("mass", 10.0, "kg"), ("volume", 0.01, "m^3"), ("inertia_cg", [1.0, 1.0, 1.0], "kg m^2"))}}
    return d


def test_vehicle_file_errors_name_the_file_keys():
    d = _vehicle_data()
    d["parameters"]["inertia_cg"]["value"] = [1.0, 1.0, 3.0]
    with pytest.raises(ParameterError, match=r"f.toml: parameters.inertia_cg: expected the inertia of a rigid body"):
        vehicle_from_dict(d, "f.toml")
    d = _vehicle_data()
    th = {"position_m": [0.0, 0.0, 0.0], "direction": [1.0, 0.0, 0.0], "max_forward_N": 1.0, "max_reverse_N": 1.0}
    d["thrusters"] = [dict(th, name="A"), dict(th, name="B"), dict(th, name="A")]
    with pytest.raises(ParameterError, match=r"f.toml: thrusters\[2\].name: expected a name not used by another "
                                             r"thruster, got 'A' \(also thrusters\[0\].name\)"):
        vehicle_from_dict(d, "f.toml")
