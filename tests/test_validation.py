"""The shared input checks (auvtrack.validation): each accepts exactly its documented
type and names the field and the value when it refuses."""

import numpy as np
import pytest

from auvtrack.errors import ConfigError, DimensionError, ParameterError
from auvtrack.validation import as_bool, as_int, as_series, as_text


@pytest.mark.parametrize("bad", ["no", "yes", 0, 1, None, 1.0])
def test_flags_are_only_booleans(bad):
    with pytest.raises(ConfigError, match=r"clockwise: expected true or false, got"):
        as_bool("clockwise", bad)


def test_flags_accept_python_and_numpy_booleans():
    assert as_bool("f", True) is True and as_bool("f", np.False_) is False


@pytest.mark.parametrize("bad", [True, 2.0, "3", None, -1, 101])
def test_integers_are_integers_in_range(bad):
    with pytest.raises(ConfigError, match=r"max_iter: expected an integer >= 0 and <= 100, got"):
        as_int("max_iter", bad, minimum=0, maximum=100)


def test_integers_accept_numpy_integers():
    assert as_int("n", np.int64(7), minimum=1) == 7 and type(as_int("n", np.int64(7))) is int


@pytest.mark.parametrize("bad", [None, 3, b"x", "", "   "])
def test_text_is_a_non_empty_string(bad):
    with pytest.raises(ConfigError, match=r"name: expected a non-empty string"):
        as_text("name", bad)


def test_series_are_finite_real_and_optionally_increasing():
    a = as_series("t", [0, 1, 2.5], increasing=True)
    assert a.dtype == float and not a.flags.writeable and a.tolist() == [0.0, 1.0, 2.5]
    with pytest.raises(ConfigError, match="t: expected"):
        as_series("t", ["0", "1"])
    with pytest.raises(DimensionError, match=r"shape \(2, 2\)"):
        as_series("t", [[0, 1], [2, 3]])
    with pytest.raises(DimensionError, match="at least 2"):
        as_series("t", [0.0], min_length=2)
    with pytest.raises(ParameterError, match="non-finite"):
        as_series("t", [0.0, np.nan])
    with pytest.raises(ParameterError, match=r"got 1\.0 then 1\.0 at index 2"):
        as_series("t", [0.0, 1.0, 1.0], increasing=True)


def test_real_arrays_refuse_a_boolean_among_integers_and_huge_integers():
    from auvtrack.validation import as_float, as_vector, check_time

    with pytest.raises(ConfigError, match="p: expected 3 finite numbers"):
        as_vector("p", [True, 0, 0])
    with pytest.raises(ConfigError, match="p: expected 3 finite numbers"):
        as_vector("p", [10**400, 0, 0])
    assert as_vector("p", [1, 0, 0]).tolist() == [1.0, 0.0, 0.0]
    with pytest.raises(ParameterError, match="speed: expected a finite number, got an integer beyond"):
        as_float("speed", 10**400)
    with pytest.raises(ConfigError, match="t: expected a finite number"):
        check_time("t", "1", 0.0, 2.0)
    with pytest.raises(ConfigError, match="x: expected"):
        as_float("x", np.array(object()))
