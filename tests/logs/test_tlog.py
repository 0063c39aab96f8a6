"""The tlog reader against pymavlink on real telemetry logs, on damaged copies of them, and on built ones."""

from __future__ import annotations

import random
import re
import struct
import time
from collections import defaultdict
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as dialect

from app.errors import LogFormatError
from app.logs.mavlink_frames import scan_frames
from app.logs.model import FlightLog
from app.logs.tlog import read_tlog
from tests.conftest import realdata_path

MG = 9.80665 / 1000.0
FILES = ["tlog/mission1_2018-09-17_16-44-06.tlog", "tlog/vtol.tlog"]
# From the files' STATUSTEXT and HEARTBEAT. The mission log's boot clock restarts once, at about 225 s,
# after the autopilot said "Compass calibrated requires reboot".
EXPECTED: dict[str, dict[str, Any]] = {
    "tlog/mission1_2018-09-17_16-44-06.tlog": {
        "firmware": "APM:Copter V3.5.7 (b11c6af3)", "board_type": "PX4v3",
        "board_id": "002F002C3337510D37353832", "frame": "QUAD", "vehicle_type": "copter", "reboots": 1,
    },
    "tlog/vtol.tlog": {
        "firmware": "ArduPlane V3.10.0-dev (f2b4e06a)", "board_type": None, "board_id": None, "frame": None,
        "vehicle_type": "plane", "reboots": 0,
    },
}


@dataclass
class Reference:
    """What pymavlink reads: every frame's (msgid, sysid, compid) and the autopilot's messages."""

    frames: list[tuple[int, int, int]]
    msgs: dict[str, list[Any]]


def _pymavlink(path: Path) -> Reference:
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    every: list[Any] = []
    while (m := conn.recv_match(blocking=False)) is not None:
        if m.get_type() != "BAD_DATA":
            every.append(m)
    conn.close()
    beats = [m for m in every if m.get_type() == "HEARTBEAT" and m.autopilot != 8 and m.type != 6]
    source = (beats[0].get_srcSystem(), beats[0].get_srcComponent())
    msgs: dict[str, list[Any]] = defaultdict(list)
    for m in every:
        if (m.get_srcSystem(), m.get_srcComponent()) == source:
            msgs[m.get_type()].append(m)
    return Reference([(m.get_msgId(), m.get_srcSystem(), m.get_srcComponent()) for m in every], msgs)


@pytest.fixture(scope="module", params=FILES)
def real(request: pytest.FixtureRequest) -> tuple[str, Path, Reference, FlightLog]:
    path = realdata_path(request.param)
    return request.param, path, _pymavlink(path), read_tlog(str(path))


def _dropped(log: FlightLog, label: str) -> int:
    """Samples of one stream the reader dropped as out of time order, as its warnings report them."""
    hits = [re.match(rf"{re.escape(label)}: dropped (\d+) samples whose time", w) for w in log.warnings]
    return sum(int(m.group(1)) for m in hits if m)


def _in_order(t: np.ndarray) -> np.ndarray:
    """Samples later than every sample before them in their boot (a sample delivered late is dropped)."""
    back = np.diff(t, prepend=t[0])
    t = t + np.cumsum(np.where(back < -5_000_000, 1 - back, 0))  # a reboot continues the clock
    keep = np.ones(t.size, bool)
    keep[1:] = t[1:] > np.maximum.accumulate(t)[:-1]
    return keep


def _boot_us(m: Any) -> int:
    return int(m.time_boot_ms) * 1000 if hasattr(m, "time_boot_ms") else int(m.time_usec)


@pytest.mark.realdata
def test_frames_are_the_ones_pymavlink_reads(real: tuple[str, Path, Reference, FlightLog]) -> None:
    _, path, ref, _ = real
    frames = scan_frames(path.read_bytes())
    ours = list(zip(frames.msgid.tolist(), frames.sysid.tolist(), frames.compid.tolist(), strict=True))
    assert ours == ref.frames  # same frames in the same order, including a signed MAVLink 2 STATUSTEXT
    assert (frames.skipped_bytes, frames.bad_crc, frames.unknown_id) == (0, 0, 0)


@pytest.mark.realdata
@pytest.mark.parametrize("source,instance", [("RAW_IMU", 0), ("SCALED_IMU2", 1), ("SCALED_IMU3", 2)])
def test_accel_matches_pymavlink(
    real: tuple[str, Path, Reference, FlightLog], source: str, instance: int
) -> None:
    name, _, ref, log = real
    expected = ref.msgs.get(source, [])
    streams = [a for a in log.accel if (a.source, a.instance) == (source, instance)]
    if not expected:
        assert not streams
        return
    (stream,) = streams
    t = np.array([_boot_us(m) for m in expected])
    xyz = np.array([[m.xacc, m.yacc, m.zacc] for m in expected], float) * MG
    keep = _in_order(t)
    # vtol.tlog logs the messages of boot time 610.5-610.8 s after those of 612 s: only those are dropped
    assert len(stream) == keep.sum() == len(expected) - _dropped(log, f"{source}[{instance}]")
    # accelerations are stored as float32: equal to pymavlink's mG * g / 1000 at that precision
    np.testing.assert_array_equal(stream.accel_mps2, xyz[keep].astype(np.float32))
    ours_dt = np.round(np.diff(stream.t_s) * 1e6)
    # sample spacing is the autopilot's own; only the reboot gap is placed by the tlog clock
    assert np.count_nonzero(ours_dt != np.diff(t[keep])) == EXPECTED[name]["reboots"]
    assert np.all(ours_dt > 0)
    if not EXPECTED[name]["reboots"]:
        np.testing.assert_array_equal(np.round(stream.t_s * 1e6) + log.start_us, t[keep])


def _check_series(log: FlightLog, label: str, ours: Any, theirs: np.ndarray, boot: np.ndarray | None) -> None:
    """Ours is theirs without exactly the samples the reader reported dropping, in the same order."""
    assert ours is not None, label
    n_dropped = _dropped(log, label)
    assert len(ours) == len(theirs) - n_dropped, label
    if boot is not None:
        keep = _in_order(boot)
        assert keep.sum() == len(ours), label
        np.testing.assert_array_equal(ours.values, theirs[keep], err_msg=label)
        return
    rows, j = [tuple(np.atleast_1d(v)) for v in ours.values], 0
    for row in (tuple(np.atleast_1d(v)) for v in theirs):
        if j < len(rows) and row == rows[j]:
            j += 1
    assert j == len(rows), f"{label}: not an ordered subsequence of pymavlink's values"


@pytest.mark.realdata
def test_telemetry_matches_pymavlink(real: tuple[str, Path, Reference, FlightLog]) -> None:
    _, _, ref, log = real
    hud, pos, att = ref.msgs["VFR_HUD"], ref.msgs["GLOBAL_POSITION_INT"], ref.msgs["ATTITUDE"]
    servo = [m for m in ref.msgs["SERVO_OUTPUT_RAW"] if m.port == 0]
    vibe = ref.msgs["VIBRATION"]
    pos_t = np.array([_boot_us(m) for m in pos])
    _check_series(log, "VFR_HUD.throttle", log.throttle, np.array([m.throttle / 100.0 for m in hud]), None)
    _check_series(log, "VFR_HUD.climb", log.climb_rate_mps, np.array([m.climb for m in hud]), None)
    _check_series(log, "VFR_HUD.groundspeed", log.ground_speed_mps, np.array([m.groundspeed for m in hud]),
                  None)
    # altitude above home, not VFR_HUD.alt (above sea level on ArduPlane: 587 m on the ground here)
    _check_series(log, "GLOBAL_POSITION_INT.relative_alt", log.altitude_m,
                  np.array([m.relative_alt / 1000.0 for m in pos]), pos_t)
    _check_series(log, "GLOBAL_POSITION_INT.v", log.velocity_ned_mps,
                  np.array([[m.vx, m.vy, m.vz] for m in pos]) / 100.0, pos_t)
    _check_series(log, "ATTITUDE", log.attitude_deg, np.degrees([[m.roll, m.pitch, m.yaw] for m in att]),
                  np.array([_boot_us(m) for m in att]))
    _check_series(log, "SERVO_OUTPUT_RAW", log.motors_pwm,
                  np.array([[getattr(m, f"servo{i}_raw") for i in range(1, 9)] for m in servo], float), None)
    fields = ("vibration_x", "vibration_y", "vibration_z", "clipping_0", "clipping_1", "clipping_2")
    (vibration,) = log.vibration
    _check_series(log, "VIBRATION", vibration,
                  np.array([[getattr(m, f) for f in fields] for m in vibe], float),
                  np.array([_boot_us(m) for m in vibe]))
    assert log.params == {m.param_id: m.param_value for m in ref.msgs["PARAM_VALUE"]}


@pytest.mark.realdata
def test_modes_and_identity(real: tuple[str, Path, Reference, FlightLog]) -> None:
    name, _, ref, log = real
    beats = ref.msgs["HEARTBEAT"]
    numbers = [m.custom_mode for i, m in enumerate(beats)
               if i == 0 or m.custom_mode != beats[i - 1].custom_mode]
    names = mavutil.mode_mapping_bynumber(beats[0].type)
    assert [(m.number, m.name) for m in log.modes] == [(n, names[n]) for n in numbers]
    assert log.modes[-1].end_s == log.duration_s
    assert all(a.end_s == b.start_s for a, b in zip(log.modes, log.modes[1:], strict=False))
    armed = [bool(m.base_mode & 128) for m in beats]
    arming = sum(now and not before for now, before in zip(armed, [False, *armed[:-1]], strict=True))
    assert log.armed is not None and len(log.armed) == arming
    want = EXPECTED[name]
    ident = log.identity
    assert (ident.autopilot, ident.sysid) == ("ardupilot", 1)
    assert (ident.firmware, ident.board_type, ident.board_id, ident.frame, ident.vehicle_type) == (
        want["firmware"], want["board_type"], want["board_id"], want["frame"], want["vehicle_type"])
    assert any("rebooted" in w for w in log.warnings) == bool(want["reboots"])
    assert log.utc_start is not None and 0 < log.duration_s < 3600


@pytest.mark.realdata
def test_mission_log_utc_start_matches_its_name() -> None:
    log = read_tlog(str(realdata_path(FILES[0])))  # Mission Planner names files by local time, UTC-7
    assert log.utc_start is not None
    assert abs(log.utc_start - datetime(2018, 9, 17, 23, 44, 6, tzinfo=UTC)).total_seconds() < 2


# --- damaged copies ------------------------------------------------------------------------------------


def _read_or_reject(path: Path) -> FlightLog | None:
    try:
        return read_tlog(str(path))
    except LogFormatError as err:
        assert str(err) and "\n" not in str(err)
        return None


def _rows(log: FlightLog, source: str) -> set[tuple[float, ...]]:
    stream = next((a for a in log.accel if a.source == source), None)
    if stream is None:
        return set()
    t = np.round(stream.t_s * 1e6) + log.start_us
    return {(ti, *xyz) for ti, xyz in zip(t.tolist(), stream.accel_mps2.tolist(), strict=True)}


@pytest.fixture(scope="module")
def vtol() -> tuple[bytes, FlightLog]:
    path = realdata_path(FILES[1])
    return path.read_bytes(), read_tlog(str(path))


@pytest.mark.realdata
def test_truncation_keeps_a_prefix(vtol: tuple[bytes, FlightLog], tmp_path: Path) -> None:
    data, full = vtol
    full_rows = _rows(full, "RAW_IMU")
    for offset in [*random.Random(1).sample(range(len(data)), 12), len(data) - 3, 30]:
        path = tmp_path / f"cut_{offset}.tlog"
        path.write_bytes(data[:offset])
        log = _read_or_reject(path)
        if log is None:
            assert offset < 5000  # too short to hold a vehicle's telemetry
            continue
        assert _rows(log, "RAW_IMU") <= full_rows
        if offset == len(data) - 3:
            assert any("skipped" in w for w in log.warnings)
            assert len(_rows(log, "RAW_IMU")) == len(full_rows)


@pytest.mark.realdata
def test_bit_flips_never_let_a_damaged_value_through(vtol: tuple[bytes, FlightLog], tmp_path: Path) -> None:
    data, full = vtol
    rng = random.Random(2)
    for n_flips in (1, 10, 200):
        damaged = bytearray(data)
        for _ in range(n_flips):
            damaged[rng.randrange(len(damaged))] ^= 1 << rng.randrange(8)
        path = tmp_path / f"flip_{n_flips}.tlog"
        path.write_bytes(bytes(damaged))
        log = read_tlog(str(path))
        rows = _rows(log, "RAW_IMU")
        assert rows <= _rows(full, "RAW_IMU")  # the CRC rejects every changed sample
        assert len(rows) >= len(_rows(full, "RAW_IMU")) - n_flips  # a flip costs at most its own frame
        assert rows == _rows(full, "RAW_IMU") or any("skipped" in w for w in log.warnings)


@pytest.mark.realdata
def test_inserted_garbage_costs_only_the_records_it_lands_in(
    vtol: tuple[bytes, FlightLog], tmp_path: Path
) -> None:
    data, full = vtol
    rng = random.Random(3)
    damaged = bytearray(data)
    for _ in range(20):
        at = rng.randrange(len(damaged))
        damaged[at:at] = rng.randbytes(rng.randrange(1, 300))
    path = tmp_path / "garbage.tlog"
    path.write_bytes(bytes(damaged))
    log = read_tlog(str(path))
    rows, full_rows = _rows(log, "RAW_IMU"), _rows(full, "RAW_IMU")
    assert rows <= full_rows and len(rows) >= len(full_rows) - 20
    assert any("skipped" in w for w in log.warnings)


@pytest.mark.realdata
def test_appended_zeros_change_nothing_but_a_warning(vtol: tuple[bytes, FlightLog], tmp_path: Path) -> None:
    data, full = vtol
    path = tmp_path / "zeros.tlog"
    path.write_bytes(data + bytes(16 << 20))
    log = read_tlog(str(path))
    assert _rows(log, "RAW_IMU") == _rows(full, "RAW_IMU") and log.duration_s == full.duration_s
    assert log.warnings == [f"skipped {16 << 20} bytes that are not valid tlog records (0 frames with a bad "
                            "CRC, 0 of an unknown message id)", *full.warnings]


@pytest.mark.parametrize(
    "blob", [bytes(16 << 20), random.Random(4).randbytes(16 << 20)], ids=["zeros", "random"]
)
def test_16_mib_of_noise_is_rejected_fast(blob: bytes, tmp_path: Path) -> None:
    path = tmp_path / "noise.tlog"
    path.write_bytes(blob)
    begin = time.perf_counter()
    with pytest.raises(LogFormatError, match="no valid MAVLink frames found"):
        read_tlog(str(path))
    assert time.perf_counter() - begin < 3.0  # a guard against a runaway scan, not a speed target


def test_crafted_frame_candidates_are_rejected_before_costing_seconds(tmp_path: Path) -> None:
    # every 10 bytes a plausible timestamp and a 255-byte frame header: 1.7 million overlapping candidates
    path = tmp_path / "crafted.tlog"
    path.write_bytes((bytes(7) + b"\x01\xfe\xff") * ((16 << 20) // 10))
    begin = time.perf_counter()
    with pytest.raises(LogFormatError, match="too many overlapping MAVLink frame candidates"):
        read_tlog(str(path))
    assert time.perf_counter() - begin < 3.0  # a guard against a runaway scan, not a speed target


@pytest.mark.parametrize(
    "blob", [b"", b"\x89PNG\r\n\x1a\n" + bytes(100), b"\xfe" * 5000], ids=["empty", "png", "fe"]
)
def test_non_tlogs_are_rejected(blob: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "x.tlog"
    path.write_bytes(blob)
    with pytest.raises(LogFormatError, match="no valid MAVLink frames found"):
        read_tlog(str(path))
    assert capsys.readouterr() == ("", "")


def test_missing_file_is_a_format_error(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="cannot read"):
        read_tlog(str(tmp_path / "absent.tlog"))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(blob=st.binary(max_size=4000),
       edits=st.lists(st.tuples(st.integers(0, 3999), st.binary(min_size=1, max_size=16))))
def test_any_bytes_give_a_flight_log_or_a_format_error(blob: bytes, edits: list[tuple[int, bytes]],
                                                       tmp_path: Path) -> None:
    # Random bytes rarely look like a tlog, so also splice them into a valid built log.
    base = bytearray(_built_log())
    for at, chunk in edits:
        base[at % len(base): at % len(base) + len(chunk)] = chunk
    for i, data in enumerate((blob, bytes(base), bytes(base) + blob)):
        path = tmp_path / f"any_{i}.tlog"
        path.write_bytes(data)
        log = _read_or_reject(path)
        assert log is None or (log.format == "tlog" and log.duration_s >= 0)


# --- built logs: what the real files do not exercise ---------------------------------------------------

T0 = 1_700_000_000_000_000


def _pack(mav: Any, msg: Any, t_us: int, mavlink1: bool = False) -> bytes:
    frame: bytes = msg.pack(mav, force_mavlink1=mavlink1)
    return struct.pack(">Q", t_us) + frame


@cache
def _built_log() -> bytes:
    """A MAVLink 2 copter log: truncated payloads, a signed GCS frame, a frame of an unknown message."""
    fc, gcs = dialect.MAVLink(None, 1, 1), dialect.MAVLink(None, 255, 190)
    gcs.signing.secret_key, gcs.signing.sign_outgoing, gcs.signing.timestamp = bytes(32), True, 1
    out = [_pack(gcs, dialect.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), T0)]
    for k in range(50):
        t, boot_ms = T0 + 20_000 * k + 5_000, 10_000 + 20 * k
        mode, armed = (5, 128) if k >= 25 else (0, 0)
        out += [
            _pack(fc, dialect.MAVLink_heartbeat_message(2, 3, 81 | armed, mode, 4, 3), t),
            _pack(fc, dialect.MAVLink_highres_imu_message(boot_ms * 1000, 0.5, 0.0, -9.8, *[0.0] * 10, 0), t),
            _pack(fc, dialect.MAVLink_scaled_imu_message(boot_ms, 0, 0, 32767 if k == 7 else -1000, 0, 0, 0,
                                                         0, 0, 0), t),
            _pack(fc, dialect.MAVLink_vfr_hud_message(0.0, 1.0, 90, 55, 12.0, 0.5), t),
            struct.pack(">Q", t) + bytes([0xFD, 2, 0, 0, k, 1, 1, 0x39, 0x30, 0, 7, 7, 0xAB, 0xCD]),
        ]
    out.append(_pack(fc, dialect.MAVLink_statustext_message(6, b"ArduCopter V4.5.1 (abc)"), T0 + 2_000_000))
    return b"".join(out)


def test_built_mavlink2_log(tmp_path: Path) -> None:
    path = tmp_path / "built.tlog"
    path.write_bytes(_built_log())
    log = read_tlog(str(path))
    assert sorted((a.source, a.instance, len(a)) for a in log.accel) == [("HIGHRES_IMU", 0, 50),
                                                                         ("SCALED_IMU", 0, 49)]
    highres = next(a for a in log.accel if a.source == "HIGHRES_IMU")
    np.testing.assert_allclose(highres.accel_mps2[0], [0.5, 0.0, -9.8], rtol=1e-6)
    assert highres.rate_hz == pytest.approx(50)
    # 32767 mG is beyond 32 g: that sample is dropped, with a warning
    scaled = next(a for a in log.accel if a.source == "SCALED_IMU")
    assert scaled.accel_mps2[0].tolist() == [0.0, 0.0, np.float32(-1000 * MG)]
    assert [(m.name, m.start_s) for m in log.modes] == [("STABILIZE", 0.0), ("LOITER", 0.5)]
    assert log.armed is not None and [(a.start_s, a.end_s) for a in log.armed] == [(0.5, log.duration_s)]
    assert log.throttle is not None and log.throttle.values[0] == 0.55
    assert log.identity.firmware == "ArduCopter V4.5.1 (abc)" and log.identity.sysid == 1
    assert log.utc_start == datetime.fromtimestamp((T0 + 5_000) / 1e6, tz=UTC)
    assert any("unknown message id" in w for w in log.warnings)


def test_no_boot_time_falls_back_to_record_time(tmp_path: Path) -> None:
    fc = dialect.MAVLink(None, 1, 1)
    beats = [_pack(fc, dialect.MAVLink_heartbeat_message(1, 3, 81, 10 if k > 2 else 0, 4, 3),
                   T0 + 1_000_000 * k, mavlink1=True) for k in range(6)]
    path = tmp_path / "beats.tlog"
    path.write_bytes(b"".join(beats))
    log = read_tlog(str(path))
    assert log.start_us == T0 and log.duration_s == 5.0 and log.identity.vehicle_type == "plane"
    assert [(m.name, m.start_s, m.end_s) for m in log.modes] == [("MANUAL", 0.0, 3.0), ("AUTO", 3.0, 5.0)]
    assert "no accelerometer messages (RAW_IMU, SCALED_IMU*, HIGHRES_IMU)" in log.warnings


def test_a_ground_station_alone_is_not_a_flight_log(tmp_path: Path) -> None:
    gcs = dialect.MAVLink(None, 255, 190)
    path = tmp_path / "gcs.tlog"
    path.write_bytes(b"".join(_pack(gcs, dialect.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), T0 + k)
                              for k in range(5)))
    with pytest.raises(LogFormatError, match="no telemetry from a vehicle"):
        read_tlog(str(path))


def test_px4_modes_are_decoded_from_custom_mode(tmp_path: Path) -> None:
    fc = dialect.MAVLink(None, 1, 1)
    out = []
    for k in range(20):
        t, boot_ms = T0 + 100_000 * k, 5_000 + 100 * k
        custom = (3 << 16) if k < 10 else (4 << 16) | (3 << 24)  # POSCTL, then AUTO / LOITER
        out += [
            _pack(fc, dialect.MAVLink_heartbeat_message(2, 12, 129, custom, 4, 3), t),
            _pack(fc, dialect.MAVLink_highres_imu_message(boot_ms * 1000, 0.1, 0.0, -9.8, *[0.0] * 10, 0), t),
        ]
    path = tmp_path / "px4.tlog"
    path.write_bytes(b"".join(out))
    log = read_tlog(str(path))
    assert log.identity.autopilot == "px4"
    assert [m.name for m in log.modes] == ["POSCTL", "AUTO_LOITER"]
