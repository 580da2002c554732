"""Shared fixtures: explicit seeded generators (no global random state), Agg backend."""

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def rng():
    return np.random.default_rng(np.random.SeedSequence(20090610))


@pytest.fixture(scope="session")
def aniso():
    from auvtrack.models import load_vehicle

    return load_vehicle("anisotropic_test_body")


@pytest.fixture(scope="session")
def rov():
    from auvtrack.models import load_vehicle

    return load_vehicle("bluerov2_heavy")


@pytest.fixture
def compiled_kernels():
    """``auvtrack.kernels`` with numba usable. Skips only where numba is not installed
    (a plain install; the ``test`` extra installs it); an installed numba that
    ``kernels.available()`` refuses fails the test instead of skipping it."""
    pytest.importorskip("numba")
    from auvtrack import kernels

    ok = kernels.available()
    assert ok, ok.reason
    return kernels


MINIMAL_SCENARIO = """
[scenario]
name = "t"
[trajectory]
type = "station_keeping"
[controller]
K = [1.0, 1.5, 2.0]
L_nu = 30.0
L_omega = 1.5
N = 15.0
[simulation]
duration = 1.0
"""


@pytest.fixture
def minimal_scenario():
    """A valid one-second station-keeping scenario to which a test appends sections."""
    return MINIMAL_SCENARIO
