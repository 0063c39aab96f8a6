"""Simulated logs are what ArduCopter 4.3.6 writes: pymavlink reads every byte, the message set, rates,
boot messages, parameters, modes and arming events are a real flight's."""

from __future__ import annotations

import re
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from typing import Any

import numpy as np
import pytest

from app.logs import read_log
from app.sim.dataflash_writer import ARDUCOPTER_4_3
from tests.sim.conftest import Flight, parse


def _rate_hz(messages: list[Any]) -> float:
    t = np.array([m.TimeUS for m in messages], np.float64) / 1e6
    return float((t.size - 1) / (t[-1] - t[0]))


def test_pymavlink_reads_every_byte_without_bad_data(standard: Flight, standard_messages: dict[str, list[Any]]
                                                     ) -> None:
    assert "BAD_DATA" not in standard_messages
    assert sum(len(v) for v in standard_messages.values()) == standard.summary.messages
    expected = {"FMT", "UNIT", "MULT", "FMTU", "PARM", "MSG", "VER", "MODE", "ARM", "EV", "IMU", "VIBE",
                "ATT", "CTUN", "XKF1", "RCOU", "BAT", "GPS", "ISBH", "ISBD"}
    assert set(standard_messages) == expected


@pytest.mark.parametrize(
    "options",
    [{"duration_s": 49.0, "raw_imu": True, "batch": True, "seed": 3, "sample_rate_hz": 1000.0},
     {"duration_s": 60.0, "frame": "octo", "imu_rate_hz": 25},
     {"duration_s": 60.0, "model": "paper", "imbalance_gmm": 1.0, "batch": True}],
    ids=["raw-imu", "octo-25hz", "paper"],
)
def test_other_variants_read_cleanly(fly: Callable[..., Flight], options: dict[str, Any]) -> None:
    flight = fly(**options)
    messages, noise, offset = parse(flight.path)
    assert noise == "" and "BAD_DATA" not in messages
    assert offset == flight.path.stat().st_size
    assert sum(len(v) for v in messages.values()) == flight.summary.messages
    if options.get("raw_imu"):
        assert {m.I for m in messages["ACC"]} == {0, 1, 2} and len(messages["GYR"]) == len(messages["ACC"])
        assert 980 < _rate_hz([m for m in messages["ACC"] if m.I == 0]) < 1020


def test_header_comes_first_and_formats_are_the_real_ones(standard_messages: dict[str, list[Any]]) -> None:
    fmts = standard_messages["FMT"]
    assert fmts[0].Name == "FMT"
    for fmt in fmts:
        known = ARDUCOPTER_4_3[fmt.Name]
        assert (fmt.Type, fmt.Format, fmt.Columns) == (known.type_id, known.format, known.columns)
    assert {m.FmtType for m in standard_messages["FMTU"]} == {f.Type for f in fmts}  # units for all


def test_message_rates(standard_messages: dict[str, list[Any]]) -> None:
    imu = standard_messages["IMU"]
    assert [m.I for m in imu[:6]] == [0, 1, 2, 0, 1, 2]  # every instance on each tick, one TimeUS
    assert imu[0].TimeUS == imu[1].TimeUS == imu[2].TimeUS
    for i in range(3):
        assert _rate_hz([m for m in imu if m.I == i]) == pytest.approx(400, rel=0.002)
    for name in ("CTUN", "ATT", "RCOU", "BAT"):
        assert _rate_hz(standard_messages[name]) == pytest.approx(10, rel=0.01), name
    for c in range(3):
        assert _rate_hz([m for m in standard_messages["XKF1"] if m.C == c]) == pytest.approx(10, rel=0.01)
        assert _rate_hz([m for m in standard_messages["VIBE"] if m.IMU == c]) == pytest.approx(10, rel=0.01)
    assert _rate_hz(standard_messages["GPS"]) == pytest.approx(5, rel=0.01)


def test_boot_messages_identify_firmware_board_and_frame(standard: Flight,
                                                         standard_messages: dict[str, list[Any]]) -> None:
    texts = [m.Message for m in standard_messages["MSG"]]
    assert texts[0] == "ArduCopter V4.3.6 (0c5e999c)"
    board = [t for t in texts if t.startswith("CubeOrange ")]
    assert len(board) == 1 and re.fullmatch(r"CubeOrange [0-9A-F]{8} [0-9A-F]{8} [0-9A-F]{8}", board[0])
    assert board[0].split(" ", 1)[1].replace(" ", "") == standard.summary.board_id
    assert "Frame: QUAD/X" in texts
    (ver,) = standard_messages["VER"]
    assert (ver.FWS, ver.Maj, ver.Min, ver.Pat, ver.APJ) == (texts[0], 4, 3, 6, 140)


def test_parameters(standard: Flight, standard_messages: dict[str, list[Any]]) -> None:
    params = {m.Name: m.Value for m in standard_messages["PARM"]}
    assert params["INS_ACCEL_FILTER"] == 20 and params["FRAME_CLASS"] == 1 and params["FRAME_TYPE"] == 1
    assert params["SYSID_THISMAV"] == standard.summary.sysid
    assert (params["INS_LOG_BAT_MASK"], params["INS_LOG_BAT_OPT"], params["INS_LOG_BAT_CNT"]) == (1, 0, 1024)
    assert int(params["LOG_BITMASK"]) & (1 << 18)  # IMU_FAST: the IMU at the 400 Hz loop rate
    throttle = read_log(standard.path).throttle
    assert throttle is not None
    start, end = standard.summary.hovers_s[0]
    hover = throttle.values[(throttle.t_s > start) & (throttle.t_s < end)]
    assert params["MOT_THST_HOVER"] == pytest.approx(float(np.median(hover)), abs=0.02)


def test_modes_arming_and_events_follow_the_flight(standard: Flight,
                                                   standard_messages: dict[str, list[Any]]) -> None:
    modes = [(m.Mode, m.ModeNum, m.Rsn) for m in standard_messages["MODE"]]
    assert modes == [(0, 0, 26), (5, 5, 1), (9, 9, 1)]  # STABILIZE at boot, LOITER by RC, LAND by RC
    arm = [(m.ArmState, m.Method) for m in standard_messages["ARM"]]
    assert arm == [(1, 0), (0, 13)]  # armed by rudder, disarmed on landing
    events = [m.Id for m in standard_messages["EV"]]
    assert events.index(10) < events.index(15) < events.index(28) < events.index(18) <= events.index(11)
    t_mode = [m.TimeUS for m in standard_messages["MODE"]]
    t_arm = [m.TimeUS for m in standard_messages["ARM"]]
    assert t_mode[1] < t_arm[0] < t_mode[2] < t_arm[1]  # LOITER chosen on the ground, armed, LAND, disarmed
    log = read_log(standard.path)
    assert [m.name for m in log.modes] == ["STABILIZE", "LOITER", "LAND"]
    assert log.armed is not None and len(log.armed) == 1


def test_gps_gives_the_flight_its_utc_time(fly: Callable[..., Flight]) -> None:
    start = datetime(2025, 3, 14, 15, 9, 26, tzinfo=UTC)
    flight = fly(duration_s=50.0, start_utc=start)
    log = read_log(flight.path)
    assert log.utc_start is not None
    assert abs(log.utc_start - start) < timedelta(milliseconds=200)  # the GPS message's latency


@pytest.mark.parametrize(("frame", "label", "frame_class", "rotors"),
                         [("hexa", "HEXA/X", 2, 6), ("octo", "OCTA/X", 3, 8)])
def test_frames(fly: Callable[..., Flight], frame: str, label: str, frame_class: int, rotors: int) -> None:
    flight = fly(duration_s=50.0, frame=frame)
    log = read_log(flight.path)
    assert log.identity.frame == label and log.params["FRAME_CLASS"] == frame_class
    assert log.motors_pwm is not None
    flying = log.motors_pwm.values[log.motors_pwm.values[:, 0] > 1200]
    assert (flying[:, :rotors] > 1200).all() and (flying[:, rotors:] == 0).all()


def test_batch_sampler_layout(standard_messages: dict[str, list[Any]]) -> None:
    heads, rows = standard_messages["ISBH"], standard_messages["ISBD"]
    assert [h.type for h in heads[:4]] == [1, 0, 1, 0]  # gyro and accel of IMU 0 in turn, as ArduPilot
    assert {(h.instance, h.smp_cnt) for h in heads} == {(0, 1024)}
    assert {h.mul for h in heads if h.type == 0} == {128} and {h.mul for h in heads if h.type == 1} == {938}
    assert len(rows) == 32 * len(heads)
    assert [r.seqno for r in rows[:33]] == [*range(32), 0]
    assert all(np.diff([h.SampleUS for h in heads]) > 0) and all(h.SampleUS < h.TimeUS for h in heads)
    rate = np.array([h.smp_rate for h in heads])
    assert ((rate > 1900) & (rate < 2100)).all()


def test_airframes_have_their_own_identity(fly: Callable[..., Flight]) -> None:
    ids = {fly(duration_s=50.0, airframe=n).summary.board_id for n in (1, 2, 3)}
    assert len(ids) == 3
    assert fly(duration_s=50.0, airframe=2, seed=5).summary.board_id in ids  # the airframe, not the flight
