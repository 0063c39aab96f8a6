"""Our reader and pymavlink see the same values in a simulated log."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from app.logs import read_log
from tests.sim.conftest import Flight


def _column(messages: list[Any], *names: str) -> np.ndarray:
    return np.array([[getattr(m, n) for n in names] for m in messages], np.float64)


def test_imu_accel_and_time_of_every_instance_equal(standard: Flight, standard_messages: dict[str, list[Any]]
                                                    ) -> None:
    log = read_log(standard.path)
    imu = [s for s in log.accel if s.source == "IMU"]
    assert [s.instance for s in imu] == [0, 1, 2]
    for stream in imu:
        mine = [m for m in standard_messages["IMU"] if m.I == stream.instance]
        np.testing.assert_array_equal(stream.accel_mps2, _column(mine, "AccX", "AccY", "AccZ"))
        t_us = np.array([m.TimeUS for m in mine], np.int64)
        np.testing.assert_allclose(stream.t_s, (t_us - log.start_us) / 1e6, rtol=0, atol=1e-9)


def test_batch_samples_equal_pymavlink_divided_by_mul(standard: Flight,
                                                      standard_messages: dict[str, list[Any]]) -> None:
    (batch,) = [s for s in read_log(standard.path).accel if s.source == "ISBD"]
    heads = [h for h in standard_messages["ISBH"] if h.type == 0]
    rows: dict[int, list[Any]] = {h.N: [] for h in heads}
    for r in standard_messages["ISBD"]:
        if r.N in rows:
            rows[r.N].append(r)
    expected = np.concatenate([
        np.stack([np.concatenate([getattr(r, axis) for r in rows[h.N]]) for axis in "xyz"], 1) / h.mul
        for h in heads
    ])
    np.testing.assert_array_equal(batch.accel_mps2, expected)
    assert batch.rate_hz == pytest.approx(heads[0].smp_rate, rel=1e-3)


def test_other_series_spot_checked(standard: Flight, standard_messages: dict[str, list[Any]]) -> None:
    log = read_log(standard.path)
    m = standard_messages
    checks = [
        (log.throttle, _column(m["CTUN"], "ThO")[:, 0]),
        (log.altitude_m, _column(m["CTUN"], "Alt")[:, 0]),
        (log.climb_rate_mps, _column(m["CTUN"], "CRt")[:, 0] / 100),
        (log.attitude_deg, _column(m["ATT"], "Roll", "Pitch", "Yaw")),
        (log.velocity_ned_mps, _column([x for x in m["XKF1"] if x.C == 0], "VN", "VE", "VD")),
        (log.ground_speed_mps, _column(m["GPS"], "Spd")[:, 0]),
        (log.motors_pwm, _column(m["RCOU"], *(f"C{k}" for k in range(1, 15)))),
    ]
    for series, expected in checks:
        assert series is not None
        np.testing.assert_allclose(series.values, expected, rtol=1e-6, atol=1e-6, err_msg=series.name)
    vibe = _column([x for x in m["VIBE"] if x.IMU == 1], "VibeX", "VibeY", "VibeZ", "Clip")
    np.testing.assert_allclose(log.vibration[1].values, vibe, rtol=1e-6)
    assert log.identity.board_id == standard.summary.board_id and log.identity.sysid == standard.summary.sysid
    assert log.params == {p.Name: p.Value for p in m["PARM"]}
