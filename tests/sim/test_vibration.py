"""The imbalance shows where physics puts it: a line at the damaged rotor's frequency whose size is
m_g r_g omega^2 / m, seen raw by the batch sampler, through the 20 Hz low-pass by the IMU message, and
aliased at low IMU rates; a healthy rotor shows nothing beyond the noise floor."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from app.logs import AccelStream, read_log
from app.sim.airframe import make_airframe
from app.sim.sensors import LowPass2p
from app.sim.vibration import GMM, Damage, vibration_at
from tests.sim.conftest import Flight
from tests.sim.spectra import floor, line, power_spectrum, segments

ROTOR = 2
BASE = {"duration_s": 90.0, "seed": 11, "batch": True, "rotor": ROTOR}
BAND_HZ = 6.0  # the attitude loop makes the rotor speed wander by 1-2 %, so the line is a few hertz wide


def _stream(flight: Flight, source: str, instance: int = 0) -> AccelStream:
    return next(s for s in read_log(flight.path).accel if s.source == source and s.instance == instance)


def _batch_line(flight: Flight) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude of the damaged rotor's line per axis in the ISBD data of the hover, and the noise floor."""
    start, end = flight.summary.hovers_s[0]
    stream = _stream(flight, "ISBD")
    freq, power = power_spectrum(segments(stream, start + 1, end - 1, 1024), stream.rate_hz)
    f_hz = flight.summary.hover_rotor_hz[ROTOR - 1]
    return line(freq, power, f_hz, BAND_HZ), floor(freq, power, f_hz, BAND_HZ)


def test_rotating_force_is_m_r_omega_squared_in_the_rotor_plane() -> None:
    """Eq 3 for an IMU at the centre of gravity: U/m per (rad/s)^2 along e1 and e2, a quarter turn apart,
    and an e3 part only as large as the rotor plane's tilt."""
    base = make_airframe("quad")
    level = replace(base, disk_tilt_rad=(0.0,) * 4)
    for airframe, tilt in ((level, 0.0), (base, base.disk_tilt_rad[ROTOR - 1])):
        healthy = vibration_at(airframe, None, (0.0, 0.0, 0.0)).accel[0, ROTOR - 1]
        damaged = vibration_at(airframe, Damage(ROTOR, 10.0), (0.0, 0.0, 0.0)).accel[0, ROTOR - 1]
        extra = damaged - healthy
        u_over_m = 10.0 * GMM / airframe.mass_kg
        np.testing.assert_allclose(np.abs(extra[:2]), u_over_m * np.cos(0.0), rtol=1e-12)
        assert abs(np.angle(extra[1] / extra[0])) == pytest.approx(np.pi / 2)
        assert abs(extra[2]) == pytest.approx(u_over_m * np.sin(tilt), rel=1e-9, abs=1e-15)


def test_line_grows_linearly_with_imbalance(fly: Callable[..., Flight]) -> None:
    amplitude = {u: _batch_line(fly(**BASE, imbalance_gmm=u))[0] for u in (5.0, 10.0, 20.0)}
    for axis in (0, 1):
        assert amplitude[10.0][axis] / amplitude[5.0][axis] == pytest.approx(2.0, rel=0.1)
        assert amplitude[20.0][axis] / amplitude[10.0][axis] == pytest.approx(2.0, rel=0.1)


def test_line_size_is_what_the_model_predicts(fly: Callable[..., Flight]) -> None:
    flight = fly(**BASE, imbalance_gmm=10.0)
    measured, _ = _batch_line(flight)
    airframe = make_airframe("quad")
    imu = airframe.imus[0]
    rigid_coef = vibration_at(airframe, Damage(ROTOR, 10.0), imu.position_m).accel[0, ROTOR - 1]
    coef = rigid_coef * np.asarray(imu.vibration_gain)
    omega = 2 * np.pi * flight.summary.hover_rotor_hz[ROTOR - 1]
    np.testing.assert_allclose(measured[:2], np.abs(coef[:2]) * omega**2, rtol=0.12)
    # in the rotor plane it is close to m_g r_g omega^2 / m (the rest: rocking seen off the CG, the mount)
    rigid = measured[:2] / np.asarray(imu.vibration_gain[:2])
    np.testing.assert_allclose(rigid, 10.0 * GMM * omega**2 / airframe.mass_kg, rtol=0.25)
    # e3 only through the rotor plane's tilt and the rocking: a small line on top of the z noise
    quiet = _batch_line(fly(**BASE, imbalance_gmm=0.0))[0]
    z_line = np.sqrt(max(measured[2] ** 2 - quiet[2] ** 2, 0.0))
    assert z_line < 0.25 * measured[:2].min()


def test_line_grows_with_rotor_speed_squared(fly: Callable[..., Flight]) -> None:
    slow = fly(**BASE, imbalance_gmm=10.0)
    fast = fly(**BASE, imbalance_gmm=10.0, kf=0.7e-5)  # smaller props: faster rotors at the same weight
    ratio = fast.summary.hover_rotor_hz[ROTOR - 1] / slow.summary.hover_rotor_hz[ROTOR - 1]
    assert ratio == pytest.approx(np.sqrt(1 / 0.7), rel=0.03)
    gain = _batch_line(fast)[0][:2] / _batch_line(slow)[0][:2]
    np.testing.assert_allclose(gain, ratio**2, rtol=0.1)


def test_healthy_rotor_shows_nothing_beyond_the_noise_floor(fly: Callable[..., Flight]) -> None:
    healthy, noise = _batch_line(fly(**BASE, imbalance_gmm=0.0))
    assert (healthy < 1.5 * noise).all()
    damaged, noise = _batch_line(fly(**BASE, imbalance_gmm=5.0))
    assert (damaged[:2] > 3 * noise[:2]).all()


def test_imu_message_sees_the_line_through_the_low_pass(fly: Callable[..., Flight]) -> None:
    flight = fly(**BASE, imbalance_gmm=20.0)
    start, end = flight.summary.hovers_s[0]
    imu = _stream(flight, "IMU")
    freq, power = power_spectrum(segments(imu, start + 1, end - 1, 2048), imu.rate_hz)
    f_hz = flight.summary.hover_rotor_hz[ROTOR - 1]
    raw, _ = _batch_line(flight)
    response = abs(LowPass2p(20.0, _stream(flight, "ISBD").rate_hz)(np.array([f_hz]))[0])
    np.testing.assert_allclose(line(freq, power, f_hz, BAND_HZ)[:2], response * raw[:2], rtol=0.2)


def test_low_imu_rate_aliases_the_line(fly: Callable[..., Flight]) -> None:
    """At 25 Hz the low-passed ~95 Hz line reappears at |f - 25 k|: a few hertz, with its full size."""
    options = {"duration_s": 120.0, "seed": 12, "imu_rate_hz": 25, "rotor": ROTOR}
    healthy, damaged = fly(**options, imbalance_gmm=0.0), fly(**options, imbalance_gmm=30.0)
    f_hz = damaged.summary.hover_rotor_hz[ROTOR - 1]
    alias = abs(f_hz - 25.0 * round(f_hz / 25.0))
    amplitude = []
    for flight in (healthy, damaged):
        start, end = flight.summary.hovers_s[0]
        stream = _stream(flight, "IMU")
        freq, power = power_spectrum(segments(stream, start + 1, end - 1, 256), stream.rate_hz)
        amplitude.append(line(freq, power, alias, band_hz=4.0))
    extra = np.sqrt(np.maximum(amplitude[1] ** 2 - amplitude[0] ** 2, 0.0))  # the same flight but the line
    airframe = make_airframe("quad")
    imu = airframe.imus[0]
    coef = vibration_at(airframe, Damage(ROTOR, 30.0), imu.position_m).accel[0, ROTOR - 1]
    response = abs(LowPass2p(20.0, imu.rate_hz)(np.array([f_hz]))[0])
    expected = np.abs(coef[:2]) * np.asarray(imu.vibration_gain[:2]) * (2 * np.pi * f_hz) ** 2 * response
    np.testing.assert_allclose(extra[:2], expected, rtol=0.3)
