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

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.analysis.grid import GRID_HZ, TRIM_STEP_S, hold, rolling_median, rolling_std
from app.analysis.stand_ins import accel_on_grid, climbed, rotors_running, steady_thrust
from app.logs.model import FlightLog

Mask = npt.NDArray[np.bool_]
F64 = npt.NDArray[np.float64]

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
        vn, ve, vd = (hold(vel, grid, i) for i in range(3))
        horizontal = None if vn is None or ve is None else np.hypot(vn, ve)
        vertical = vd
    else:
        horizontal = hold(log.ground_speed_mps, grid)
        vertical = None
    if vertical is None:
        vertical = hold(log.climb_rate_mps, grid)
    return horizontal, vertical


def _tilt_from_trim(log: FlightLog, grid: F64, cfg: HoverConfig) -> tuple[F64, F64] | None:
    """Tilt from the attitude's rolling median, and that trim's own tilt, in degrees."""
    roll, pitch = hold(log.attitude_deg, grid, 0), hold(log.attitude_deg, grid, 1)
    if roll is None or pitch is None or np.all(np.isnan(roll)):
        return None
    width = int(cfg.trim_window_s * GRID_HZ)
    step = int(GRID_HZ * TRIM_STEP_S)
    roll_trim, pitch_trim = rolling_median(roll, width, step), rolling_median(pitch, width, step)
    from_trim: F64 = np.hypot(roll - roll_trim, pitch - pitch_trim)
    cos_trim = np.cos(np.radians(roll_trim)) * np.cos(np.radians(pitch_trim))
    trim: F64 = np.degrees(np.arccos(np.clip(cos_trim, -1.0, 1.0)))
    return from_trim, trim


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
    alt, throttle = hold(log.altitude_m, grid), hold(log.throttle, grid)
    if alt is not None:
        rules.apply(f"altitude > {cfg.min_altitude_m:g} m", np.nan_to_num(alt) > cfg.min_altitude_m, "")
    else:
        height = climbed(log, grid)
        rules.apply(f"altitude > {cfg.min_altitude_m:g} m (from the vertical speed)",
                    None if height is None else height > cfg.min_altitude_m, "no altitude")
    rules.apply(f"throttle > {cfg.min_throttle:g}",
                None if throttle is None else np.nan_to_num(throttle) > cfg.min_throttle, "no throttle")
    horizontal, vertical = _speeds(log, grid)
    rules.apply(f"|vz| < {cfg.max_vertical_speed_mps:g} m/s", _below(vertical, cfg.max_vertical_speed_mps),
                "no vertical speed")
    rules.apply(f"horizontal speed < {cfg.max_horizontal_speed_mps:g} m/s",
                _below(horizontal, cfg.max_horizontal_speed_mps), "no horizontal speed")
    accel = accel_on_grid(log, grid) if throttle is None else None
    if throttle is None and alt is None and log.armed is None:
        rules.apply("rotors running (accelerometer vibration)", None if accel is None else
                    rotors_running(accel[1], cfg.min_vibration_share, cfg.min_vibration_mps2),
                    "no accelerometer vibration")
    if throttle is None:
        limit = cfg.max_thrust_change_mps2
        thrust = None if accel is None else steady_thrust(*accel, cfg.trim_window_s, limit)
        rules.apply(f"thrust steady within {cfg.max_thrust_change_mps2:g} m/s^2 (accelerometer)", thrust,
                    "no accelerometer")
    tilt = _tilt_from_trim(log, grid, cfg)
    rules.apply(f"tilt within {cfg.max_tilt_deg:g} deg of trim",
                None if tilt is None else _below(tilt[0], cfg.max_tilt_deg), "no attitude")
    rules.apply(f"trim < {cfg.max_trim_deg:g} deg",
                None if tilt is None else _below(tilt[1], cfg.max_trim_deg), "no attitude")
    steady = None
    if throttle is not None:
        steady = rolling_std(throttle, int(cfg.throttle_window_s * GRID_HZ)) < cfg.max_throttle_std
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
