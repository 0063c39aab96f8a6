"""The vehicle's own messages at their ArduCopter rates: ATT, CTUN, XKF1 per EKF core, RCOU, BAT (10 Hz)
and GPS (5 Hz), from the simulated flight plus the estimation noise each source has."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from app.sim.dataflash_writer import ARDUCOPTER_4_3 as F
from app.sim.dataflash_writer import DataFlashWriter
from app.sim.log_context import HOME, LogContext
from app.sim.noise import colored, lowpass_psd
from app.sim.physics import GRID_HZ

F64 = npt.NDArray[np.float64]
EKF_CORES = 3  # EK3_IMU_MASK = 7: one core per IMU
METRES_PER_DEG_LAT = 111_320.0


def _slow_noise(ctx: LogContext, n: int, sigma: float, corner_hz: float, channels: int = 1) -> F64:
    """A slowly wandering error (baro drift, GPS position error) on the grid."""
    return colored(ctx.rng, n, GRID_HZ, lowpass_psd(sigma, corner_hz), channels)


def add_attitude(w: DataFlashWriter, ctx: LogContext) -> None:
    t = ctx.ticks(10, start_s=0.0003)
    euler = np.degrees(ctx.grid(ctx.state.euler_rad, t))
    want = np.degrees(ctx.grid(ctx.state.desired_euler_rad, t))
    w.add_messages(F["ATT"], {"TimeUS": ctx.us(t, 120), "DesRoll": want[:, 0], "Roll": euler[:, 0],
                              "DesPitch": want[:, 1], "Pitch": euler[:, 1], "DesYaw": want[:, 2] % 360,
                              "Yaw": euler[:, 2] % 360, "ErrRP": 0.02 + 0.01 * ctx.rng.random(t.size),
                              "ErrYaw": 0.03 + 0.01 * ctx.rng.random(t.size), "AEKF": 3})


def add_control(w: DataFlashWriter, ctx: LogContext) -> None:
    """CTUN: throttle out (0..1), altitudes above home and climb rates (cm/s)."""
    t = ctx.ticks(10, start_s=0.0006)
    n = ctx.state.t_s.size
    alt = -ctx.grid(ctx.state.pos_ned[:, 2], t)
    planned, planned_vel, _ = ctx.plan.kinematics(t)
    baro = alt + ctx.grid(_slow_noise(ctx, n, 0.25, 0.02)[:, 0], t) + ctx.rng.normal(0, 0.06, t.size)
    throttle = ctx.grid(ctx.state.throttle, t)
    hover = ctx.airframe.hover_throttle
    w.add_messages(F["CTUN"], {
        "TimeUS": ctx.us(t, 300), "ThI": np.clip(throttle - 0.003 + ctx.rng.normal(0, 0.002, t.size), 0, 1),
        "ABst": np.where(throttle > 0, 2.5e-4, 0.0), "ThO": throttle, "ThH": hover,
        "DAlt": -planned[:, 2], "Alt": alt + ctx.rng.normal(0, 0.01, t.size), "BAlt": baro,
        "DSAlt": np.nan, "SAlt": 0.0, "TAlt": np.nan,
        "DCRt": np.rint(-100 * planned_vel[:, 2]),
        "CRt": np.rint(-100 * ctx.grid(ctx.state.vel_ned[:, 2], t)),
    })


def add_ekf(w: DataFlashWriter, ctx: LogContext) -> None:
    """XKF1 of each EKF core: attitude, NED velocity and position with each core's small error."""
    t = ctx.ticks(10, start_s=0.0008)
    euler = np.degrees(ctx.grid(ctx.state.euler_rad, t))
    vel, pos = ctx.grid(ctx.state.vel_ned, t), ctx.grid(ctx.state.pos_ned, t)
    for core in range(EKF_CORES):
        dv = ctx.rng.normal(0, 0.02, (t.size, 3))
        dp = ctx.grid(_slow_noise(ctx, ctx.state.t_s.size, 0.05, 0.05, 3), t)
        gyro_bias = ctx.rng.normal(0, 0.02, 3)
        w.add_messages(F["XKF1"], {
            "TimeUS": ctx.us(t, 800 + 12 * core), "C": core,
            "Roll": euler[:, 0] + ctx.rng.normal(0, 0.03, t.size),
            "Pitch": euler[:, 1] + ctx.rng.normal(0, 0.03, t.size), "Yaw": euler[:, 2] % 360,
            "VN": vel[:, 0] + dv[:, 0], "VE": vel[:, 1] + dv[:, 1], "VD": vel[:, 2] + dv[:, 2],
            "dPD": vel[:, 2] + dv[:, 2], "PN": pos[:, 0] + dp[:, 0], "PE": pos[:, 1] + dp[:, 1],
            "PD": pos[:, 2] + dp[:, 2], "GX": gyro_bias[0], "GY": gyro_bias[1], "GZ": gyro_bias[2],
            "OH": 0.0,
        })


def add_motors_and_battery(w: DataFlashWriter, ctx: LogContext) -> None:
    t = ctx.ticks(10, start_s=0.001)
    pwm = ctx.grid(ctx.state.pwm, t)
    rotors = pwm.shape[1]
    channels = {f"C{k + 1}": np.rint(pwm[:, k]) if k < rotors else 0 for k in range(14)}
    w.add_messages(F["RCOU"], {"TimeUS": ctx.us(t, 350), **channels})
    model = ctx.airframe.model
    dt, capacity_ah = 1.0 / GRID_HZ, model.capacity_mah / 1000
    charge = ctx.rng.uniform(0.93, 1.0)  # state of charge when the log starts
    resistance = 0.012 * model.cells
    power = ctx.state.power_w + 4.0  # plus flight controller, GPS and receiver
    # the EMF falls with the charge used, the terminal voltage sags with the current: V = E - I R, I = P / V
    used_ah = np.cumsum(power / (3.8 * model.cells)) * dt / 3600
    emf = model.cells * (3.45 + 0.75 * np.clip(charge - used_ah / capacity_ah, 0, 1))
    volt = (emf + np.sqrt(np.maximum(emf**2 - 4 * power * resistance, 0))) / 2
    current = power / volt
    used_ah = np.cumsum(current) * dt / 3600
    energy_wh = np.cumsum(current * volt) * dt / 3600
    remaining = np.clip(100 * (charge - used_ah / capacity_ah), 0, 100)
    w.add_messages(F["BAT"], {
        "TimeUS": ctx.us(t, 500), "Instance": 0, "Volt": ctx.grid(volt, t), "VoltR": ctx.grid(emf, t),
        "Curr": ctx.grid(current, t), "CurrTot": 1000 * ctx.grid(used_ah, t),
        "EnrgTot": ctx.grid(energy_wh, t),
        "Temp": 0.0, "Res": resistance, "RemPct": np.rint(ctx.grid(remaining, t)),
    })


def add_gps(w: DataFlashWriter, ctx: LogContext) -> None:
    """GPS at 5 Hz, each fix sent ~60 ms after its epoch; no fix (week 0) before ``plan.gps_fix_s``."""
    epochs_s = np.arange(0.2, ctx.plan.duration_s - 0.1, 0.2)
    t = epochs_s + 0.06 + ctx.rng.uniform(0, 0.01, epochs_s.size)
    week, ms = ctx.gps_time(epochs_s)
    fixed = epochs_s >= ctx.plan.gps_fix_s
    n = ctx.state.t_s.size
    pos = ctx.grid(ctx.state.pos_ned + _slow_noise(ctx, n, 0.3, 0.02, 3), epochs_s)
    vel = ctx.grid(ctx.state.vel_ned, epochs_s) + ctx.rng.normal(0, 0.04, (epochs_s.size, 3))
    lat0, lng0, alt0 = HOME
    lat = lat0 + pos[:, 0] / METRES_PER_DEG_LAT
    lng = lng0 + pos[:, 1] / (METRES_PER_DEG_LAT * np.cos(np.radians(lat0)))
    speed = np.hypot(vel[:, 0], vel[:, 1])
    w.add_messages(F["GPS"], {
        "TimeUS": ctx.us(t), "I": 0, "Status": np.where(fixed, 3, 1), "GMS": np.where(fixed, ms, 0),
        "GWk": np.where(fixed, week, 0), "NSats": np.where(fixed, 17, 3),
        "HDop": np.where(fixed, 0.68, 99.99),
        "Lat": np.where(fixed, lat, 0.0), "Lng": np.where(fixed, lng, 0.0),
        "Alt": np.where(fixed, alt0 - pos[:, 2], 0.0), "Spd": np.where(fixed, speed, 0.0),
        "GCrs": np.where(fixed, np.degrees(np.arctan2(vel[:, 1], vel[:, 0])) % 360, 0.0),
        "VZ": np.where(fixed, vel[:, 2], 0.0), "Yaw": 0.0, "U": 1,
    })

