"""The DataFlash writer's output read back with pymavlink: every message and value, units, stable bytes."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import DFReader

from app.sim.dataflash_writer import ARDUCOPTER_4_3, FMT, DataFlashWriter, MessageFormat

F = ARDUCOPTER_4_3
T0_US = 7_000_000  # a realistic boot time; see the FMTU note in the writer


def _sample_columns(seed: int = 3) -> dict[str, dict[str, Any]]:
    rng = np.random.default_rng(seed)
    n_imu, n_gps = 40, 6
    t_imu = T0_US + np.arange(n_imu, dtype=np.uint64) * 2500
    t_gps = T0_US + 1000 + np.arange(n_gps, dtype=np.uint64) * 200_000
    return {
        "IMU": {
            "TimeUS": t_imu, "I": np.arange(n_imu) % 2,
            **{k: rng.normal(0, 0.1, n_imu) for k in ("GyrX", "GyrY", "GyrZ", "AccX", "AccY")},
            "AccZ": -9.80665 + rng.normal(0, 0.5, n_imu), "EG": 0, "EA": 3, "T": 45.25,
            "GH": 1, "AH": 1, "GHz": 8000, "AHz": 4000,
        },
        "GPS": {
            "TimeUS": t_gps, "I": 0, "Status": 3, "GMS": 378_790_400 + np.arange(n_gps) * 200, "GWk": 2269,
            "NSats": 21, "HDop": 0.59, "Lat": 52.8072203 + rng.normal(0, 1e-5, n_gps),
            "Lng": -4.1222145 + rng.normal(0, 1e-5, n_gps), "Alt": 31.48 + rng.normal(0, 0.3, n_gps),
            "Spd": 1.677, "GCrs": 359.99, "VZ": -0.25, "Yaw": 0.0, "U": 1,
        },
        "ATT": {
            "TimeUS": t_gps + 7, "DesRoll": rng.uniform(-30, 30, n_gps), "Roll": -3.97, "DesPitch": 27.38,
            "Pitch": -24.6, "DesYaw": rng.uniform(0, 360, n_gps), "Yaw": 336.0, "ErrRP": 0.13, "ErrYaw": 0.12,
            "AEKF": 3,
        },
        "XKF1": {
            "TimeUS": t_gps + 9, "C": np.arange(n_gps) % 2, "Roll": 1.26, "Pitch": 24.42, "Yaw": 335.7,
            "VN": 2.07, "VE": 0.53, "VD": 0.88, "dPD": 0.97, "PN": 24.4, "PE": 0.72, "PD": -14.0,
            "GX": 0.03, "GY": -0.05, "GZ": -0.01, "OH": rng.uniform(-100, 100, n_gps),
        },
        "MODE": {"TimeUS": np.array([T0_US + 1000, T0_US + 900_000]), "Mode": [0, 5], "ModeNum": [0, 5],
                 "Rsn": 1},
        "ISBH": {"TimeUS": np.array([T0_US + 20_000]), "N": 7, "type": 0, "instance": 1, "mul": 209,
                 "smp_cnt": 64, "SampleUS": T0_US, "smp_rate": 1975.02},
        "ISBD": {"TimeUS": T0_US + 20_005 + np.arange(2, dtype=np.uint64) * 10, "N": 7, "seqno": [0, 1],
                 **{k: rng.integers(-32768, 32768, (2, 32)) for k in ("x", "y", "z")}},
        "VER": {"TimeUS": np.array([T0_US]), "BT": 10, "BST": 5009, "Maj": 4, "Min": 3, "Pat": 6,
                "FWT": 255, "GH": 207_526_300, "FWS": "ArduCopter V4.3.6 (0c5e999c)", "APJ": 140},
    }


PARAMS = {"INS_LOG_BAT_MASK": 1.0, "INS_LOG_BAT_CNT": 1024.0, "MOT_THST_HOVER": 0.3125}
TEXTS = [(T0_US + 5, "ArduCopter V4.3.6 (0c5e999c)"), (T0_US + 500_000, "Frame: QUAD/X")]


def _make_writer() -> DataFlashWriter:
    writer = DataFlashWriter()
    for name, cols in _sample_columns().items():
        writer.add_messages(F[name], cols)
    writer.add_params(T0_US, PARAMS, {"INS_LOG_BAT_MASK": 0.0})
    for t, text in TEXTS:
        writer.add_text(t, text)
    return writer


def _read_all(path: Path) -> tuple[DFReader.DFReader_binary, list[Any]]:
    reader = DFReader.DFReader_binary(str(path), zero_time_base=False)
    messages = []
    with reader:  # the formats, params and offset stay readable after closing
        while (m := reader.recv_msg()) is not None:
            messages.append(m)
    return reader, messages


def _stored(fmt: MessageFormat, column: str, value: Any) -> Any:
    """What pymavlink should return for ``value``: float32, or the scaled integer divided back."""
    char = fmt.format[fmt.column_names.index(column)]
    if char == "f":
        return np.float32(value)
    if char in "cCeE":
        return np.rint(np.asarray(value, np.float64) * 100) / 100
    if char == "L":
        return np.rint(np.asarray(value, np.float64) * 1e7) / 1e7
    return value


@pytest.fixture
def written(tmp_path: Path) -> Path:
    path = tmp_path / "sample.bin"
    _make_writer().write(path)
    return path


def test_pymavlink_reads_every_message_cleanly(written: Path, capfd: pytest.CaptureFixture[str]) -> None:
    reader, messages = _read_all(written)
    out, err = capfd.readouterr()
    assert (out, err) == ("", "")  # pymavlink reports skipped or unparsable bytes on stdout/stderr
    assert reader.offset == written.stat().st_size
    counts: dict[str, int] = {}
    for m in messages:
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    assert "BAD_DATA" not in counts
    assert counts == _make_writer().message_counts()


def test_values_round_trip_within_quantisation(written: Path) -> None:
    _, messages = _read_all(written)
    for name, cols in _sample_columns().items():
        fmt = F[name]
        got = [m for m in messages if m.get_type() == name]
        n = len(np.asarray(cols["TimeUS"]))
        assert len(got) == n
        for column, value in cols.items():
            expected = np.broadcast_to(_stored(fmt, column, value), (n, 32) if column in "xyz" else (n,))
            actual = [getattr(m, column) for m in got]
            if expected.dtype.kind in "US":
                assert actual == list(expected), (name, column)
            elif column in "xyz":
                np.testing.assert_array_equal(np.array([list(a) for a in actual]), expected)
            else:
                np.testing.assert_allclose(actual, expected, rtol=1e-12, atol=1e-9, err_msg=column)


def test_text_and_params(written: Path) -> None:
    reader, messages = _read_all(written)
    assert [(m.TimeUS, m.Message) for m in messages if m.get_type() == "MSG"] == TEXTS
    assert reader.params == PARAMS  # float32-exact values
    assert reader.param_defaults["INS_LOG_BAT_MASK"] == 0.0
    parm = {m.Name: m for m in messages if m.get_type() == "PARM"}
    assert np.isnan(parm["MOT_THST_HOVER"].Default)  # "no default"; pymavlink leaves it out of param_defaults


def test_units_instances_and_order(written: Path) -> None:
    reader, messages = _read_all(written)
    imu = reader.formats[F["IMU"].type_id]
    assert [imu.get_unit(c) for c in ("TimeUS", "GyrX", "AccZ", "T")] == ["µs", "rad/s", "m/s/s", "degC"]
    assert imu.instance_field == "I"
    gps = reader.formats[F["GPS"].type_id]
    assert [gps.get_unit(c) for c in ("Lat", "Lng", "HDop")] == ["deglatitude", "deglongitude", "m"]
    assert F["BAT"].type_id not in reader.formats  # only formats that were used or added are defined
    names = [m.get_type() for m in messages]
    assert messages[0].get_type() == "FMT" and messages[0].Name == "FMT"
    n_header = next(i for i, name in enumerate(names) if name not in ("FMT", "UNIT", "MULT", "FMTU"))
    assert set(names[n_header:]).isdisjoint({"FMT", "UNIT", "MULT", "FMTU"})
    assert names[:n_header] == sorted(names[:n_header], key=["FMT", "UNIT", "MULT", "FMTU"].index)
    times = [m.TimeUS for m in messages[n_header:]]
    assert times == sorted(times)
    isb = [m.get_type() for m in messages if m.get_type() in ("ISBH", "ISBD")]
    assert isb == ["ISBH", "ISBD", "ISBD"]


def test_equal_times_keep_insertion_order(tmp_path: Path) -> None:
    writer = DataFlashWriter()
    for i in range(3):
        writer.add_text(T0_US, f"m{i}")
    writer.add_messages(F["MODE"], {"TimeUS": [T0_US, T0_US - 1], "Mode": 5, "ModeNum": 5, "Rsn": 1})
    writer.write(tmp_path / "ties.bin")
    _, messages = _read_all(tmp_path / "ties.bin")
    body = [(m.get_type(), m.TimeUS) for m in messages if m.get_type() in ("MSG", "MODE")]
    assert body == [("MODE", T0_US - 1), ("MSG", T0_US), ("MSG", T0_US), ("MSG", T0_US), ("MODE", T0_US)]


def test_same_input_same_bytes(tmp_path: Path) -> None:
    first, second = _make_writer(), _make_writer()
    size = first.write(tmp_path / "a.bin")
    assert (tmp_path / "a.bin").read_bytes() == second.to_bytes()
    assert size == len(second.to_bytes())


def test_format_length_matches_pymavlink() -> None:
    for fmt in ARDUCOPTER_4_3.values():
        struct_fmt = DFReader.DFFormat(fmt.type_id, fmt.name, 0, fmt.format, fmt.columns).msg_struct
        assert fmt.length == 3 + struct.calcsize(struct_fmt), fmt.name
    assert (FMT.length, F["IMU"].length, F["ISBD"].length, F["ACC"].length) == (89, 54, 207, 32)


@pytest.mark.parametrize(
    ("column", "value", "message"),
    [
        ("Roll", 400.0, "Roll: stored values must lie"),  # 'c' is int16 of centi-degrees
        ("Rsn", -1, "Rsn: stored values"),
        ("Mode", float("nan"), "non-finite"),
        ("Bogus", 1, "unknown columns"),
    ],
)
def test_rejects_bad_values(column: str, value: float, message: str) -> None:
    writer = DataFlashWriter()
    fmt = F["ATT"] if column == "Roll" else F["MODE"]
    cols: dict[str, Any] = dict.fromkeys(fmt.column_names, 0)
    cols["TimeUS"] = [T0_US]
    cols[column] = value
    with pytest.raises(ValueError, match=message):
        writer.add_messages(fmt, cols)


def test_rejects_long_text_and_conflicting_formats() -> None:
    writer = DataFlashWriter()
    with pytest.raises(ValueError, match="longer than 64"):
        writer.add_text(T0_US, "x" * 65)
    writer.add_messages(F["MODE"], {"TimeUS": [T0_US], "Mode": 0, "ModeNum": 0, "Rsn": 0})
    with pytest.raises(ValueError, match="already MODE"):
        writer.add_format(MessageFormat(F["MODE"].type_id, "MOD2", "QB", "TimeUS,X"))
    with pytest.raises(ValueError, match="units and mults"):
        MessageFormat(1, "TEST", "QB", "TimeUS,X", "s#", "F")


def test_refuses_a_start_time_pymavlink_would_misread() -> None:
    writer = DataFlashWriter()
    writer.add_param(F["PARM"].type_id, "X", 1.0)  # FMTU's TimeUS would equal PARM's type id
    with pytest.raises(ValueError, match="TimeUS >= 256"):
        writer.to_bytes()


def test_big_blocks_in_and_out_of_time_order(tmp_path: Path) -> None:
    """Big blocks are copied whole when their times are sorted and scattered when not: same log either way."""
    rng = np.random.default_rng(8)
    n_imu, n_att = 5000, 3000
    t_imu = T0_US + np.arange(n_imu, dtype=np.uint64) * 2500
    t_att = T0_US + 7 + rng.permutation(n_att).astype(np.uint64) * 4000  # a big block out of order
    writer = DataFlashWriter()
    writer.add_messages(F["IMU"], {"TimeUS": t_imu, "I": 0, **{c: rng.normal(0, 1, n_imu) for c in (
        "GyrX", "GyrY", "GyrZ", "AccX", "AccY", "AccZ")}, "EG": 0, "EA": 0, "T": 40.0, "GH": 1, "AH": 1,
        "GHz": 8000, "AHz": 4000})
    roll = rng.uniform(-30, 30, n_att).round(2)
    writer.add_messages(F["ATT"], {"TimeUS": t_att, "DesRoll": 0.0, "Roll": roll, "DesPitch": 0.0,
                                   "Pitch": 0.0, "DesYaw": 0.0, "Yaw": 0.0, "ErrRP": 0.0, "ErrYaw": 0.0,
                                   "AEKF": 3})
    writer.add_text(T0_US + 1, "between")
    writer.write(tmp_path / "big.bin")
    _, messages = _read_all(tmp_path / "big.bin")
    body = [m for m in messages if m.get_type() in ("IMU", "ATT", "MSG")]
    assert [m.TimeUS for m in body] == sorted(m.TimeUS for m in body)
    att = {m.TimeUS: m.Roll for m in body if m.get_type() == "ATT"}
    np.testing.assert_allclose([att[t] for t in t_att.tolist()], roll, atol=1e-9)
    acc = [m.AccX for m in body if m.get_type() == "IMU"]
    assert len(acc) == n_imu and body[1].get_type() == "MSG"
