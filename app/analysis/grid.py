"""The 10 Hz grid the hover rules are judged on, and the series operations they share."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from app.logs.model import Series
from app.numeric import median, nanmedian_rows

F64 = npt.NDArray[np.float64]
GRID_HZ = 10.0
TRIM_STEP_S = 0.5


def hold(series: Series | None, grid: F64, column: int | None = None) -> F64 | None:
    """Series values on the grid, each grid point taking the latest sample at or before it."""
    if series is None or len(series) < 2:
        return None
    values = series.values if column is None else series.values[:, column]
    idx = np.searchsorted(series.t_s, grid, side="right") - 1
    out = values[np.clip(idx, 0, None)].astype(np.float64)
    out[(idx < 0) | (grid > series.t_s[-1] + 1.0)] = np.nan
    return out


def rolling_std(x: F64, width: int) -> F64:
    if x.size < width or width < 2:
        return np.zeros_like(x)
    windows = np.lib.stride_tricks.sliding_window_view(np.nan_to_num(x), width)
    std = np.full_like(x, np.inf)
    std[width // 2 : width // 2 + windows.shape[0]] = windows.std(axis=1)
    return std


def rolling_median(x: F64, width: int, step: int) -> F64:
    """Median of the ``width`` samples around each point, computed every ``step`` samples and taken
    from the nearest: a trim changes over seconds, and a median per grid point would cost more than
    the rest of the analysis."""
    if x.size < width or width < 2:
        return np.full_like(x, nanmedian_rows(x[None])[0] if x.size else np.nan)
    windows = np.lib.stride_tricks.sliding_window_view(x, width)[:: max(step, 1)]
    gaps = np.isnan(windows).any(axis=1)
    middle = median(windows, axis=1)  # nanmedian only where needed: it is many times slower
    if gaps.any():
        # A window before the first or after the last sample holds only NaN; its trim stays NaN and fails.
        middle[gaps] = nanmedian_rows(windows[gaps])
    nearest = np.rint((np.arange(x.size) - width // 2) / max(step, 1)).astype(np.intp)
    out: F64 = middle[np.clip(nearest, 0, middle.size - 1)]
    return out
