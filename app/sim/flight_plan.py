"""The flight as a pilot flies it: ground time, arming, take-off, hover(s), an optional leg, LAND, disarm.

Times are seconds since the log starts (ArduPilot logging while disarmed, LOG_DISARMED = 1, so the log
holds the ground time before arming). The path is a sum of smooth velocity steps, each a raised-cosine
ramp, so position, velocity and acceleration are exact closed forms on any time grid.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from app.errors import SimulationError

F64 = npt.NDArray[np.float64]
HoverMode = Literal["loiter", "poshold"]

# ArduCopter mode numbers, ModeReason, LogEvent and AP_Arming::Method values used here.
STABILIZE, LOITER, LAND, POSHOLD = 0, 5, 9, 16
RSN_RC_COMMAND, RSN_INITIALISED = 1, 26
EV_ARMED, EV_DISARMED, EV_AUTO_ARMED = 10, 11, 15
EV_LAND_COMPLETE_MAYBE, EV_LAND_COMPLETE, EV_NOT_LANDED, EV_EKF_YAW_RESET = 17, 18, 28, 62
ARM_METHOD_RUDDER, ARM_METHOD_LANDED = 0, 13

CLIMB_MPS, CLIMB_RAMP_S = 2.0, 1.5  # the pilot's climb in LOITER (PILOT_SPEED_UP is 2.5 m/s)
LAND_SPEED_MPS, LAND_SPEED_HIGH_MPS, LAND_ALT_LOW_M = 0.5, 1.5, 10.0  # ArduCopter LAND defaults
LEG_M, LEG_MPS, LEG_RAMP_S = 20.0, 4.0, 2.0
MIN_HOVER_S = 12.0  # a 10 s analysis window after the reader's 2 s settle rule


@dataclass(frozen=True)
class Step:
    """A change of velocity ``dv`` (NED, m/s) ramped in over ``ramp_s`` from ``start_s``."""

    start_s: float
    ramp_s: float
    dv: tuple[float, float, float]


@dataclass(frozen=True)
class FlightPlan:
    duration_s: float
    heading_rad: float
    gps_fix_s: float
    arm_s: float
    spool_s: float  # the pilot raises the throttle
    takeoff_s: float
    touchdown_s: float
    disarm_s: float
    hovers: tuple[tuple[float, float], ...]  # planned hover stretches (start_s, end_s)
    steps: tuple[Step, ...]
    modes: tuple[tuple[float, int, int], ...]  # (time_s, ModeNum, Rsn)
    events: tuple[tuple[float, int], ...]  # (time_s, EV Id)

    def kinematics(self, t_s: F64) -> tuple[F64, F64, F64]:
        """Planned position, velocity and acceleration (each (n, 3), NED from home) at ``t_s``."""
        pos, vel, acc = (np.zeros((t_s.size, 3)) for _ in range(3))
        for step in self.steps:
            x = np.clip((t_s - step.start_s) / step.ramp_s, 0.0, None)
            inside = x < 1.0
            ramp = np.where(inside, 0.5 - 0.5 * np.cos(np.pi * x), 1.0)
            area = np.where(inside, x / 2 - np.sin(np.pi * x) / (2 * np.pi), x - 0.5) * step.ramp_s
            slope = np.where(inside, 0.5 * np.pi * np.sin(np.pi * x), 0.0) / step.ramp_s
            dv = np.asarray(step.dv)
            pos += area[:, None] * dv
            vel += ramp[:, None] * dv
            acc += slope[:, None] * dv
        return pos, vel, acc

    def airborne(self, t_s: F64) -> npt.NDArray[np.bool_]:
        return (t_s >= self.takeoff_s) & (t_s < self.touchdown_s)


def _descent(start_s: float, altitude_m: float) -> tuple[list[Step], float]:
    """LAND from ``altitude_m``: fast above LAND_ALT_LOW, then LAND_SPEED to touchdown, as ArduCopter."""
    steps, t, remaining = [], start_s, altitude_m
    if altitude_m > LAND_ALT_LOW_M:
        steps.append(Step(t, 1.0, (0, 0, LAND_SPEED_HIGH_MPS)))
        t += (altitude_m - LAND_ALT_LOW_M) / LAND_SPEED_HIGH_MPS  # from mid-ramp to mid-ramp
        steps.append(Step(t, 1.0, (0, 0, LAND_SPEED_MPS - LAND_SPEED_HIGH_MPS)))
        remaining = LAND_ALT_LOW_M
    else:
        steps.append(Step(t, 1.0, (0, 0, LAND_SPEED_MPS)))
    touchdown = t + 0.5 + remaining / LAND_SPEED_MPS  # where a sharp step would reach the ground
    steps.append(Step(touchdown - 0.15, 0.3, (0, 0, -LAND_SPEED_MPS)))  # ground contact
    return steps, touchdown + 0.15


def make_plan(
    rng: np.random.Generator, duration_s: float, *, altitude_m: float = 8.0, hover_mode: HoverMode = "loiter",
    translate: bool = False,
) -> FlightPlan:
    """The flight of ``duration_s`` seconds; the hover gets whatever take-off and landing leave."""
    if not 2.0 <= altitude_m <= 50.0:
        raise SimulationError(f"--altitude {altitude_m:g} m: must be 2..50 m")
    gps_fix, mode_s, arm = 1.0 + rng.uniform(0, 1.0), 4.0 + rng.uniform(0, 0.5), 6.0 + rng.uniform(0, 0.5)
    spool = arm + 2.0
    takeoff = spool + 1.5
    climb_end = takeoff + altitude_m / CLIMB_MPS + CLIMB_RAMP_S
    _, touchdown_rel = _descent(0.0, altitude_m)
    tail = touchdown_rel + 1.4 + 3.0  # land detector ~1.4 s, then disarm; the log runs 3 s longer
    leg_s = LEG_M / LEG_MPS + LEG_RAMP_S if translate else 0.0
    hover_total = duration_s - climb_end - tail - leg_s
    need = MIN_HOVER_S * (2 if translate else 1)
    if hover_total < need:
        minimum = duration_s - hover_total + need
        raise SimulationError(f"--duration {duration_s:g} s is too short for this flight: at least "
                              f"{np.ceil(minimum):.0f} s (take-off, {need:g} s of hover, landing)")
    heading = float(rng.uniform(0, 2 * np.pi))
    steps = [Step(takeoff, CLIMB_RAMP_S, (0, 0, -CLIMB_MPS)),
             Step(takeoff + altitude_m / CLIMB_MPS, CLIMB_RAMP_S, (0, 0, CLIMB_MPS))]
    if translate:
        first = hover_total / 2
        leg_start = climb_end + first
        bearing = heading + rng.uniform(-0.5, 0.5)
        v = (LEG_MPS * np.cos(bearing), LEG_MPS * np.sin(bearing), 0.0)
        stop = (-v[0], -v[1], 0.0)
        steps += [Step(leg_start, LEG_RAMP_S, v), Step(leg_start + LEG_M / LEG_MPS, LEG_RAMP_S, stop)]
        hovers: tuple[tuple[float, float], ...] = (
            (climb_end, leg_start), (leg_start + leg_s, leg_start + leg_s + hover_total - first))
    else:
        hovers = ((climb_end, climb_end + hover_total),)
    land = hovers[-1][1]
    descent, touchdown = _descent(land, altitude_m)
    steps += descent
    maybe, complete = touchdown + 0.4, touchdown + 1.4
    hold = POSHOLD if hover_mode == "poshold" else LOITER
    return FlightPlan(
        duration_s=duration_s, heading_rad=heading, gps_fix_s=gps_fix,
        arm_s=arm, spool_s=spool, takeoff_s=takeoff, touchdown_s=touchdown, disarm_s=complete,
        hovers=hovers, steps=tuple(steps),
        modes=((0.0, STABILIZE, RSN_INITIALISED), (mode_s, hold, RSN_RC_COMMAND),
               (land, LAND, RSN_RC_COMMAND)),
        events=((arm, EV_ARMED), (spool + 0.1, EV_AUTO_ARMED), (takeoff + 0.3, EV_NOT_LANDED),
                (takeoff + 6.0, EV_EKF_YAW_RESET), (maybe, EV_LAND_COMPLETE_MAYBE),
                (complete, EV_LAND_COMPLETE), (complete, EV_DISARMED)),
    )
