"""Checks that keep corrupt samples out of the data: time that runs backwards, values no sensor gives."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

STANDARD_GRAVITY = 9.80665
ACCEL_LIMIT_MPS2 = 32 * STANDARD_GRAVITY  # the widest range of accelerometers flown on autopilots
MAX_GAP_US = 3600 * 10**6  # no stream of a flight log pauses for an hour: samples that far off are corrupt


def increasing(t: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
    """Samples whose time strictly increases, after removing corrupt timestamps.

    A corrupt timestamp (a flipped high bit, say) must neither hide every sample after it nor stretch the
    log to millennia. So only the largest group of samples whose times lie within ``MAX_GAP_US`` of each
    other is kept; of those, points that break the order while their neighbours agree with each other are
    dropped (the first sample, with neighbours on one side only, when it breaks the order of the next
    two), and the running maximum then drops whatever still runs backwards.
    """
    n = t.size
    keep = np.ones(n, dtype=np.bool_)
    if n < 2:
        return keep
    step = np.diff(t)  # wraps for corrupt times 2**63 apart: a negative step, which is checked below
    ordered = bool((step > 0).all())
    if ordered and not (step > MAX_GAP_US).any():
        return keep
    del step
    near = _bulk(t, ordered)
    if ordered:
        return near
    index = np.flatnonzero(near)
    keep[:] = False
    keep[index] = _in_order(t[index])
    return keep


def _bulk(t: npt.NDArray[np.int64], ordered: bool) -> npt.NDArray[np.bool_]:
    """The samples of the largest group of times each within ``MAX_GAP_US`` of the next."""
    s = t if ordered else np.sort(t)
    step = np.diff(s)
    jumps = np.flatnonzero((step > MAX_GAP_US) | (step < 0))  # sorted: negative only when it wrapped
    if not jumps.size:
        return np.ones(t.size, dtype=np.bool_)
    firsts = np.concatenate([[0], jumps + 1])
    lasts = np.concatenate([jumps, [s.size - 1]])
    k = int(np.argmax(lasts - firsts))
    lo, hi = int(s[firsts[k]]), int(s[lasts[k]])
    inside: npt.NDArray[np.bool_] = (t >= lo) & (t <= hi)
    return inside


def _in_order(t: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
    n = t.size
    keep = np.ones(n, dtype=np.bool_)
    if n >= 3:
        keep[0] = not (t[0] >= t[1] and t[1] < t[2])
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


def _in_range(rows: npt.NDArray[np.floating], limit: float | None) -> npt.NDArray[np.bool_]:
    """Rows whose values are all finite and within ``limit``; two reductions when every row is."""
    if rows.size:
        low, high = float(rows.min()), float(rows.max())  # NaN propagates, and inf is beyond any limit
        if np.isfinite(low) and np.isfinite(high) and (limit is None or max(high, -low) <= limit):
            return np.ones(rows.shape[0], dtype=np.bool_)
    finite = np.asarray(np.isfinite(rows).all(axis=1), dtype=np.bool_)
    if limit is not None:
        finite &= (np.abs(np.where(finite[:, None], rows, 0.0)) <= limit).all(axis=1)
    return finite


def clean(
    label: str,
    t_us: npt.NDArray[np.int64],
    values: npt.NDArray[np.floating],
    warnings: list[str],
    limit: float | None = None,
) -> npt.NDArray[np.bool_]:
    """Mask of the samples of one stream that pass; what was dropped is added to ``warnings``."""
    rows = values.reshape(values.shape[0], int(np.prod(values.shape[1:], dtype=np.int64)))
    in_range = _in_range(rows, limit)
    if in_range.all():
        order_ok = increasing(t_us)
    else:
        order_ok = np.zeros(t_us.size, dtype=np.bool_)
        order_ok[in_range] = increasing(t_us[in_range])
        what = "not finite" if limit is None else f"not finite or beyond {limit:.0f}"
        warnings.append(f"{label}: dropped {int((~in_range).sum())} samples {what}")
    backwards = int((in_range & ~order_ok).sum())
    if backwards:
        warnings.append(f"{label}: dropped {backwards} samples whose time did not increase")
    return order_ok
