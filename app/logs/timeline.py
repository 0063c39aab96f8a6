"""Autopilot clock times to the FlightLog's time base, and held states (modes, arming) to intervals."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from app.logs.model import FloatArray


def seconds_since(t_us: npt.NDArray[np.int64], start_us: int) -> FloatArray:
    """Times in microseconds on the autopilot's clock as seconds since ``start_us``."""
    seconds: FloatArray = (t_us - start_us) / 1e6
    return seconds


def state_runs(
    t_s: FloatArray, state: npt.NDArray[np.int64], end_s: float
) -> list[tuple[float, float, int, int]]:
    """Runs of one value of a state sampled at ``t_s``: (start, end, value, index of the run's first sample).

    Each run ends where the next begins, the last at ``end_s`` (or at its own start, when that is later).
    Flight modes and arming are held until they change, so this is how both become intervals.
    """
    if not state.size:
        return []
    first = np.flatnonzero(np.concatenate([[True], state[1:] != state[:-1]]))
    starts = t_s[first]
    ends = np.append(starts[1:], max(end_s, float(starts[-1])))
    return [(float(s), float(e), int(state[i]), int(i)) for s, e, i in zip(starts, ends, first, strict=True)]
