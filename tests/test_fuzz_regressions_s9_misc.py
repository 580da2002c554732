"""Regressions of the session-8 eighth fuzz run (issue 7), fixed in session 9: each test
fails on the code before (8c30e6a). The lead's share: shared validation helpers."""

import warnings

import numpy as np
import pytest

from auvtrack.errors import ParameterError
from auvtrack.trajectories import AttitudeFlip
from auvtrack.validation import as_vector


@pytest.mark.parametrize("v, expected", [([1e308, 1e308, 0.0], [2 ** -0.5, 2 ** -0.5, 0.0]),
                                         ([-1.7e308, 0.0, 0.0], [-1.0, 0.0, 0.0]),
                                         ([3.0, 4.0, 0.0], [0.6, 0.8, 0.0])])
def test_a_unit_vector_of_a_finite_vector_whose_norm_overflows_is_its_direction(v, expected):
    """as_vector(unit=True) of [1e308, 1e308, 0] had overflowed in the norm (a RuntimeWarning)
    and returned a zero axis, which AttitudeFlip then accepted (a flip about no axis)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        u = as_vector("axis", v, unit=True)
    np.testing.assert_allclose(u, expected, rtol=0, atol=1e-15)
    assert abs(np.linalg.norm(u) - 1.0) < 1e-15
    flip = AttitudeFlip(np.zeros(3), np.eye(3), v, 20.0)
    R = flip.sample(20.0).R_nr
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert abs(np.trace(R) - (1 + 2 * np.cos(np.pi))) < 1e-12  # a half turn about the axis


def test_a_zero_or_tiny_direction_is_still_refused():
    for v in ([0.0, 0.0, 0.0], [1e-13, 0.0, 0.0]):
        with pytest.raises(ParameterError, match="axis: expected a non-zero direction"):
            as_vector("axis", v, unit=True)
