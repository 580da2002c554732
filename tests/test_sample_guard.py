"""trajectory.sample(t) refuses a time that is not a finite real number, for every
trajectory type (issue 7 item 13; the guard of trajectories/base.py)."""

import math

import numpy as np
import pytest

import auvtrack.trajectories as trajectories
from auvtrack.errors import AuvtrackError, ConfigError, ParameterError
from auvtrack.sim.scenario import build_run, bundled_scenarios, load_scenario
from auvtrack.trajectories.base import Trajectory


def _all_types(cls=Trajectory):
    out = set()
    for sub in cls.__subclasses__():
        if sub.__module__.startswith("auvtrack.trajectories"):
            out.add(sub)
        out |= _all_types(sub)
    return out


def _one_of_each():
    """A trajectory of every type, from the bundled scenarios."""
    seen = {}
    for name in bundled_scenarios():
        traj = build_run(load_scenario(name)).trajectory
        seen.setdefault(type(traj), traj)
    return seen


TRAJECTORIES = _one_of_each()
KINDS = sorted(TRAJECTORIES, key=lambda c: c.__name__)


def test_the_bundled_scenarios_cover_every_trajectory_type():
    assert _all_types() <= set(TRAJECTORIES), _all_types() - set(TRAJECTORIES)
    assert len(KINDS) >= 7


@pytest.mark.parametrize("kind", KINDS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("bad, error", [(float("nan"), ParameterError), (float("inf"), ParameterError),
                                        (-math.inf, ParameterError), (np.float64("nan"), ParameterError),
                                        ("1.0", ConfigError), (None, ConfigError), (True, ConfigError),
                                        (np.array([0.0]), ConfigError), (1 + 0j, ConfigError)],
                         ids=["nan", "inf", "-inf", "np.nan", "str", "None", "bool", "array", "complex"])
def test_sample_refuses_a_time_that_is_not_a_finite_number(kind, bad, error):
    traj = TRAJECTORIES[kind]
    with pytest.raises(error, match=rf"^{kind.__name__}\.sample: t: expected a finite time in s") as exc:
        traj.sample(bad)
    assert isinstance(exc.value, AuvtrackError)


@pytest.mark.parametrize("kind", KINDS, ids=lambda c: c.__name__)
def test_a_finite_time_of_any_real_type_gives_the_same_sample(kind):
    """int, float, numpy float scalars: the guard passes t through unchanged."""
    traj = TRAJECTORIES[kind]
    ref = traj.sample(1.0)
    for t in (1, np.float64(1.0), np.float32(1.0), np.int64(1)):
        s = traj.sample(t)
        for a, b in zip(ref, s):
            assert np.array_equal(a, b), (kind.__name__, type(t))


def test_a_new_trajectory_type_gets_the_guard():
    class Still(Trajectory):
        kind = "still"

        def sample(self, t):
            return trajectories.StationKeeping(np.zeros(3), np.eye(3)).sample(t)

    assert Still().sample(2.0).p_n.tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ParameterError, match=r"Still\.sample: t: expected a finite time in s, got nan"):
        Still().sample(float("nan"))
