"""Regressions of the ninth fuzz run's low findings (issue 7, left in session 9), fixed in
session 10: each test fails on the code before (3ae0450), but the closed-form checks.

The references' rule extended to the quantities it had left out: a start position or
look-at point is a coordinate [m] and a phase, yaw, yaw offset or survey orientation an
angle [rad], each at most ``trajectories.base.MAX_COORDINATE`` in magnitude, named in the
error (their samples had stayed finite, but an angle of 1e300 rad keeps no digit below
2 pi, and a station 1e300 m away is no reference).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvtrack.errors import ConfigError, ParameterError
from auvtrack.trajectories import (AttitudeFlip, ConstantTwist, CurveTrajectory, FigureEight, Helix, Sinusoid, StationKeeping,
                                   WaypointMission, helix_with_attitude, lawnmower_waypoints)
from auvtrack.trajectories.base import MAX_COORDINATE, MIN_SPEED

W = np.array([[0.0, 0.0, 5.0], [50.0, 0.0, 5.0], [50.0, 50.0, 5.0]])
JUST_OVER = MAX_COORDINATE * (1 + 1e-12)

CASES = {
    "p_n": lambda x: StationKeeping([x, 0.0, 0.0]),
    "p0_n": lambda x: ConstantTwist([0.0, 0.0, x], np.eye(3), [0.1, 0, 0], [0, 0, 0.1]),
    "p0_n ": lambda x: AttitudeFlip([0.0, -x, 0.0], np.eye(3), [1, 0, 0], 2.0),
    "phase": lambda x: Helix(1.0, 0.5, 0.0, phase=x),
    "phase ": lambda x: Sinusoid(0.1, 0.2, phase=x),
    "yaw_offset": lambda x: helix_with_attitude(radius=5.0, speed=1.0, climb_rate=0.1, yaw_offset=-x),
    "yaw": lambda x: WaypointMission(W, 1.0, 0.5, 0.5, heading="fixed", yaw=x),
    "look_at": lambda x: WaypointMission(W, 1.0, 0.5, 0.5, heading="towards", look_at=[x, 0.0]),
    "orientation": lambda x: lawnmower_waypoints([0.0, 0.0], 10.0, 10.0, 5.0, 5.0, orientation=x),
}


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("value", [JUST_OVER, 1e300])
def test_positions_and_angles_beyond_max_coordinate_are_named(name, value):
    with pytest.raises(ParameterError, match=rf"^{name.strip()}: expected a magnitude of at most 1e\+07 "):
        CASES[name](value)


@pytest.mark.parametrize("name", sorted(CASES))
def test_at_max_coordinate_they_are_accepted_and_sample_finite(name):
    value = 1e6 if name.strip() in ("p_n", "p0_n", "look_at") else MAX_COORDINATE  # a flip's or twist's start
    made = CASES[name](value)
    if isinstance(made, np.ndarray):  # a survey's waypoints
        assert np.all(np.isfinite(made))
        return
    if isinstance(made, Sinusoid):
        assert all(math.isfinite(v) for v in made.evaluate(3.0))
        return
    if isinstance(made, Helix):  # a position curve
        made = CurveTrajectory(made)
    for t in (0.0, 1.0, 7.5):
        assert all(np.all(np.isfinite(f)) for f in made.sample(t))


def test_an_angle_at_the_limit_keeps_its_digits():
    """At 1e7 rad, the float spacing is ~1.9e-9 rad: the yaw the offset sets is still
    within 1e-8 rad of the same offset reduced modulo 2 pi (the reason for the limit)."""
    kw = dict(radius=5.0, speed=1.0, climb_rate=0.1)
    a = helix_with_attitude(yaw_offset=MAX_COORDINATE, **kw).sample(2.0).R_nr
    b = helix_with_attitude(yaw_offset=math.remainder(MAX_COORDINATE, 2 * math.pi), **kw).sample(2.0).R_nr
    assert np.max(np.abs(a - b)) < 1e-8
    assert isinstance(helix_with_attitude(**kw), CurveTrajectory)


@pytest.mark.parametrize("key, value", [("position", "[0.0, 1e6, 3.0]"), ("velocity", "[2e3, 0.0, 0.0]")])
def test_a_scenario_flip_has_the_other_references_position_and_speed_limits(key, value):
    """``[trajectory] type = "flip"`` took any finite ``position`` and ``velocity`` (the
    other references: within 1e5 m and 1e3 m/s); the error names the key."""
    from pathlib import Path

    import auvtrack
    from auvtrack.errors import ConfigError
    from auvtrack.sim.scenario import build_run, parse_scenario

    bundled = Path(auvtrack.__file__).parent / "scenarios"
    text = (bundled / "flip.toml").read_text()
    old = {"position": "position = [0.0, 0.0, 3.0]", "velocity": "t_start = 5.0"}[key]
    assert old in text
    new = f"position = {value}" if key == "position" else f"t_start = 5.0\nvelocity = {value}"
    with pytest.raises(ConfigError, match=rf"trajectory\.{key}\[\d\]: Input should be"):
        build_run(parse_scenario(text.replace(old, new), "flip.toml", folder=bundled))


# -- a curve that yaws along its tangent moves at least MIN_SPEED horizontally -------------
@pytest.mark.parametrize("make", [
    lambda: CurveTrajectory(Helix(8.29e-12, 119.3)),
    lambda: CurveTrajectory(FigureEight(1.04e-9, 1e-6, 6.36e-8)),
    lambda: CurveTrajectory(FigureEight(1.0, 1.0, 9.9e-7)),
], ids=["helix", "figure-eight-tiny", "figure-eight-slow"])
def test_a_tangent_yaw_curve_too_slow_to_have_a_heading_is_refused_when_built(make):
    """They had been accepted and then refused at every sample ("the path tangent is
    undefined"), in the middle of a run."""
    with pytest.raises(ConfigError, match=r"^curve: the yaw follows the path tangent, .* MIN_SPEED = 1e-06 m/s"):
        make()


def test_a_prescribed_yaw_needs_no_horizontal_speed():
    ref = CurveTrajectory(Helix(8.29e-12, 119.3), yaw=Sinusoid(offset=0.3))
    assert np.all(np.isfinite(ref.sample(2.0).R_nr))


def test_helix_with_attitude_names_its_speed_below_min_speed():
    with pytest.raises(ParameterError, match=r"^speed: expected at least MIN_SPEED = 1e-06 m/s"):
        helix_with_attitude(speed=5e-324, radius=2.93e-4)
    helix_with_attitude(speed=MIN_SPEED, radius=1e-6).sample(3.0)


@pytest.mark.parametrize("seed", range(4))
def test_the_figure_eights_least_horizontal_speed_is_the_closed_form(seed):
    """``min_t |w| sqrt(A^2 cos^2 wt + B^2 cos^2 2wt)``: a lower bound of every sampled
    speed, reached within the sampling's resolution, over both branches (A <= 2B and A > 2B)."""
    rng = np.random.default_rng(seed)
    for _ in range(50):
        A, B = 10.0 ** rng.uniform(-2, 2, 2)
        w = float(10.0 ** rng.uniform(-2, 1) * rng.choice([-1.0, 1.0]))
        curve = FigureEight(A, B, w)
        t = np.linspace(0.0, 2 * np.pi / abs(w), 40001)
        sampled = np.hypot(A * w * np.cos(w * t), B * w * np.cos(2 * w * t))
        assert curve.min_horizontal_speed() <= sampled.min() * (1 + 1e-12)
        assert curve.min_horizontal_speed() >= sampled.min() * (1 - 1e-4)
        p, dp, _, _ = curve.derivatives(float(t[np.argmin(sampled)]))
        assert math.hypot(dp[0], dp[1]) == pytest.approx(sampled.min(), rel=1e-12)  # derivatives agree
