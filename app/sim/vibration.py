"""Rotor vibration at an IMU: the unbalanced propeller (paper eqs 3-5) and the blade-pass ripple.

A static imbalance U = m_g * r_g (``--imbalance`` in g*mm, the unit propeller balancers use; 1 g*mm is
1e-6 kg*m) turning at omega pulls its hub with U * omega^2, in the rotor plane, at the rotor's own
frequency. The rotor plane is tilted a little (motor mount tolerance, arm dihedral under load), so the
rotating force also has an e3 component U * omega^2 * sin(tilt) * cos(angle - azimuth): eq 3's e3 term,
but oscillating at the rotor frequency rather than constant. The force acts at the hub, off the centre of
gravity, so it also rocks and yaws the rigid body; an IMU off the centre of gravity feels that as extra
acceleration, and every gyro as a rate at the same frequency. Each 2-blade prop adds a thrust ripple at
twice the rotor frequency as its blades pass over the arm.

Everything is linear in the force, so each rotor and harmonic h is one complex 3-vector c per IMU: the
signal is Re(c * omega^2 * exp(i h phi)), phi the rotor's angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.sim.airframe import Airframe

C128 = npt.NDArray[np.complex128]
GMM = 1e-6  # kg*m per g*mm


@dataclass(frozen=True)
class Damage:
    """A chipped or bent propeller: extra static imbalance on one rotor (ArduPilot motor number)."""

    rotor: int
    imbalance_gmm: float
    angle_rad: float = 0.0  # where the missing mass sits on the hub


@dataclass(frozen=True)
class Vibration:
    """Complex amplitudes per harmonic (0: 1/rev, 1: 2/rev) and rotor, at one IMU."""

    accel: C128  # (2, rotors, 3) m/s^2 per (rad/s)^2 of rotor speed squared
    gyro: C128  # (2, rotors, 3) rad/s per rad/s of rotor speed


def imbalance_kgm(airframe: Airframe, damage: Damage | None) -> C128:
    """Each rotor's total static imbalance as U * exp(i angle), kg*m: residual plus damage."""
    props = airframe.props
    phase = np.exp(1j * np.asarray(props.angle_rad))
    total: C128 = np.asarray(props.imbalance_gmm, np.complex128) * phase * GMM
    if damage is not None and damage.imbalance_gmm:
        total[damage.rotor - 1] += damage.imbalance_gmm * GMM * np.exp(1j * damage.angle_rad)
    return total


def vibration_at(airframe: Airframe, damage: Damage | None, imu_position_m: tuple[float, float, float]
                 ) -> Vibration:
    """The rotor vibration an IMU at ``imu_position_m`` (body, from the centre of gravity) feels."""
    spin = -np.asarray(airframe.frame.yaw_factors, np.float64)  # +1: clockwise seen from above
    tilt = np.asarray(airframe.disk_tilt_rad)
    azimuth = np.asarray(airframe.disk_tilt_azimuth_rad)
    a, b = np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth)
    # In-plane unit vectors of the tilted rotor disk are (1, 0, a) and (0, 1, b); the mass at body angle
    # spin * phi gives cos and sin along them, i.e. Re(e^{i phi} * (1, -i spin, a - i spin b)).
    in_plane = np.stack([np.ones_like(a), -1j * spin, a - 1j * spin * b], axis=1)
    force_1 = imbalance_kgm(airframe, damage)[:, None] * in_plane
    kf = airframe.kf * np.asarray(airframe.motor_gain)
    ripple = -airframe.blade_pass_ripple * kf * np.exp(2j * np.asarray(airframe.props.angle_rad))
    force_2 = np.zeros_like(force_1)
    force_2[:, 2] = ripple  # along the thrust, which points up (-z)
    hub = airframe.rotor_positions_m
    r = np.asarray(imu_position_m)
    inertia = np.asarray(airframe.model.inertia_kgm2)
    accel, gyro = np.empty((2, *force_1.shape), np.complex128), np.empty((2, *force_1.shape), np.complex128)
    for h, force in enumerate((force_1, force_2)):
        angular = np.cross(hub, force) / inertia  # free rigid body: the attitude loop is far slower
        accel[h] = force / airframe.mass_kg + np.cross(angular, r)
        gyro[h] = angular / (1j * (h + 1))  # integral of Re(alpha w^2 e^{i(h+1)phi}) over time
    return Vibration(accel, gyro)
