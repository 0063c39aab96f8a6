"""What every part of a simulated log needs: the flight, its clocks and where it took place."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime

import numpy as np
import numpy.typing as npt

from app.sim.airframe import Airframe
from app.sim.flight_plan import FlightPlan
from app.sim.physics import GRID_HZ, FlightState
from app.sim.sensors import SensorChain

F64 = npt.NDArray[np.float64]
U64 = npt.NDArray[np.uint64]
LOOP_HZ = 400  # SCHED_LOOP_RATE: every message is written from a main-loop tick
GPS_EPOCH = datetime(1980, 1, 6, tzinfo=UTC)
GPS_UTC_LEAP_S = 18  # GPS - UTC since 2017-01-01
HOME = (-35.363261, 149.165230, 584.0)  # ArduPilot SITL's home (lat, lng, alt m), a field in Canberra


@dataclass(frozen=True)
class LogContext:
    airframe: Airframe
    plan: FlightPlan
    state: FlightState
    chain: SensorChain
    rng: np.random.Generator
    boot_us: int  # autopilot clock when the log starts (its first message)
    start_utc: datetime  # UTC at the log's first message
    imu_rate_hz: int
    batch: bool
    raw_imu: bool

    def us(self, t_s: F64 | float, offset_us: int = 0) -> U64:
        """Autopilot boot time in microseconds of log times ``t_s``."""
        out: U64 = np.rint(np.asarray(t_s, np.float64) * 1e6 + self.boot_us + offset_us).astype(np.uint64)
        return out

    def ticks(self, rate_hz: float, start_s: float = 0.0) -> F64:
        """Log times of main-loop ticks at ``rate_hz`` (a divisor of the loop rate), with their few
        microseconds of scheduling jitter."""
        step = max(1, round(LOOP_HZ / rate_hz))
        k = np.arange(int(np.ceil(start_s * LOOP_HZ)), int(self.plan.duration_s * LOOP_HZ), step)
        out: F64 = k / LOOP_HZ + self.rng.integers(0, 25, k.size) * 1e-6
        return out

    def grid(self, values: F64, t_s: F64) -> F64:
        """Grid values at the grid point just before each of ``t_s`` (what a loop tick sees)."""
        index = np.clip((t_s * GRID_HZ).astype(np.int64), 0, self.state.t_s.size - 1)
        out: F64 = values[index]
        return out

    def gps_time(self, t_s: F64) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """GPS week and millisecond of week at log times ``t_s``."""
        gps_s = (self.start_utc - GPS_EPOCH).total_seconds() + GPS_UTC_LEAP_S + t_s
        week = np.floor(gps_s / 604800).astype(np.int64)
        ms = np.rint((gps_s - week * 604800) * 1000).astype(np.int64)
        return week, ms
