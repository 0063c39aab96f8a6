"""Stable hover windows: where the accelerometer mostly hears propellers and airframe, not manoeuvres.

Every rule is evaluated on one 10 Hz grid. A rule whose signal the log lacks is not applied, and the
window's reason says so, so that a log without modes or position still yields windows from what it has.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.logs.model import FlightLog, Series

Mask = npt.NDArray[np.bool_]
F64 = npt.NDArray[np.float64]
GRID_HZ = 10.0
TRIM_STEP_S = 0.5

# Modes in which the autopilot holds altitude (and mostly position) by itself.
HOLDING_MODES = frozenset({
    "ALT_HOLD", "GUIDED", "LOITER", "POSHOLD", "BRAKE", "QHOVER", "QLOITER",  # ArduPilot
    "ALTCTL", "POSCTL", "AUTO_LOITER", "OFFBOARD",  # PX4
})
# Holding only while the vehicle stands still: the speed rules decide that.
STATIONARY_MODES = frozenset({"AUTO", "AUTO_MISSION", "GUIDED_NOGPS"})


@dataclass(frozen=True)
class HoverConfig:
    min_duration_s: float = 10.0
    settle_after_mode_change_s: float = 2.0
    max_vertical_speed_mps: float = 0.5
    max_horizontal_speed_mps: float = 1.0
    max_tilt_deg: float = 5.0  # from the attitude's own trim: wind and centre of gravity lean a hover
    trim_window_s: float = 10.0
    max_trim_deg: float = 15.0
    min_altitude_m: float = 1.0
    min_throttle: float = 0.1
    max_throttle_std: float = 0.05
    throttle_window_s: float = 2.0


@dataclass(frozen=True)
class HoverWindow:
    start_s: float
    end_s: float
    reason: str

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


def _hold(series: Series | None, grid: F64, column: int | None = None) -> F64 | None:
    """Series values on the grid, each grid point taking the latest sample at or before it."""
    if series is None or len(series) < 2:
        return None
    values = series.values if column is None else series.values[:, column]
    idx = np.searchsorted(series.t_s, grid, side="right") - 1
    out = values[np.clip(idx, 0, None)].astype(np.float64)
    out[(idx < 0) | (grid > series.t_s[-1] + 1.0)] = np.nan
    return out


def _rolling_std(x: F64, width: int) -> F64:
    if x.size < width or width < 2:
        return np.zeros_like(x)
    windows = np.lib.stride_tricks.sliding_window_view(np.nan_to_num(x), width)
    std = np.full_like(x, np.inf)
    std[width // 2 : width // 2 + windows.shape[0]] = windows.std(axis=1)
    return std


class _Rules:
    def __init__(self, grid: F64) -> None:
        self.grid = grid
        self.ok: Mask = np.ones(grid.size, dtype=np.bool_)
        self.applied: list[str] = []
        self.missing: list[str] = []

    def apply(self, name: str, mask: Mask | None, why_missing: str) -> None:
        if mask is None:
            self.missing.append(why_missing)
        else:
            self.ok &= mask
            self.applied.append(name)


def _mode_mask(log: FlightLog, grid: F64, cfg: HoverConfig) -> Mask | None:
    if not log.modes:
        return None
    mask = np.zeros(grid.size, dtype=np.bool_)
    for m in log.modes:
        if m.name in HOLDING_MODES or m.name in STATIONARY_MODES:
            mask |= (grid >= m.start_s + cfg.settle_after_mode_change_s) & (grid < m.end_s)
    return mask


def _armed_mask(log: FlightLog, grid: F64) -> Mask | None:
    if log.armed is None:
        return None
    mask = np.zeros(grid.size, dtype=np.bool_)
    for iv in log.armed:
        mask |= (grid >= iv.start_s) & (grid <= iv.end_s)
    return mask


def _below(x: F64 | None, limit: float) -> Mask | None:
    return None if x is None else np.nan_to_num(np.abs(x), nan=np.inf) < limit


def _speeds(log: FlightLog, grid: F64) -> tuple[F64 | None, F64 | None]:
    vel = log.velocity_ned_mps
    if vel is not None and vel.values.ndim == 2:
        vn, ve, vd = (_hold(vel, grid, i) for i in range(3))
        horizontal = None if vn is None or ve is None else np.hypot(vn, ve)
        vertical = vd
    else:
        horizontal = _hold(log.ground_speed_mps, grid)
        vertical = None
    if vertical is None:
        vertical = _hold(log.climb_rate_mps, grid)
    return horizontal, vertical


def _rolling_median(x: F64, width: int, step: int) -> F64:
    """Median of the ``width`` samples around each point, computed every ``step`` samples and taken
    from the nearest: a trim changes over seconds, and a median per grid point would cost more than
    the rest of the analysis."""
    if x.size < width or width < 2:
        return np.full_like(x, np.nanmedian(x) if x.size else np.nan)
    windows = np.lib.stride_tricks.sliding_window_view(x, width)[:: max(step, 1)]
    gaps = np.isnan(windows).any(axis=1)
    middle = np.median(windows, axis=1)  # nanmedian only where needed: it is many times slower
    if gaps.any():
        with warnings.catch_warnings():
            # A window before the first or after the last sample holds only NaN; its trim stays NaN and fails.
            warnings.simplefilter("ignore", RuntimeWarning)
            middle[gaps] = np.nanmedian(windows[gaps], axis=1)
    nearest = np.rint((np.arange(x.size) - width // 2) / max(step, 1)).astype(np.intp)
    out: F64 = middle[np.clip(nearest, 0, middle.size - 1)]
    return out


def _tilt_from_trim(log: FlightLog, grid: F64, cfg: HoverConfig) -> tuple[F64, F64] | None:
    """Tilt from the attitude's rolling median, and that trim's own tilt, in degrees."""
    roll, pitch = _hold(log.attitude_deg, grid, 0), _hold(log.attitude_deg, grid, 1)
    if roll is None or pitch is None or np.all(np.isnan(roll)):
        return None
    width = int(cfg.trim_window_s * GRID_HZ)
    step = int(GRID_HZ * TRIM_STEP_S)
    roll_trim, pitch_trim = _rolling_median(roll, width, step), _rolling_median(pitch, width, step)
    from_trim: F64 = np.hypot(roll - roll_trim, pitch - pitch_trim)
    cos_trim = np.cos(np.radians(roll_trim)) * np.cos(np.radians(pitch_trim))
    trim: F64 = np.degrees(np.arccos(np.clip(cos_trim, -1.0, 1.0)))
    return from_trim, trim


def hover_windows(log: FlightLog, cfg: HoverConfig = HoverConfig()) -> list[HoverWindow]:
    """Maximal stretches of at least ``cfg.min_duration_s`` where every applicable rule holds."""
    if log.duration_s <= 0 or not log.accel:
        return []
    grid = np.arange(0.0, log.duration_s, 1.0 / GRID_HZ)
    rules = _Rules(grid)
    rules.apply("altitude-holding mode", _mode_mask(log, grid, cfg), "no flight modes")
    rules.apply("armed", _armed_mask(log, grid), "no arming state")
    alt, throttle = _hold(log.altitude_m, grid), _hold(log.throttle, grid)
    airborne = None if alt is None else np.nan_to_num(alt) > cfg.min_altitude_m
    rules.apply(f"altitude > {cfg.min_altitude_m:g} m", airborne, "no altitude")
    rules.apply(f"throttle > {cfg.min_throttle:g}",
                None if throttle is None else np.nan_to_num(throttle) > cfg.min_throttle, "no throttle")
    horizontal, vertical = _speeds(log, grid)
    rules.apply(f"|vz| < {cfg.max_vertical_speed_mps:g} m/s", _below(vertical, cfg.max_vertical_speed_mps),
                "no vertical speed")
    rules.apply(f"horizontal speed < {cfg.max_horizontal_speed_mps:g} m/s",
                _below(horizontal, cfg.max_horizontal_speed_mps), "no horizontal speed")
    tilt = _tilt_from_trim(log, grid, cfg)
    rules.apply(f"tilt within {cfg.max_tilt_deg:g} deg of trim",
                None if tilt is None else _below(tilt[0], cfg.max_tilt_deg), "no attitude")
    rules.apply(f"trim < {cfg.max_trim_deg:g} deg",
                None if tilt is None else _below(tilt[1], cfg.max_trim_deg), "no attitude")
    steady = None
    if throttle is not None:
        steady = _rolling_std(throttle, int(cfg.throttle_window_s * GRID_HZ)) < cfg.max_throttle_std
    rules.apply("throttle steady", steady, "no throttle")
    reason = "; ".join(rules.applied)
    if rules.missing:
        reason += "; not checked: " + ", ".join(dict.fromkeys(rules.missing))
    return [HoverWindow(s, e, reason) for s, e in _runs(grid, rules.ok, cfg.min_duration_s)]


def _runs(grid: F64, ok: Mask, min_duration_s: float) -> list[tuple[float, float]]:
    edges = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    step = 1.0 / GRID_HZ
    out = []
    for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
        t0, t1 = float(grid[s]), float(grid[e - 1]) + step
        if t1 - t0 >= min_duration_s:
            out.append((round(t0, 3), round(t1, 3)))
    return out
