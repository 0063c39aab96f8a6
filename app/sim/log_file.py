"""A simulated flight as the DataFlash log ArduCopter 4.3.6 on a CubeOrange writes, logging while
disarmed: startup parameters, boot messages and version first, then modes, arming events and every
stream at its usual rate."""

from __future__ import annotations

import numpy as np

from app.sim.dataflash_writer import ARDUCOPTER_4_3 as F
from app.sim.dataflash_writer import DataFlashWriter
from app.sim.flight_plan import ARM_METHOD_LANDED, ARM_METHOD_RUDDER, EV_EKF_YAW_RESET
from app.sim.log_context import LOOP_HZ, LogContext
from app.sim.log_sensors import BATCH_COUNT, add_batches, add_imu, add_raw, add_vibe
from app.sim.log_vehicle import EKF_CORES, add_attitude, add_control, add_ekf, add_gps, add_motors_and_battery

FIRMWARE = "ArduCopter V4.3.6 (0c5e999c)"
GIT_HASH = 0x0C5E999C
BOARD_TYPE, BOARD_SUBTYPE, APJ_ID = 10, 5009, 140  # HAL_BOARD_CHIBIOS, CubeOrange
LOG_BITMASK_DEFAULT, IMU_FAST, IMU_RAW = 176126, 1 << 18, 1 << 19
BATCH_MASK = 1  # INS_LOG_BAT_MASK with --batch: the first IMU, as ArduPilot's vibration guide sets it


def _params(ctx: LogContext) -> tuple[dict[str, float], dict[str, float]]:
    a = ctx.airframe
    bitmask = LOG_BITMASK_DEFAULT | (IMU_FAST if ctx.imu_rate_hz > 25 else 0)
    bitmask |= IMU_RAW if ctx.raw_imu else 0
    values: dict[str, float] = {
        "SYSID_THISMAV": a.sysid, "FRAME_CLASS": a.frame.frame_class, "FRAME_TYPE": 1,
        "SCHED_LOOP_RATE": LOOP_HZ, "LOG_BITMASK": bitmask, "LOG_DISARMED": 1,
        "INS_ACCEL_FILTER": a.imu_filter_hz, "INS_GYRO_FILTER": a.imu_filter_hz, "INS_FAST_SAMPLE": 7,
        "INS_HNTCH_ENABLE": 0, "INS_LOG_BAT_CNT": BATCH_COUNT,
        "INS_LOG_BAT_MASK": BATCH_MASK if ctx.batch else 0, "INS_LOG_BAT_OPT": 0, "INS_LOG_BAT_LGIN": 20,
        "INS_LOG_BAT_LGCT": 32, "EK3_IMU_MASK": 2**EKF_CORES - 1,
        "MOT_THST_HOVER": round(a.hover_throttle, 4), "MOT_HOVER_LEARN": 2, "MOT_THST_EXPO": 0.65,
        "MOT_SPIN_ARM": 0.1, "MOT_SPIN_MIN": 0.15, "MOT_SPIN_MAX": 0.95, "MOT_PWM_MIN": 1000,
        "MOT_PWM_MAX": 2000, "BATT_MONITOR": 4, "BATT_CAPACITY": a.model.capacity_mah, "ARMING_CHECK": 1,
        "DISARM_DELAY": 10, "LAND_SPEED": 50, "PILOT_SPEED_UP": 250, "LOIT_SPEED": 1250,
    }
    defaults: dict[str, float] = {
        "SYSID_THISMAV": 1, "FRAME_CLASS": 0, "FRAME_TYPE": 1, "SCHED_LOOP_RATE": 400,
        "LOG_BITMASK": LOG_BITMASK_DEFAULT, "LOG_DISARMED": 0, "INS_ACCEL_FILTER": 20, "INS_GYRO_FILTER": 20,
        "INS_FAST_SAMPLE": 7, "INS_HNTCH_ENABLE": 0, "INS_LOG_BAT_CNT": 1024, "INS_LOG_BAT_MASK": 0,
        "INS_LOG_BAT_OPT": 0, "INS_LOG_BAT_LGIN": 20, "INS_LOG_BAT_LGCT": 32, "EK3_IMU_MASK": 3,
        "MOT_HOVER_LEARN": 2, "MOT_THST_EXPO": 0.65, "MOT_SPIN_ARM": 0.1, "MOT_SPIN_MIN": 0.15,
        "MOT_SPIN_MAX": 0.95, "MOT_PWM_MIN": 0, "MOT_PWM_MAX": 0, "BATT_MONITOR": 0, "BATT_CAPACITY": 3300,
        "ARMING_CHECK": 1, "DISARM_DELAY": 10, "LAND_SPEED": 50, "PILOT_SPEED_UP": 250, "LOIT_SPEED": 1250,
    }
    return values, defaults


def _texts(ctx: LogContext) -> list[tuple[float, str]]:
    """(log time, text) of the status messages a CubeOrange sends in such a flight."""
    a, plan = ctx.airframe, ctx.plan
    boot = [FIRMWARE, "ChibiOS: 66e5de0d", f"{a.board} {a.board_serial}", "Param space used: 1156/5376",
            "RC Protocol: SBUS", "New mission", "New rally", "New fence", f"Frame: {a.frame.label}/X"]
    out = [(0.06 + 1e-5 * k, text) for k, text in enumerate(boot)]
    out += [(0.3, "GPS 1: detected as u-blox at 230400 baud"),
            (0.31, "u-blox 1 HW: 00190000 SW: EXT CORE 1.00 (61b2dd)")]
    ekf = plan.gps_fix_s + 2.5
    yaw_reset = next(t for t, ev in plan.events if ev == EV_EKF_YAW_RESET)
    for c in range(EKF_CORES):
        dt = 0.01 * c
        out += [(ekf + dt, f"EKF3 IMU{c} origin set"), (ekf + 0.2 + dt, f"EKF3 IMU{c} is using GPS"),
                (yaw_reset - 0.05 + dt, f"EKF3 IMU{c} MAG0 in-flight yaw alignment complete")]
    return out


def build_log(ctx: LogContext) -> DataFlashWriter:
    """Every message of the simulated flight, ready to write."""
    w = DataFlashWriter()
    values, defaults = _params(ctx)
    w.add_params(ctx.boot_us, values, defaults)
    for t, text in _texts(ctx):
        w.add_text(int(ctx.us(t)), text)
    w.add_messages(F["VER"], {"TimeUS": ctx.us(np.array([0.06])), "BT": BOARD_TYPE, "BST": BOARD_SUBTYPE,
                              "Maj": 4, "Min": 3, "Pat": 6, "FWT": 255, "GH": GIT_HASH, "FWS": FIRMWARE,
                              "APJ": APJ_ID})
    modes = np.array(ctx.plan.modes)
    mode_t = np.maximum(modes[:, 0], 0.0601)  # the startup MODE follows the boot messages
    w.add_messages(F["MODE"], {"TimeUS": ctx.us(mode_t), "Mode": modes[:, 1].astype(np.int64),
                               "ModeNum": modes[:, 1].astype(np.int64), "Rsn": modes[:, 2].astype(np.int64)})
    arm = np.array([ctx.plan.arm_s, ctx.plan.disarm_s])
    w.add_messages(F["ARM"], {"TimeUS": ctx.us(arm), "ArmState": [1, 0], "ArmChecks": [1, 0], "Forced": 0,
                              "Method": [ARM_METHOD_RUDDER, ARM_METHOD_LANDED]})
    events = np.array(ctx.plan.events)
    w.add_messages(F["EV"], {"TimeUS": ctx.us(events[:, 0], 4), "Id": events[:, 1].astype(np.int64)})
    add_imu(w, ctx)
    add_vibe(w, ctx)
    add_attitude(w, ctx)
    add_control(w, ctx)
    add_ekf(w, ctx)
    add_motors_and_battery(w, ctx)
    add_gps(w, ctx)
    if ctx.batch:
        add_batches(w, ctx, BATCH_MASK)
    if ctx.raw_imu:
        add_raw(w, ctx)
    return w
