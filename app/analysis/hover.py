"""Stable hover windows: where the accelerometer mostly hears propellers and airframe, not manoeuvres.

Every rule is evaluated on one 10 Hz grid. A rule whose signal the log lacks is not applied, and the
window's reason says so, so that a log without modes or position still yields windows from what it has.
A log without throttle falls back on the accelerometer: the thrust is steady when the magnitude of the
specific force is; and one with nothing but an accelerometer (an IMU CSV) takes "rotors running" from
the vibration the rotors put into it.
Each rule's share of the rejected time is kept (``HoverReport``): it is how a flight's ``unknown`` is
explained and how the rules were reviewed (docs/method.md).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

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
    min_duration_s: float = 4.0  # two 2 s segments: a flight's evidence is pooled over its stretches
    settle_after_mode_change_s: float = 2.0
    # steady flight, not only hover: looser than 0.5 and 1 m/s cost no measured detection or false alarm
    # (bench/evaluation.py --hover) and give hand-flown flights more evidence
    max_vertical_speed_mps: float = 1.0
    max_horizontal_speed_mps: float = 3.0
    max_tilt_deg: float = 5.0  # from the attitude's own trim: wind and centre of gravity lean a hover
    trim_window_s: float = 10.0
    max_trim_deg: float = 15.0
    min_altitude_m: float = 1.0
    min_throttle: float = 0.1
    max_throttle_std: float = 0.05
    throttle_window_s: float = 2.0
    # accelerometer-only fallback: rotors running when the 1 s vibration is this share of the flight's
    # typical level (and above the motors-off floor)
    min_vibration_share: float = 0.3
    min_vibration_mps2: float = 0.2
    max_thrust_change_mps2: float = 0.5  # 1 s mean |specific force| from its 10 s median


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


@dataclass(frozen=True)
class HoverReport:
    """The windows, and where the rest of the log went: seconds each rule removed from what the rules
    before it had left (in the order applied), and the steady seconds in stretches too short to use."""

    windows: list[HoverWindow]
    rejected_s: dict[str, float] = field(default_factory=dict)
    too_short_s: float = 0.0
    log_s: float = 0.0

    @property
    def steady_s(self) -> float:
        return sum(w.duration_s for w in self.windows)

    def main_obstacle(self) -> str | None:
        """The rule that removed the most time."""
        return max(self.rejected_s, key=lambda k: self.rejected_s[k]) if self.rejected_s else None


class _Rules:
    def __init__(self, grid: F64) -> None:
        self.grid = grid
        self.ok: Mask = np.ones(grid.size, dtype=np.bool_)
        self.applied: list[str] = []
        self.missing: list[str] = []
        self.rejected_s: dict[str, float] = {}

    def apply(self, name: str, mask: Mask | None, why_missing: str) -> None:
        if mask is None:
            self.missing.append(why_missing)
        else:
            self.rejected_s[name] = self.rejected_s.get(name, 0.0) + float(np.sum(self.ok & ~mask)) / GRID_HZ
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


def _climbed(log: FlightLog, grid: F64) -> F64 | None:
    """Height above the ground from the integrated vertical speed, for logs without an altitude: an
    armed vehicle idling on the ground is steady, but not flying. The ground is the level at each
    arming (the integral drifts a metre or so over a flight), or without arming events the lowest level
    the integral holds for a while (its 5th percentile)."""
    vel = log.velocity_ned_mps
    climb = None
    if vel is not None and vel.values.ndim == 2 and vel.values.shape[1] >= 3:
        down = _hold(vel, grid, 2)
        climb = None if down is None else -down
    if climb is None:
        climb = _hold(log.climb_rate_mps, grid)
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


def _accel_grid(log: FlightLog, grid: F64) -> tuple[F64, F64, F64] | None:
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


def _running(vibration: F64, cfg: HoverConfig) -> Mask:
    typical = float(np.nanmedian(vibration)) if np.isfinite(vibration).any() else 0.0
    floor = max(cfg.min_vibration_mps2, cfg.min_vibration_share * typical)
    return np.nan_to_num(vibration, nan=0.0) > floor


def _steady_thrust(force: F64, vibration: F64, samples: F64, cfg: HoverConfig) -> Mask:
    """A multirotor's specific force lies along its thrust, so it shows no tilt; its magnitude is
    thrust over mass and moves with vertical acceleration and with every manoeuvre's thrust change.
    The limit widens to three times the noise of a 1 s mean where the vibration is strong."""
    width = int(cfg.trim_window_s * GRID_HZ)
    trim = _rolling_median(force, width, int(GRID_HZ * TRIM_STEP_S))
    with np.errstate(invalid="ignore", divide="ignore"):
        limit = np.maximum(cfg.max_thrust_change_mps2, 3.0 * vibration / np.sqrt(samples))
    return np.nan_to_num(np.abs(force - trim), nan=np.inf) < np.nan_to_num(limit, nan=0.0)


def hover_windows(log: FlightLog, cfg: HoverConfig = HoverConfig()) -> list[HoverWindow]:
    """Maximal stretches of at least ``cfg.min_duration_s`` where every applicable rule holds."""
    return hover_report(log, cfg).windows


def hover_report(log: FlightLog, cfg: HoverConfig = HoverConfig()) -> HoverReport:
    """``hover_windows`` with the time each rule removed."""
    if log.duration_s <= 0 or not log.accel:
        return HoverReport([], log_s=max(log.duration_s, 0.0))
    grid = np.arange(0.0, log.duration_s, 1.0 / GRID_HZ)
    rules = _Rules(grid)
    rules.apply("altitude-holding mode", _mode_mask(log, grid, cfg), "no flight modes")
    rules.apply("armed", _armed_mask(log, grid), "no arming state")
    alt, throttle = _hold(log.altitude_m, grid), _hold(log.throttle, grid)
    if alt is not None:
        rules.apply(f"altitude > {cfg.min_altitude_m:g} m", np.nan_to_num(alt) > cfg.min_altitude_m, "")
    else:
        climbed = _climbed(log, grid)
        rules.apply(f"altitude > {cfg.min_altitude_m:g} m (from the vertical speed)",
                    None if climbed is None else climbed > cfg.min_altitude_m, "no altitude")
    rules.apply(f"throttle > {cfg.min_throttle:g}",
                None if throttle is None else np.nan_to_num(throttle) > cfg.min_throttle, "no throttle")
    horizontal, vertical = _speeds(log, grid)
    rules.apply(f"|vz| < {cfg.max_vertical_speed_mps:g} m/s", _below(vertical, cfg.max_vertical_speed_mps),
                "no vertical speed")
    rules.apply(f"horizontal speed < {cfg.max_horizontal_speed_mps:g} m/s",
                _below(horizontal, cfg.max_horizontal_speed_mps), "no horizontal speed")
    accel = _accel_grid(log, grid) if throttle is None else None
    if throttle is None and alt is None and log.armed is None:
        rules.apply("rotors running (accelerometer vibration)", None if accel is None else
                    _running(accel[1], cfg), "no accelerometer vibration")
    if throttle is None:
        rules.apply(f"thrust steady within {cfg.max_thrust_change_mps2:g} m/s^2 (accelerometer)",
                    None if accel is None else _steady_thrust(*accel, cfg), "no accelerometer")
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
    runs, too_short = _runs(grid, rules.ok, cfg.min_duration_s)
    return HoverReport([HoverWindow(s, e, reason) for s, e in runs], rules.rejected_s, too_short,
                       float(log.duration_s))


def _runs(grid: F64, ok: Mask, min_duration_s: float) -> tuple[list[tuple[float, float]], float]:
    """The stretches of at least ``min_duration_s``, and the seconds in shorter ones."""
    edges = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    step = 1.0 / GRID_HZ
    out, short = [], 0.0
    for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
        t0, t1 = float(grid[s]), float(grid[e - 1]) + step
        if t1 - t0 >= min_duration_s:
            out.append((round(t0, 3), round(t1, 3)))
        else:
            short += t1 - t0
    return out, short
