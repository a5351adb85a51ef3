"""The suite's record of what compiles during a test (test/conftest.py) sees a compilation."""
import pytest
from numba import njit

from suite_helpers import COMPILED


@pytest.mark.compiles
def test_a_compilation_during_a_test_is_recorded_by_name():
    def add_one(x):
        return x + 1.0

    before = len(COMPILED)
    assert njit(cache=False)(add_one)(1.0) == 2.0
    assert COMPILED[before:] == [f"{__name__}.{add_one.__qualname__}"]
