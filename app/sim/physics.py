"""Rigid-body flight on a 100 Hz grid: wind and gusts, the position and attitude loops, the motor mixer.

The planned path is flown with the errors a position controller leaves: drag from wind and gusts pushes
the vehicle, and a loop with an integrator (poles at -lambda, thrice) pulls it back, so steady wind costs
tilt, not position. The rotors make whatever thrust that takes (paper eq 2), split by ArduPilot's mixer
around the centre of gravity, and spin at omega_i = sqrt(f_i / K_f) (eq 1). The attitude loop's own
corrections (a few tenths of a degree, up to ~5 Hz) and its output noise, smoothed by the motors' lag,
make the rotor speed wander by 1-2 %, as motor-speed telemetry of real hovers shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.sim.airframe import GRAVITY, Airframe
from app.sim.flight_plan import FlightPlan
from app.sim.noise import colored, fast_length, lowpass_psd, through

F64 = npt.NDArray[np.float64]
GRID_HZ = 100.0  # flight dynamics stay below 10 Hz; rotor lines are evaluated at the exact sample times
IDLE_THRUST = 0.05  # share of full thrust at MOT_SPIN_ARM, armed on the ground
MOT_THST_EXPO, MOT_SPIN_MIN, MOT_SPIN_MAX, MOT_SPIN_ARM = 0.65, 0.15, 0.95, 0.10
RATE_LOOP_NOISE = 0.025  # share of full thrust, the tens of microseconds of RCOU jitter real hovers show
MOTOR_LAG_S = 0.06  # motor and 10" prop spin-up time constant


@dataclass(frozen=True)
class Wind:
    mean_mps: float
    toward_rad: float  # direction the air moves to, from north
    gust_mps: float  # standard deviation of each horizontal gust component
    gust_time_s: float = 2.0


@dataclass
class FlightState:
    """The flown flight on the grid ``t_s`` (seconds since log start). Vectors NED, body FRD."""

    t_s: F64
    pos_ned: F64  # (n, 3) m from home
    vel_ned: F64
    euler_rad: F64  # (n, 3) roll, pitch, yaw
    desired_euler_rad: F64  # without the attitude loop's error
    rates_rad_s: F64  # (n, 3) body rates
    ang_acc_rad_s2: F64  # (n, 3) body angular acceleration
    specific_force: F64  # (n, 3) body m/s^2 at the centre of gravity: what an ideal accelerometer reads
    rotor_thrust_n: F64  # (n, rotors)
    omega_rad_s: F64  # (n, rotors)
    phase_rad: F64  # (n, rotors) angle turned since boot, integral of omega
    pwm: F64  # (n, rotors) motor outputs, microseconds
    throttle: F64  # (n,) collective thrust as a share of full thrust (CTUN.ThO)
    power_w: F64


def ned_to_body(euler: F64, v: F64) -> F64:
    """(n, 3) NED vectors ``v`` in the body frame of ZYX Euler angles ``euler`` (R^T v)."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(euler).T, np.sin(euler).T
    x, y, z = v.T
    return np.stack([
        cp * cy * x + cp * sy * y - sp * z,
        (sr * sp * cy - cr * sy) * x + (sr * sp * sy + cr * cy) * y + sr * cp * z,
        (cr * sp * cy + sr * sy) * x + (cr * sp * sy - sr * cy) * y + cr * cp * z,
    ], axis=1)


def _smooth_gate(t: F64, on_s: float, off_s: float, ramp_s: float) -> F64:
    """1 between ``on_s`` and ``off_s``, 0 outside, with raised-cosine edges of ``ramp_s``."""
    up = np.clip((t - on_s) / ramp_s, 0, 1)
    down = np.clip((off_s - t) / ramp_s, 0, 1)
    gate: F64 = (0.5 - 0.5 * np.cos(np.pi * up)) * (0.5 - 0.5 * np.cos(np.pi * down))
    return gate


def _loop_response(d: F64, lam: float) -> tuple[F64, F64, F64]:
    """Position, velocity and acceleration errors for disturbance accelerations ``d`` (n, k).

    Closed loop of a PID position controller with a triple pole at -lam: x = s / (s + lam)^3 * d. The
    disturbance is zero on the ground, so with zeros appended the circular transform is the linear one.
    """
    n = d.shape[0]
    m = fast_length(n + int(30 * GRID_HZ))  # zeros after the flight: room for the response to die out
    s = 2j * np.pi * np.fft.rfftfreq(m, 1.0 / GRID_HZ)
    base = np.fft.rfft(d, n=m, axis=0) * (s / (s + lam) ** 3)[:, None]
    pos, vel, acc = (np.fft.irfft(base * (s**k)[:, None], n=m, axis=0)[:n] for k in range(3))
    return pos, vel, acc


def _attitude(thrust_dir: F64, yaw: F64) -> tuple[F64, F64]:
    """Roll and pitch that point the body's -z axis along ``thrust_dir`` (n, 3, unit, NED) at ``yaw``."""
    z = -thrust_dir  # body z (down) in NED
    c, s = np.cos(yaw), np.sin(yaw)
    z1, z2, z3 = c * z[:, 0] + s * z[:, 1], -s * z[:, 0] + c * z[:, 1], z[:, 2]
    return np.arctan2(-z2, np.hypot(z1, z3)), np.arctan2(z1, z3)


def _mixer(airframe: Airframe) -> F64:
    """(rotors, 4) least-squares split of [thrust, roll, pitch, yaw torque] into rotor thrusts."""
    pos = airframe.rotor_positions_m
    yaw = np.asarray(airframe.frame.yaw_factors, np.float64) * airframe.model.torque_ratio_m
    effect = np.stack([np.ones(len(yaw)), -pos[:, 1], pos[:, 0], yaw])
    mix: F64 = np.linalg.pinv(effect)
    return mix


def _motor_lag(f: F64) -> npt.NDArray[np.complex128]:
    """Frequency response from motor output to thrust: a first-order lag."""
    return np.asarray(1.0 / (1.0 + 2j * np.pi * f * MOTOR_LAG_S), np.complex128)


def _actuator_pwm(thrust_share: F64) -> F64:
    """Motor output (us) for a share of one motor's full thrust, through ArduPilot's thrust curve."""
    share = np.clip(thrust_share, 0.0, 1.0)
    e = MOT_THST_EXPO
    actuator = (-(1 - e) + np.sqrt((1 - e) ** 2 + 4 * e * share)) / (2 * e)
    out: F64 = 1000.0 + 1000.0 * (MOT_SPIN_MIN + (MOT_SPIN_MAX - MOT_SPIN_MIN) * actuator)
    return out


def fly(airframe: Airframe, plan: FlightPlan, wind: Wind, rng: np.random.Generator) -> FlightState:
    """Fly ``plan`` with ``airframe`` in ``wind``; every random draw comes from ``rng``."""
    n = int(round(plan.duration_s * GRID_HZ)) + 1
    t = np.arange(n) / GRID_HZ
    m, rotors = airframe.mass_kg, airframe.frame.rotors
    pos, vel, acc = plan.kinematics(t)
    air = _smooth_gate(t, plan.takeoff_s, plan.touchdown_s, 0.5)  # 0 on the ground, 1 in the air

    toward = np.array([np.cos(wind.toward_rad), np.sin(wind.toward_rad), 0.0])
    gust_psd = lowpass_psd(wind.gust_mps, 1.0 / (2 * np.pi * wind.gust_time_s))
    air_vel = wind.mean_mps * toward + colored(rng, n, GRID_HZ, gust_psd, 3) * np.array([1.0, 1.0, 0.4])
    drag = airframe.model.drag_n_per_mps * (air_vel - vel) * air[:, None]
    horizontal, vertical = _loop_response(drag[:, :2] / m, 1.5), _loop_response(drag[:, 2:] / m, 3.0)
    pos += np.concatenate([horizontal[0], vertical[0]], axis=1) * air[:, None]  # the ground stops it
    vel += np.concatenate([horizontal[1], vertical[1]], axis=1) * air[:, None]
    acc += np.concatenate([horizontal[2], vertical[2]], axis=1) * air[:, None]

    force = m * (acc - np.array([0.0, 0.0, GRAVITY])) - drag  # what the rotors must push (eq 2)
    thrust_air = np.linalg.norm(force, axis=1)
    yaw = plan.heading_rad + colored(rng, n, GRID_HZ, lowpass_psd(np.radians(1.0), 0.05, order=3))[:, 0]
    roll_air, pitch_air = _attitude(force / thrust_air[:, None], yaw)
    ground = np.radians(rng.normal(0, 1.0, 2))  # the spot it stands on is never level
    desired = np.stack([air * roll_air + (1 - air) * ground[0],
                        air * pitch_air + (1 - air) * ground[1], yaw], axis=1)
    # the attitude loop's error: tenths of a degree, faster in roll and pitch than in (weak) yaw
    level = 1.0 + wind.gust_mps
    tilt_error = colored(rng, n, GRID_HZ, lowpass_psd(np.radians(0.22) * level, 4.0, order=3), 2)
    yaw_error = colored(rng, n, GRID_HZ, lowpass_psd(np.radians(0.25) * level, 0.7, order=3))
    euler = desired + np.concatenate([tilt_error, yaw_error], axis=1) * air[:, None]

    deuler = np.gradient(euler, 1.0 / GRID_HZ, axis=0)
    (cr, cp), (sr, sp) = np.cos(euler[:, :2]).T, np.sin(euler[:, :2]).T
    rates = np.stack([deuler[:, 0] - deuler[:, 2] * sp,
                      deuler[:, 1] * cr + deuler[:, 2] * sr * cp,
                      -deuler[:, 1] * sr + deuler[:, 2] * cr * cp], axis=1)
    ang_acc = np.gradient(rates, 1.0 / GRID_HZ, axis=0)

    t_max = airframe.kf * airframe.model.omega_max_rad_s**2  # one rotor's full thrust
    spool = _smooth_gate(t, plan.spool_s, plan.touchdown_s + 1.0, 1.0)
    idle = (t >= plan.arm_s) & (t < plan.disarm_s)
    thrust_ground = np.where(idle, IDLE_THRUST * rotors * t_max, 0.0)
    thrust_ground += spool * (m * GRAVITY - IDLE_THRUST * rotors * t_max)
    inside = (t >= plan.takeoff_s) & (t < plan.touchdown_s)
    thrust = np.where(inside, thrust_air, thrust_ground)

    on_ground = ned_to_body(euler, np.broadcast_to([0.0, 0.0, -GRAVITY], (n, 3)))
    flying = ned_to_body(euler, drag / m)
    flying[:, 2] -= thrust / m
    specific = air[:, None] * flying + (1 - air[:, None]) * on_ground

    torque = ang_acc * np.asarray(airframe.model.inertia_kgm2) * air[:, None]
    demand = np.column_stack([thrust, torque])
    # The rate loop's output noise (its D term on gyro noise): a few percent on each motor, roll/pitch/yaw
    # only (zero sum). It answers turbulence torques the model leaves out, so it moves no attitude here;
    # the motors' ~60 ms lag smooths it before it reaches the rotor speed.
    output_noise = colored(rng, n, GRID_HZ, lowpass_psd(RATE_LOOP_NOISE, 20.0), rotors)
    output_noise -= output_noise.mean(axis=1, keepdims=True)
    output_noise *= air[:, None]
    lagged = through(output_noise, GRID_HZ, _motor_lag)
    gain = np.asarray(airframe.motor_gain)
    mixed = demand @ _mixer(airframe).T
    rotor_thrust = np.clip(mixed + lagged * t_max * gain, 0.0, None)
    command = mixed / (t_max * gain) + output_noise  # each motor's output as a share of its full thrust
    omega = np.minimum(np.sqrt(rotor_thrust / (airframe.kf * gain)), airframe.model.omega_max_rad_s)
    phase = rng.uniform(0, 2 * np.pi, rotors) + np.concatenate(
        [np.zeros((1, rotors)), np.cumsum((omega[1:] + omega[:-1]) / (2 * GRID_HZ), axis=0)]
    )
    pwm = np.where(idle[:, None], _actuator_pwm(command), 1000.0)
    pwm[idle & ((t < plan.spool_s) | (t >= plan.touchdown_s + 1.0))] = 1000.0 + 1000.0 * MOT_SPIN_ARM
    throttle = np.where(t >= plan.spool_s, thrust / (rotors * t_max), 0.0) * idle
    power = airframe.model.power_w_per_n15 * (rotor_thrust**1.5).sum(axis=1)
    return FlightState(t, pos, vel, euler, desired, rates, ang_acc, specific, rotor_thrust, omega, phase, pwm,
                       throttle, power)
