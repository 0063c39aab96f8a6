"""``median`` as numpy computes it, for arrays without NaN, without numpy's NaN check: that imports
numpy.ma, a tenth of a small log's whole ``propwatch inspect`` process."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt


def median(values: npt.NDArray[Any], axis: int = -1) -> npt.NDArray[Any]:
    """np.median(values, axis) for NaN-free ``values`` (rows with NaN give an arbitrary value), as an
    array (0-d for 1-D input). ValueError for an empty axis, where numpy warns and gives NaN."""
    n = values.shape[axis]
    if not n:
        raise ValueError("median of an empty axis")
    middle = [n // 2] if n % 2 else [n // 2 - 1, n // 2]
    part = np.partition(values, middle, axis=axis)
    # as np.median: np.mean of the middle one or two (a sum, then a division; integers give float64)
    return np.asarray(np.mean(np.take(part, middle, axis=axis), axis=axis))


def nanmedian_rows(values: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """np.nanmedian(values, axis=1) of a 2-D float array: the median of each row's non-NaN values, NaN
    for a row of only NaN (without numpy's warning). ValueError for rows of no values."""
    if not values.shape[1]:
        raise ValueError("median of empty rows")
    ordered = np.sort(values, axis=1)  # NaN last
    count = (~np.isnan(values)).sum(axis=1)
    rows = np.arange(values.shape[0])
    low = ordered[rows, np.maximum((count - 1) // 2, 0)]
    high = ordered[rows, np.maximum(count // 2, 0)]
    out: npt.NDArray[np.float64] = np.where(count > 0, np.mean(np.stack([low, high]), axis=0), np.nan)
    return out
