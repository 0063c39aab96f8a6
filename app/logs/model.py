"""The typed result of reading a flight log: what the analysis needs, in SI units, on one time base.

Times are seconds since the log's first timestamp (``FlightLog.start_us`` on the autopilot's own clock).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from functools import cached_property
from typing import Literal

import numpy as np
import numpy.typing as npt

from app.numeric import median

FloatArray = npt.NDArray[np.float64]
Float32Array = npt.NDArray[np.float32]
LogFormat = Literal["dataflash-bin", "dataflash-text", "tlog", "ulog", "imu-csv"]


def median_rate_hz(t_s: FloatArray) -> float:
    """Sample rate from the median spacing of increasing times; 0.0 with fewer than two samples."""
    if t_s.size < 2:
        return 0.0
    dt = float(median(np.diff(t_s)))
    return 1.0 / dt if dt > 0 else 0.0


class _Sampled:
    """Rate and length of anything with sample times ``t_s``."""

    t_s: FloatArray

    @cached_property
    def rate_hz(self) -> float:
        """A median over every sample: worth computing once (the times are never changed after reading)."""
        return median_rate_hz(self.t_s)

    def __len__(self) -> int:
        return int(self.t_s.size)


@dataclass(frozen=True)
class Series(_Sampled):
    """One or more channels sampled together. ``values`` is (n,) or (n, channels)."""

    name: str
    t_s: FloatArray
    values: FloatArray
    unit: str
    columns: tuple[str, ...] = ()


@dataclass(frozen=True)
class AccelStream(_Sampled):
    """Accelerometer samples of one sensor, body frame, m/s^2, shape (n, 3).

    float32, the precision autopilots log accelerations in: a long high-rate log holds millions of
    samples, and float64 would double the largest part of a reader's memory for no information.
    """

    source: str
    instance: int
    t_s: FloatArray
    accel_mps2: Float32Array


@dataclass(frozen=True)
class ModeInterval:
    """A flight mode held from ``start_s`` to ``end_s`` (the next mode change or the end of the log)."""

    start_s: float
    end_s: float
    number: int
    name: str


@dataclass(frozen=True)
class Interval:
    start_s: float
    end_s: float


@dataclass(frozen=True)
class Identity:
    """Who flew: enough to tell one airframe from another across flights."""

    autopilot: Literal["ardupilot", "px4", "unknown"] = "unknown"
    firmware: str | None = None
    board_type: str | None = None
    board_id: str | None = None
    frame: str | None = None
    vehicle_type: str | None = None
    sysid: int | None = None


@dataclass
class FlightLog:
    """Everything propwatch reads from one log. Absent signals are ``None`` or empty, never invented."""

    path: str
    format: LogFormat
    start_us: int
    duration_s: float
    identity: Identity
    accel: list[AccelStream] = field(default_factory=list)
    modes: list[ModeInterval] = field(default_factory=list)
    armed: list[Interval] | None = None
    throttle: Series | None = None
    altitude_m: Series | None = None
    climb_rate_mps: Series | None = None
    velocity_ned_mps: Series | None = None
    ground_speed_mps: Series | None = None
    attitude_deg: Series | None = None
    motors_pwm: Series | None = None
    vibration: list[Series] = field(default_factory=list)
    params: dict[str, float] = field(default_factory=dict)
    # the autopilot's text messages (DataFlash MSG, MAVLink STATUSTEXT, ULog logged messages):
    # seconds since the log start (None where the log gives no time) and the text
    messages: list[tuple[float | None, str]] = field(default_factory=list)
    utc_start: datetime | None = None
    warnings: list[str] = field(default_factory=list)

    def best_accel(self) -> AccelStream | None:
        """The stream that resolves rotor vibration best: highest rate, then lowest instance."""
        if not self.accel:
            return None
        return max(self.accel, key=lambda s: (round(s.rate_hz), len(s) > 0, -s.instance))
