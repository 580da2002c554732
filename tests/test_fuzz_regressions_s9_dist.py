"""Regressions of the session-8 eighth fuzz run (issue 7), fixed in session 9: each test fails
on the code before (8c30e6a). Disturbances and currents, library and scenario."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from auvtrack.disturbances import (ConingChannel, ConstantCurrent, ConstantWorldForce, ConstantWrench,
                                   GaussMarkovChannel, GaussMarkovCurrent, InternalModel, InternalModelDisturbance,
                                   SinusoidWrench, TetherDrag)
from auvtrack.disturbances.currents import _norm3
from auvtrack.disturbances.internal_model import MAX_START_RATIO, RATE_RANGE
from auvtrack.disturbances.wrenches import TETHER_DIAMETER, TETHER_DRAG_COEFFICIENT, TETHER_LENGTH
from auvtrack.errors import AuvtrackError, ConfigError, ParameterError
from auvtrack.models.params import RHO_RANGE
from auvtrack.sim import scenario as S
from auvtrack.sim.scenario import build_run, parse_scenario

BUNDLED = Path(__file__).resolve().parents[1] / "src" / "auvtrack" / "scenarios"
TETHER = (BUNDLED / "sheared_current_tether.toml").read_text()
GM = (BUNDLED / "gauss_markov_mismatch.toml").read_text()
BIG = [1e200, 0.0, 0.0]


def _error(text, exc=AuvtrackError) -> str:
    with pytest.raises(exc) as info:
        build_run(parse_scenario(text, "s.toml", folder=BUNDLED))
    return str(info.value)


def _tether(run):
    return next(p for p in run.disturbance.parts if isinstance(p, TetherDrag))


# -- 14: _norm3 overflowed on finite vectors -------------------------------------------------
def test_norm3_neither_overflows_nor_changes_normal_values(rng):
    for v in rng.normal(size=(200, 3)) * 10.0 ** rng.uniform(-100, 100, (200, 1)):
        assert _norm3(v) == math.sqrt(float(v[0]) ** 2 + float(v[1]) ** 2 + float(v[2]) ** 2)  # bit-identical
    assert _norm3(np.array(BIG)) == 1e200
    assert _norm3(np.array([3e-200, 4e-200, 0.0])) == pytest.approx(5e-200, rel=1e-15)  # no underflow to 0
    assert _norm3(np.array([1.7e308, 1.7e308, 0.0])) == math.inf


def test_huge_finite_vectors_are_accepted_or_refused_by_name():
    """[1e200, 0, 0] had raised a bare OverflowError from every constructor below."""
    assert ConstantCurrent(BIG).max_speed == 1e200
    assert ConstantWrench(BIG).max_force == 1e200
    assert ConstantWorldForce(BIG).max_force == 1e200
    assert SinusoidWrench(BIG, [0, 0, 0], 0.1).max_force == 1e200
    with pytest.raises(ParameterError, match=r"disturbance\.attachment_b: expected a point on the vehicle"):
        TetherDrag(BIG, 0.01, 20.0, max_speed=1.0)  # the ninth run: within TETHER_MAX_REACH of C_G
    over = [1.7e308, 1.7e308, 0.0]  # each component finite, the length not
    for make, key in [(lambda: ConstantCurrent(over), r"ConstantCurrent\.v_c_n"),
                      (lambda: ConstantWrench([1, 0, 0], over), r"disturbance\.torque_b"),
                      (lambda: ConstantWorldForce(over), r"disturbance\.force_n"),
                      (lambda: SinusoidWrench([1e308, 0, 0], [0, 0, 0], 0.1, bias_force=[1e308, 0, 0]),
                       r"disturbance\.force_amplitude"),
                      (lambda: TetherDrag([1e300, 0, 0], 0.01, 20.0, max_speed=1e5), r"disturbance\.attachment_b"),
                      (lambda: TetherDrag([0, 0, 0], 0.01, 20.0, max_speed=1e200), r"disturbance\.max_speed")]:
        with pytest.raises(ParameterError, match="^" + key):
            make()


# -- 07 / scen 02: the tether's physical ranges ----------------------------------------------
@pytest.mark.parametrize("key, bounds", [("diameter", TETHER_DIAMETER), ("length", TETHER_LENGTH),
                                         ("drag_coefficient", TETHER_DRAG_COEFFICIENT), ("rho", RHO_RANGE)])
def test_library_tether_ranges(key, bounds):
    """rho = 1e-300 or 1e308 and diameter = 5e-324 had run (nothing, or a divergence)."""
    base = dict(attachment_b=[0, 0, 0], diameter=0.01, length=20.0, drag_coefficient=1.2, rho=1025.0)
    lo, hi = bounds
    for ok in (lo, hi):
        TetherDrag(**{**base, key: ok}, max_speed=1.0)
    for bad in (lo * (1 - 1e-9), hi * (1 + 1e-9)):
        msg = rf"^disturbance\.{key}: expected {lo:g} to {hi:g} .*got {re.escape(repr(bad))}$"
        with pytest.raises(ParameterError, match=msg):
            TetherDrag(**{**base, key: bad}, max_speed=1.0)


def test_scenario_tether_ranges_are_the_library_s():
    assert (S.TETHER_DIAMETER, S.TETHER_LENGTH) == (TETHER_DIAMETER, TETHER_LENGTH)  # one source
    tether = 'type = "tether"\n'
    for key, bad, msg in [("rho", "1e-06", "disturbance[0].rho: Input should be greater than or equal to 100"),
                          ("rho", "30000.0", "disturbance[0].rho: Input should be less than or equal to 20000"),
                          ("drag_coefficient", "1e-06",
                           "disturbance[0].drag_coefficient: Input should be greater than or equal to 0.1")]:
        assert msg in _error(TETHER.replace(tether, f"{tether}{key} = {bad}\n"), ConfigError)
    run = build_run(parse_scenario(TETHER.replace(tether, f"{tether}rho = 1000.0\n"), "s.toml", folder=BUNDLED))
    assert _tether(run).rho == 1000.0
    # another water than the vehicle's (ninth run: 100 beside the BlueROV2's 1000 had run without a word)
    assert ("disturbance[0].rho: 100 kg/m^3 is not the vehicle's water (bluerov2_heavy: rho = 1000 kg/m^3"
            in _error(TETHER.replace(tether, f"{tether}rho = 100.0\n"), ConfigError))


def test_scenario_tether_water_is_the_vehicle_s():
    """The tether's rho had defaulted to 1025 in a run whose vehicle (BlueROV2, 1000) set its own."""
    run = build_run(parse_scenario(TETHER, "s.toml", folder=BUNDLED))
    assert run.plant.rho == 1000.0 and _tether(run).rho == 1000.0


# -- 07: a Gauss-Markov step longer than the path --------------------------------------------
_SPEED = GaussMarkovChannel(mean=0.2, sigma=0.05, mu=0.1, min=0.0, max=0.5)


@pytest.mark.parametrize("step", [1e308, 1e15, 10.0])
def test_library_gauss_markov_step_below_its_duration(step):
    """step = 1e308 or 1e15 had given a one-sample path."""
    with pytest.raises(ConfigError, match=r"^current\.step: .* is not shorter than current\.duration = 10 s"):
        GaussMarkovCurrent(speed=GaussMarkovChannel(mean=0.2, sigma=0.05, mu=0.0, min=0.0, max=0.5),
                           duration=10.0, step=step, seed=1)
    GaussMarkovCurrent(speed=_SPEED, duration=10.0, step=9.99, seed=1)


def test_library_gauss_markov_step_within_the_correlation_time():
    GaussMarkovCurrent(speed=_SPEED, duration=100.0, step=10.0, seed=1)  # step = 1/mu
    with pytest.raises(ConfigError, match=r"^current\.step: 10\.1 s is longer than the correlation time 1/mu = "
                                          r"10 s of current\.speed"):
        GaussMarkovCurrent(speed=_SPEED, duration=100.0, step=10.1, seed=1)
    with pytest.raises(ConfigError, match=r"of current\.vertical_angle"):
        GaussMarkovCurrent(speed=_SPEED, duration=100.0, step=1.0, seed=1,
                           vertical_angle=GaussMarkovChannel(mean=0.0, sigma=0.01, mu=2.0, min=-0.1, max=0.1))


# -- scen 01: a channel pinned by min = max ---------------------------------------------------
def test_a_pinned_channel_with_sigma_is_refused():
    """min = max = mean with sigma > 0 had run: the clip held it, sigma and mu never used."""
    with pytest.raises(ParameterError, match=r"^GaussMarkovChannel\.max: 0\.0 equals min.*sigma = 0\.5"):
        GaussMarkovChannel(mean=0.0, sigma=0.5, mu=0.1, min=0.0, max=0.0)
    GaussMarkovChannel(mean=0.0, sigma=0.0, mu=0.0, min=0.0, max=0.0)  # the frozen channel
    GaussMarkovChannel(mean=0.0, sigma=0.5, mu=0.1, min=0.0, max=1e-5)  # (1e-300: refused since the tenth run)
    assert GaussMarkovChannel.constant(0.2).sigma == 0.0
    pinned = GM.replace("mean = 0.0, sigma = 0.5, mu = 0.1, min = -5.0, max = 5.0",
                        "mean = 0.0, sigma = 0.5, mu = 0.1, min = 0.0, max = 0.0")
    assert pinned != GM
    assert _error(pinned, ConfigError).startswith("current.vertical_angle_deg.max: 0.0 equals min")
    frozen = pinned.replace("sigma = 0.5, mu = 0.1, min = 0.0", "sigma = 0.0, mu = 0.1, min = 0.0")
    build_run(parse_scenario(frozen, "s.toml", folder=BUNDLED))


# -- 16 (e): the internal-model generator's scale and b_frequency -----------------------------
def _model():
    ch = ConingChannel(P=np.eye(3) * 1e-4, estimate0=[10, 0, 0], Xi0=[0.1, 0, 0], eps=0.2, zeta=[0, 0, 0.3],
                       kappa=0.05)
    tc = ConingChannel(P=np.eye(3) * 1e-2, estimate0=[1, 0, 0], eps=0.2, name="torque")
    return InternalModel(ch, tc)


def test_internal_model_scale_and_b_frequency_are_named():
    """scale = 1e308 or b_frequency = 1e308 had been reported as 'force.ellipsoid_ratio: value'."""
    m = _model()
    r0 = 0.1  # |(I + hat(Xi0)) eta_bar(0)| of the force channel: |P^1/2 estimate0|, Xi0 parallel to it
    InternalModelDisturbance(m, scale=MAX_START_RATIO / r0 * (1 - 1e-9))
    for scale in (MAX_START_RATIO / r0 * (1 + 1e-9), 1e308):
        msg = rf"^disturbance\.scale: {re.escape(repr(scale))} makes the force signal start"
        with pytest.raises(ParameterError, match=msg):
            InternalModelDisturbance(m, scale=scale)
    with pytest.raises(ParameterError, match=r"^disturbance\.transient_force: \[1e\+300"):
        InternalModelDisturbance(m, transient_force=[1e300, 0, 0])
    f_max = RATE_RANGE[1] / (2 * math.pi)
    InternalModelDisturbance(m, b_amplitude=0.1, b_frequency=f_max * (1 - 1e-9))
    for f in (f_max * (1 + 1e-9), 1e308):
        with pytest.raises(ParameterError, match=rf"^disturbance\.b_frequency: .*got {re.escape(repr(f))}$"):
            InternalModelDisturbance(m, b_amplitude=0.1, b_frequency=f)
    assert InternalModelDisturbance.violating(m, 1e6).scale > 1.0  # the largest margin still passes
