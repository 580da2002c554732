"""Regressions of the ninth fuzz run's low findings (issue 7, left in session 9), fixed in
session 10: each test fails on the code before (3ae0450).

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

from auvtrack.errors import ParameterError
from auvtrack.trajectories import (AttitudeFlip, ConstantTwist, CurveTrajectory, Helix, Sinusoid, StationKeeping,
                                   WaypointMission, helix_with_attitude, lawnmower_waypoints)
from auvtrack.trajectories.base import MAX_COORDINATE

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
