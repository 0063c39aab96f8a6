"""The ULog reader against pyulog on real PX4 logs, and on damaged copies of them."""

from __future__ import annotations

import random
import struct
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
import pyulog

from app.errors import LogFormatError
from app.logs.model import FlightLog
from app.logs.ulog import _identity, _quat_to_euler_deg, _Reader, read_ulog
from app.logs.ulog_file import Topic, ULogFile
from tests.conftest import realdata_path

FILES = ["ulog/13.ulg", "ulog/sample_log_small.ulg"]
ACCEL_FIELDS = {
    "sensor_combined": [f"accelerometer_m_s2[{i}]" for i in range(3)],
    "sensor_accel": ["x", "y", "z"],
}


@pytest.mark.realdata
@pytest.mark.parametrize("name", FILES)
def test_accel_equals_pyulog(name: str) -> None:
    path = realdata_path(name)
    ulog = pyulog.ULog(str(path))
    log = read_ulog(str(path))
    assert log.format == "ulog" and log.start_us == ulog.start_timestamp
    expected = [d for d in ulog.data_list if d.name in ACCEL_FIELDS]
    assert sorted((a.source, a.instance) for a in log.accel) == sorted((d.name, d.multi_id) for d in expected)
    for d in expected:
        stream = next(a for a in log.accel if (a.source, a.instance) == (d.name, d.multi_id))
        values = np.column_stack([d.data[f] for f in ACCEL_FIELDS[d.name]]).astype(np.float64)
        np.testing.assert_array_equal(stream.accel_mps2, values)
        np.testing.assert_array_equal(stream.t_s, (d.data["timestamp"] - ulog.start_timestamp) / 1e6)
    assert log.duration_s == pytest.approx(max(float(a.t_s[-1]) for a in log.accel), abs=0.1)


@pytest.mark.realdata
def test_13_has_clipping_but_no_modes_or_position() -> None:
    log = read_ulog(str(realdata_path("ulog/13.ulg")))
    (accel,) = log.accel
    assert len(accel) == 16644 and accel.rate_hz == pytest.approx(222, abs=2)
    # the clipped samples are real saturated readings (about 7.5 g): all kept
    assert np.abs(accel.accel_mps2).max() > 70
    assert any("accelerometer_clipping" in w for w in log.warnings)
    assert log.modes == [] and log.armed is None
    assert log.altitude_m is None and log.velocity_ned_mps is None and log.attitude_deg is None
    assert any("no vehicle_status: flight modes unknown" in w for w in log.warnings)
    assert any("no vehicle_local_position: no altitude or velocity" in w for w in log.warnings)
    assert log.throttle is not None and len(log.throttle) == 21300
    assert log.identity.autopilot == "px4" and log.identity.firmware == "PX4 v1.13.0 (6823cbc4)"
    assert log.identity.board_type == "PX4_FMU_V3"
    assert log.identity.board_id == "000100000000353033353335510f00480040"
    assert log.identity.sysid == 1 and log.identity.vehicle_type == "copter"
    assert log.duration_s == pytest.approx(74.99, abs=0.01)


@pytest.mark.realdata
def test_sample_log_small_has_modes_and_telemetry() -> None:
    path = realdata_path("ulog/sample_log_small.ulg")
    ulog = pyulog.ULog(str(path))
    log = read_ulog(str(path))
    status = ulog.get_dataset("vehicle_status").data
    assert [m.name for m in log.modes] == ["MANUAL"] and log.modes[0].number == 0
    assert log.modes[-1].end_s == log.duration_s
    armed_until = (status["timestamp"][status["arming_state"] != 2][0] - ulog.start_timestamp) / 1e6
    assert log.armed is not None and [round(i.end_s, 6) for i in log.armed] == [round(armed_until, 6)]

    lpos = ulog.get_dataset("vehicle_local_position").data
    assert log.altitude_m is not None and log.climb_rate_mps is not None
    np.testing.assert_array_equal(log.altitude_m.values, -lpos["z"][lpos["z_valid"] != 0].astype(np.float64))
    np.testing.assert_array_equal(log.climb_rate_mps.values, -lpos["vz"].astype(np.float64))
    # no horizontal velocity estimate in this log: reported missing, not invented
    assert log.velocity_ned_mps is None and any("v_xy" in w or "not valid" in w for w in log.warnings)

    att = ulog.get_dataset("vehicle_attitude").data
    assert log.attitude_deg is not None and log.attitude_deg.values.shape == (att["timestamp"].size, 3)
    out = ulog.get_dataset("actuator_outputs", 0).data
    assert log.motors_pwm is not None and log.motors_pwm.values.shape == (out["timestamp"].size, 8)
    np.testing.assert_array_equal(log.motors_pwm.values[:, 0], out["output[0]"])
    controls = ulog.get_dataset("actuator_controls_0").data
    assert log.throttle is not None
    np.testing.assert_array_equal(log.throttle.values, controls["control[3]"].astype(np.float64))

    assert log.params == {k: float(v) for k, v in ulog.initial_parameters.items()}
    assert log.identity.board_type == "CUBEPILOT_CUBEORANGE" and log.identity.vehicle_type == "vtol"
    gps = ulog.get_dataset("vehicle_gps_position").data
    first_utc = datetime.fromtimestamp(gps["time_utc_usec"][0] / 1e6, UTC)
    assert log.utc_start is not None
    gps_at_s = (gps["timestamp"][0] - ulog.start_timestamp) / 1e6
    assert abs((first_utc - log.utc_start).total_seconds() - gps_at_s) < 1e-3


def test_quaternion_to_euler() -> None:
    half = np.radians([30.0, -20.0, 200.0]) / 2
    roll = [np.cos(half[0]), np.sin(half[0]), 0.0, 0.0]
    pitch = [np.cos(half[1]), 0.0, np.sin(half[1]), 0.0]
    yaw = [np.cos(half[2]), 0.0, 0.0, np.sin(half[2])]
    got = _quat_to_euler_deg(np.array([[1.0, 0, 0, 0], roll, pitch, yaw]))
    np.testing.assert_allclose(got, [[0, 0, 0], [30, 0, 0], [0, -20, 0], [0, 0, 200]], atol=1e-9)


def _data_messages(raw: bytes, msg_id: int) -> list[int]:
    """Payload offsets of the ULog data messages of one subscription, walking the message chain."""
    pos, found = 16, []
    while pos + 3 <= len(raw):
        size, kind = struct.unpack_from("<HB", raw, pos)
        if kind == ord("D") and struct.unpack_from("<H", raw, pos + 3)[0] == msg_id:
            found.append(pos + 5)
        pos += 3 + size
    return found


@pytest.mark.realdata
def test_backward_time_and_impossible_accel_are_dropped(tmp_path: Path) -> None:
    path = realdata_path("ulog/sample_log_small.ulg")
    ulog = pyulog.ULog(str(path))
    combined = ulog.get_dataset("sensor_combined")
    raw = bytearray(path.read_bytes())
    offsets = _data_messages(bytes(raw), combined.msg_id)
    assert len(offsets) == combined.data["timestamp"].size
    raw[offsets[100] : offsets[100] + 8] = raw[offsets[90] : offsets[90] + 8]  # timestamp goes back
    x = struct.pack("<f", combined.data["accelerometer_m_s2[0]"][200])
    at = raw.index(x, offsets[200], offsets[201])
    raw[at : at + 4] = struct.pack("<f", 40 * 9.81)
    bad = tmp_path / "bad.ulg"
    bad.write_bytes(bytes(raw))
    log = read_ulog(str(bad))
    stream = next(a for a in log.accel if a.source == "sensor_combined")
    assert len(stream) == combined.data["timestamp"].size - 2
    assert np.all(np.diff(stream.t_s) > 0) and np.abs(stream.accel_mps2).max() < 32 * 9.81
    assert any("time did not increase" in w for w in log.warnings)
    assert any("beyond" in w for w in log.warnings)


def _read_quietly(path: Path, capfd: pytest.CaptureFixture[str]) -> FlightLog | None:
    started = time.monotonic()
    try:
        log: FlightLog | None = read_ulog(str(path))
    except LogFormatError as err:
        assert str(err) and "\n" not in str(err)
        log = None
    assert time.monotonic() - started < 10
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    return log


@pytest.mark.realdata
@pytest.mark.parametrize("seed", range(12))
def test_damaged_copies_give_a_log_or_a_format_error(
    seed: int, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    rng = random.Random(seed)
    raw = realdata_path(FILES[seed % 2]).read_bytes()
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(raw[: rng.randrange(len(raw))])
    _read_quietly(cut, capfd)
    flipped = bytearray(raw)
    for _ in range(rng.choice([1, 10, 100, 1000])):
        flipped[rng.randrange(len(flipped))] ^= 1 << rng.randrange(8)
    flips = tmp_path / "flips.ulg"
    flips.write_bytes(bytes(flipped))
    _read_quietly(flips, capfd)


@pytest.mark.realdata
@pytest.mark.parametrize("pad", [b"\x00", b"\xff"])
def test_padding_appended_reads_the_same_and_fast(
    pad: bytes, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    path = realdata_path("ulog/13.ulg")
    padded = tmp_path / "padded.ulg"
    padded.write_bytes(path.read_bytes() + pad * (16 << 20))
    started = time.monotonic()
    log = _read_quietly(padded, capfd)
    assert time.monotonic() - started < 3
    assert log is not None
    clean = read_ulog(str(path))
    np.testing.assert_array_equal(log.accel[0].accel_mps2, clean.accel[0].accel_mps2)


@pytest.mark.parametrize(
    "content",
    [b"", b"ULog\x01\x12\x35", b"not a log at all\n" * 100,
     bytes(random.Random(7).getrandbits(8) for _ in range(100_000)),
     b"ULog\x01\x12\x35\x01" + bytes(random.Random(8).getrandbits(8) for _ in range(100_000))],
)
def test_non_logs_are_format_errors(
    content: bytes, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """The last case made pyulog 1.3 loop forever in its definitions section."""
    path = tmp_path / "x.ulg"
    path.write_bytes(content)
    assert _read_quietly(path, capfd) is None


def test_a_topic_of_only_bad_samples_is_absent_not_empty() -> None:
    """Regression: a sensor_accel whose every sample was dropped became an AccelStream of 0 samples, whose
    mean in ``inspect --json`` was NaN (not JSON)."""
    n = 50
    bad = {"timestamp": np.arange(n, dtype=np.uint64) * 1000, "x": np.full(n, np.nan, np.float32),
           "y": np.zeros(n, np.float32), "z": np.zeros(n, np.float32)}
    good = {**bad, "x": np.zeros(n, np.float32)}
    ulog = ULogFile(start_us=0, topics=[Topic("sensor_accel", 0, bad), Topic("sensor_accel", 1, good)])
    reader = _Reader(ulog)
    assert [(a.source, a.instance, len(a)) for a in reader.accel()] == [("sensor_accel", 1, n)]
    assert reader.warnings == ["sensor_accel[0]: dropped 50 samples not finite or beyond 314"]


def test_board_id_is_the_uuid_never_the_hardware_revision() -> None:
    """Regression: without sys_uuid, ver_hw_subtype ("V2", shared by every FMUv2) became the board id."""
    info = {"ver_hw": "PX4_FMU_V3", "ver_hw_subtype": "V2"}
    assert _identity(info, {}).board_id is None
    assert _identity({**info, "sys_uuid": " 0001abcd "}, {"MAV_SYS_ID": 3.0}).board_id == "0001abcd"
