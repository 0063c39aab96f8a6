"""Stand-ins for the signals a log lacks, on the hover rules' grid: the height above the ground from the
vertical speed, and from the accelerometer whether the thrust is steady and the rotors are running."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from app.analysis.grid import GRID_HZ, TRIM_STEP_S, hold, rolling_median
from app.logs.model import FlightLog

F64 = npt.NDArray[np.float64]
Mask = npt.NDArray[np.bool_]


def climbed(log: FlightLog, grid: F64) -> F64 | None:
    """Height above the ground from the integrated vertical speed, for logs without an altitude: an
    armed vehicle idling on the ground is steady, but not flying. The ground is the level at each
    arming (the integral drifts a metre or so over a flight), or without arming events the lowest level
    the integral holds for a while (its 5th percentile)."""
    vel = log.velocity_ned_mps
    climb = None
    if vel is not None and vel.values.ndim == 2 and vel.values.shape[1] >= 3:
        down = hold(vel, grid, 2)
        climb = None if down is None else -down
    if climb is None:
        climb = hold(log.climb_rate_mps, grid)
    if climb is None:
        return None
    height: F64 = np.cumsum(np.nan_to_num(climb)) / GRID_HZ
    if not log.armed:
        return height - float(np.percentile(height, 5))
    ground = np.full(grid.size, float(np.percentile(height, 5)))
    for iv in log.armed:
        inside = (grid >= iv.start_s) & (grid <= iv.end_s)
        if inside.any():
            ground[inside] = height[np.argmax(inside)]
    out: F64 = height - ground
    return out


def accel_on_grid(log: FlightLog, grid: F64) -> tuple[F64, F64, F64] | None:
    """Over the second around each grid point, of the best stream: the magnitude of the mean specific
    force, the std of its magnitude (the vibration the rotors put into it) and the sample count, (n,)
    each; NaN without samples."""
    stream = log.best_accel()
    if stream is None or len(stream) < 2:
        return None
    a = stream.accel_mps2.astype(np.float64)
    lo, hi = np.searchsorted(stream.t_s, grid - 0.5), np.searchsorted(stream.t_s, grid + 0.5)
    n = (hi - lo).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        sums = np.concatenate([np.zeros((1, 3)), np.cumsum(a, axis=0)])
        force = np.linalg.norm((sums[hi] - sums[lo]) / n[:, None], axis=1)
        magnitude = np.linalg.norm(a, axis=1)
        s1 = np.concatenate([[0.0], np.cumsum(magnitude)])
        s2 = np.concatenate([[0.0], np.cumsum(magnitude**2)])
        mean = (s1[hi] - s1[lo]) / n
        vibration = np.sqrt(np.maximum((s2[hi] - s2[lo]) / n - mean**2, 0.0))
    few = n < 4
    force[few], vibration[few] = np.nan, np.nan
    return force, vibration, n


def rotors_running(vibration: F64, share: float, floor_mps2: float) -> Mask:
    """Where the vibration is ``share`` of the log's typical level and above the motors-off floor."""
    typical = float(np.nanmedian(vibration)) if np.isfinite(vibration).any() else 0.0
    floor = max(floor_mps2, share * typical)
    return np.nan_to_num(vibration, nan=0.0) > floor


def steady_thrust(force: F64, vibration: F64, samples: F64, trim_window_s: float, limit_mps2: float) -> Mask:
    """A multirotor's specific force lies along its thrust, so it shows no tilt; its magnitude is
    thrust over mass and moves with vertical acceleration and with every manoeuvre's thrust change.
    The limit widens to three times the noise of a 1 s mean where the vibration is strong."""
    width = int(trim_window_s * GRID_HZ)
    trim = rolling_median(force, width, int(GRID_HZ * TRIM_STEP_S))
    with np.errstate(invalid="ignore", divide="ignore"):
        limit = np.maximum(limit_mps2, 3.0 * vibration / np.sqrt(samples))
    return np.nan_to_num(np.abs(force - trim), nan=np.inf) < np.nan_to_num(limit, nan=0.0)
