"""app.numeric against numpy's own median and nanmedian, bit for bit: the hover rules' trims use it."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from app.numeric import median, nanmedian_rows

FINITE = st.floats(-1e9, 1e9, allow_nan=False, width=64)
ROWS = st.tuples(st.integers(1, 6), st.integers(1, 50))


@settings(max_examples=300, deadline=None)
@given(arrays(np.float64, ROWS, elements=FINITE | st.integers(-5, 5).map(float)),  # with ties
       st.sampled_from([np.float64, np.float32, np.int64]), st.sampled_from([0, 1, -1]))
def test_median_equals_numpy(drawn: np.ndarray, dtype: type, axis: int) -> None:
    values = drawn.astype(dtype)
    ours, theirs = median(values, axis=axis), np.median(values, axis=axis)
    assert ours.dtype == theirs.dtype
    np.testing.assert_array_equal(ours, theirs)


@settings(max_examples=300, deadline=None)
@given(arrays(np.float64, ROWS, elements=FINITE | st.just(float("nan"))),
       st.sampled_from([np.float64, np.float32]))
def test_nanmedian_rows_equals_numpy(drawn: np.ndarray, dtype: type) -> None:
    values = drawn.astype(dtype)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy's "All-NaN slice"; ours says nothing
        theirs = np.nanmedian(values, axis=1)
    ours = nanmedian_rows(values)
    assert ours.dtype == theirs.dtype
    np.testing.assert_array_equal(ours, theirs)


def test_neither_imports_numpy_ma() -> None:
    """The reason for the module: numpy's median imports numpy.ma, a tenth of a small inspect."""
    code = ("import sys, numpy as np; from app.numeric import median, nanmedian_rows; "
            "x = np.array([[1.0, np.nan, 3.0], [4.0, 5.0, 6.0]]); median(x, axis=1); nanmedian_rows(x); "
            "print('numpy.ma' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_an_empty_axis_is_refused() -> None:
    with pytest.raises(ValueError, match="empty"):
        median(np.zeros((3, 0)), axis=1)
    with pytest.raises(ValueError, match="empty"):
        nanmedian_rows(np.zeros((3, 0)))
