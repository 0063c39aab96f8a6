"""Checks that keep corrupt samples out of the data: time that runs backwards, values no sensor gives."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

STANDARD_GRAVITY = 9.80665
ACCEL_LIMIT_MPS2 = 32 * STANDARD_GRAVITY  # the widest range of accelerometers flown on autopilots
MAX_END_JUMP_US = 3600 * 10**6  # a first or last sample an hour away from the rest is a corrupt time


def increasing(t: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
    """Samples whose time strictly increases, after removing isolated spikes and dips.

    A single corrupt timestamp far in the future must not hide every sample after it, so points that
    break the order while their neighbours agree with each other are dropped before the running maximum.
    The first and the last sample have a neighbour on one side only; they are dropped when they break the
    order of the next two, or lie further from their neighbour than both ``MAX_END_JUMP_US`` and the
    span of the samples between them (a flipped high bit would otherwise stretch a log to millennia).
    """
    n = t.size
    keep = np.ones(n, dtype=np.bool_)
    if n >= 3:
        first, second, third, penult, last = (int(v) for v in (t[0], t[1], t[2], t[-2], t[-1]))
        far = max(penult - second, MAX_END_JUMP_US)
        keep[0] = not ((first >= second and second < third) or second - first > far)
        keep[-1] = not last - penult > far
    if n < 2 or (keep.all() and bool((t[1:] > t[:-1]).all())):
        return keep
    if n >= 3:
        mid = t[1:-1]
        before, after = t[:-2], t[2:]
        neighbours_ok = before < after
        odd = neighbours_ok & ((mid < before) | (mid > after))
        keep[1:-1] = ~odd
    kept = t[keep]
    running = np.maximum.accumulate(kept)
    ok = np.ones(kept.size, dtype=np.bool_)
    ok[1:] = kept[1:] > running[:-1]
    keep[np.flatnonzero(keep)] = ok
    return keep


def clean(
    label: str,
    t_us: npt.NDArray[np.int64],
    values: npt.NDArray[np.floating],
    warnings: list[str],
    limit: float | None = None,
) -> npt.NDArray[np.bool_]:
    """Mask of the samples of one stream that pass; what was dropped is added to ``warnings``."""
    rows = values.reshape(values.shape[0], -1)
    finite = np.asarray(np.isfinite(rows).all(axis=1), dtype=np.bool_)
    in_range = finite.copy()
    if limit is not None:
        in_range &= (np.abs(np.where(finite[:, None], rows, 0.0)) <= limit).all(axis=1)
    order_ok = np.zeros(t_us.size, dtype=np.bool_)
    order_ok[in_range] = increasing(t_us[in_range])
    if (~in_range).any():
        what = "not finite" if limit is None else f"not finite or beyond {limit:.0f}"
        warnings.append(f"{label}: dropped {int((~in_range).sum())} samples {what}")
    backwards = int((in_range & ~order_ok).sum())
    if backwards:
        warnings.append(f"{label}: dropped {backwards} samples whose time did not increase")
    return order_ok
