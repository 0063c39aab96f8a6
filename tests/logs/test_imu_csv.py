"""IMU CSV: a time column and three accelerometer columns, for airframes whose autopilot we cannot read."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.errors import LogFormatError
from app.logs import read_log
from app.logs.imu_csv import imu_columns, read_imu_csv
from app.logs.sniff import sniff
from tests.conftest import realdata_path
from tests.test_cli_inspect import propwatch

G = 9.80665
RATE_HZ = 200.0
N = 400
GRAVITY = np.array([0.1, -0.2, -9.8])

# name, healthy 222 Hz quad or 200 Hz hexa
REAL_CSVS = [
    ("csv/quadcarbono_M1_Hnominal_corto_inertial.csv", 222.0),
    ("csv/quadcarbono_M1_Hasymm164_inertial.csv", 222.0),
    ("csv/quadcarbono_1000_M1_Hnominal_1000g_inertial.csv", 222.0),
    ("csv/quadcarbono_1000_M1_Hasymm164_1000g_inertial.csv", 222.0),
    ("csv/hexaF550_M1_Hnominal_inertial.csv", 200.0),
    ("csv/hexaF550_M1_Hasymm10_inertial.csv", 200.0),
]


def accel_rows(n: int = N, scale: float = 1.0) -> np.ndarray:
    """Gravity plus a 40 Hz wobble on every axis, distinct per axis so a swapped column shows."""
    t = np.arange(n) / RATE_HZ
    wobble = np.outer(np.sin(2 * np.pi * 40 * t), [0.3, 0.5, 0.7])
    return (GRAVITY + wobble) * scale


def write_csv(path: Path, header: list[str], rows: list[list[str]], sep: str = ",",
              newline: str = "\n", prefix: str = "") -> Path:
    lines = [sep.join(header)] + [sep.join(r) for r in rows]
    path.write_bytes((prefix + newline.join(lines) + newline).encode("utf-8"))
    return path


def imu_file(path: Path, time_name: str, accel_names: list[str], times: list[str], *,
             scale: float = 1.0, extra: bool = True, sep: str = ",") -> Path:
    """A CSV with gyro columns around the accelerometer ones (which must be ignored)."""
    a = accel_rows(len(times), scale)
    header = [time_name, "gyro_rad_1", *accel_names, "gyro_rad_2"] if extra else [time_name, *accel_names]
    rows = []
    for t, (x, y, z) in zip(times, a, strict=True):
        values = [f"{x:.6f}", f"{y:.6f}", f"{z:.6f}"]
        rows.append([t, "0.01", *values, "-0.02"] if extra else [t, *values])
    return write_csv(path, header, rows, sep=sep)


def seconds(n: int = N, start: float = 12.5) -> list[str]:
    return [f"{start + i / RATE_HZ:.6f}" for i in range(n)]


def assert_synthetic(path: Path, start_s: float = 12.5, scale: float = 1.0) -> None:
    log = read_log(path)
    assert log.format == "imu-csv"
    assert log.identity.autopilot == "unknown" and log.identity.board_id is None
    assert log.modes == [] and log.altitude_m is None and log.throttle is None and log.armed is None
    (stream,) = log.accel
    assert (stream.source, stream.instance) == ("CSV", 0)
    assert stream.accel_mps2.dtype == np.float32 and stream.accel_mps2.shape == (N, 3)
    np.testing.assert_allclose(stream.accel_mps2, accel_rows() * scale, atol=1e-5 * max(scale, 1))
    assert stream.t_s[0] == 0.0 and np.all(np.diff(stream.t_s) > 0)
    assert stream.rate_hz == pytest.approx(RATE_HZ, rel=1e-3)
    assert log.duration_s == pytest.approx((N - 1) / RATE_HZ, abs=1e-5)
    assert log.start_us == pytest.approx(start_s * 1e6, abs=1)


ACCEL_SPELLINGS = [
    ("timestamp", ["accelerometer_m_s2_1", "accelerometer_m_s2_2", "accelerometer_m_s2_3"]),
    ("time", ["accelerometer_m_s2[0]", "accelerometer_m_s2[1]", "accelerometer_m_s2[2]"]),
    ("t", ["accelerometer_m_s2_x", "accelerometer_m_s2_y", "accelerometer_m_s2_z"]),
    ("time_s", ["accel_x", "accel_y", "accel_z"]),
    ("Seconds", ["acc_x", "acc_y", "acc_z"]),
    ("TIME", ["ax", "ay", "az"]),
    ("Timestamp", ["AccX", "AccY", "AccZ"]),
    ("Time (s)", ["Accel X (m/s^2)", "Accel Y (m/s^2)", "Accel Z (m/s^2)"]),
    ('"time"', ['"acc.x"', '"acc.y"', '"acc.z"']),
]


@pytest.mark.parametrize(("time_name", "accel_names"), ACCEL_SPELLINGS)
def test_header_spellings(tmp_path: Path, time_name: str, accel_names: list[str]) -> None:
    path = imu_file(tmp_path / "imu.csv", time_name, accel_names, seconds())
    assert sniff(str(path)) == "imu-csv"
    assert_synthetic(path)
    assert read_log(path).warnings == []


def test_accelerometer_columns_in_any_order_and_without_other_columns(tmp_path: Path) -> None:
    a = accel_rows()
    rows = [[f"{z:.6f}", t, f"{x:.6f}", f"{y:.6f}"] for t, (x, y, z) in zip(seconds(), a, strict=True)]
    assert_synthetic(write_csv(tmp_path / "imu.csv", ["acc_z", "time", "acc_x", "acc_y"], rows))


@pytest.mark.parametrize("sep", [";", "\t"])
def test_semicolons_and_tabs(tmp_path: Path, sep: str) -> None:
    path = imu_file(tmp_path / "imu.csv", "time", ["ax", "ay", "az"], seconds(), sep=sep)
    assert sniff(str(path)) == "imu-csv"
    assert_synthetic(path)


def test_byte_order_mark_and_crlf(tmp_path: Path) -> None:
    a = accel_rows()
    rows = [[t, *(f"{v:.6f}" for v in r)] for t, r in zip(seconds(), a, strict=True)]
    path = write_csv(tmp_path / "imu.csv", ["time", "ax", "ay", "az"], rows, newline="\r\n", prefix="\ufeff")
    assert sniff(str(path)) == "imu-csv"
    assert_synthetic(path)


def test_clock_times(tmp_path: Path) -> None:
    times = [f"00:00:{12.5 + i / RATE_HZ:09.6f}" for i in range(N)]
    assert_synthetic(imu_file(tmp_path / "imu.csv", "timestamp", ["ax", "ay", "az"], times))


def test_clock_times_crossing_midnight(tmp_path: Path) -> None:
    start = 86_400 - 1.0  # 23:59:59.000000, one second before midnight
    times = []
    for i in range(N):
        s = (start + i / RATE_HZ) % 86_400
        times.append(f"{int(s // 3600):02d}:{int(s % 3600 // 60):02d}:{s % 60:09.6f}")
    assert times[0] == "23:59:59.000000" and "00:00:00.000000" in times
    path = imu_file(tmp_path / "imu.csv", "timestamp", ["ax", "ay", "az"], times)
    assert_synthetic(path, start_s=start)
    assert read_log(path).warnings == []


@pytest.mark.parametrize(("name", "step", "start"), [
    ("timestamp_us", 5000, 7_000_000), ("time_us", 5000, 0), ("time_ms", 5, 12_500),
    ("timestamp", 5000, 12_500_000),  # PX4's ulog2csv: integer microseconds, the unit told from the steps
    ("time", 5, 12_500),  # milliseconds, told from the steps
])
def test_integer_times(tmp_path: Path, name: str, step: int, start: int) -> None:
    times = [str(start + i * step) for i in range(N)]
    path = imu_file(tmp_path / "imu.csv", name, ["ax", "ay", "az"], times)
    unit = 1e-6 if step == 5000 else 1e-3
    assert_synthetic(path, start_s=start * unit)


def test_the_name_decides_the_unit_before_the_values(tmp_path: Path) -> None:
    # steps of 5000 would say microseconds; the name says milliseconds (a 0.2 Hz log)
    times = [str(i * 5000) for i in range(N)]
    log = read_log(imu_file(tmp_path / "imu.csv", "time_ms", ["ax", "ay", "az"], times))
    assert log.duration_s == pytest.approx((N - 1) * 5.0)


def test_accelerations_in_g_are_converted_with_a_warning(tmp_path: Path) -> None:
    path = imu_file(tmp_path / "imu.csv", "time", ["acc_x", "acc_y", "acc_z"], seconds(), scale=1 / G)
    log = read_log(path)
    np.testing.assert_allclose(log.accel[0].accel_mps2, accel_rows(), atol=1e-4)
    assert len(log.warnings) == 1 and "read as g" in log.warnings[0] and "m/s^2" in log.warnings[0]


def test_bad_rows_are_dropped_with_a_count(tmp_path: Path) -> None:
    path = imu_file(tmp_path / "imu.csv", "time", ["ax", "ay", "az"], seconds())
    lines = path.read_text().splitlines()
    lines[10] = "12.55,0.01,abc,0.1,-9.8,0"  # unparsable
    lines[20] = "12.6,0.01,,0.1,-9.8,0"  # empty cell
    lines[30] = "12.7,0.01,nan,0.1,-9.8,0"
    lines[40] = "12.8,0.01,inf,0.1,-9.8,0"
    lines[50] = "oops,0.01,0.1,0.1,-9.8,0"  # unparsable time
    lines[60] = "12.9,0.01"  # short row
    lines.insert(80, "")  # blank lines are not rows
    lines.insert(100, lines[100])  # a duplicate row: its time does not increase
    lines.insert(200, lines[150])  # a row from the past
    path.write_text("\n".join(lines) + "\n")
    log = read_log(path)
    assert len(log.accel[0]) == N - 6
    assert np.all(np.diff(log.accel[0].t_s) > 0)
    assert "CSV: dropped 6 rows with missing, unparsable or non-finite values" in log.warnings
    assert "CSV accel: dropped 2 samples whose time did not increase" in log.warnings
    assert len(log.warnings) == 2


def test_accelerations_beyond_32_g_are_dropped(tmp_path: Path) -> None:
    path = imu_file(tmp_path / "imu.csv", "time", ["ax", "ay", "az"], seconds())
    lines = path.read_text().splitlines()
    lines[5] = "12.52,0.01,1e6,0.1,-9.8,0"
    path.write_text("\n".join(lines) + "\n")
    log = read_log(path)
    assert len(log.accel[0]) == N - 1
    assert any(w.startswith("CSV accel: dropped 1 samples not finite or beyond") for w in log.warnings)


def test_header_detection_is_shared_with_sniff() -> None:
    cols = imu_columns("timestamp,accelerometer_m_s2_1,accelerometer_m_s2_2,accelerometer_m_s2_3,gyro_rad_1")
    assert (cols.delimiter, cols.time, cols.accel, cols.time_unit) == (",", 0, (1, 2, 3), None)
    assert imu_columns("gx;gy;gz;az;ay;ax;time_us").accel == (5, 4, 3)
    assert imu_columns("gx;gy;gz;az;ay;ax;time_us").time_unit == "us"
    assert imu_columns("t_ms\taccel[0]\taccel[1]\taccel[2]").time_unit == "ms"
    # PX4 sensor_combined: the accelerometer's other fields have no axis and are not mistaken for one
    px4 = ("timestamp,gyro_rad[0],gyro_rad[1],gyro_rad[2],gyro_integral_dt,accelerometer_timestamp_relative,"
           "accelerometer_m_s2[0],accelerometer_m_s2[1],accelerometer_m_s2[2],accelerometer_integral_dt")
    assert imu_columns(px4).accel == (6, 7, 8)


def _refused(path: Path, reason: str) -> None:
    with pytest.raises(LogFormatError) as err:
        read_log(path)
    assert str(err.value) == reason
    assert "\n" not in str(err.value)


def test_a_csv_without_accelerometer_columns_is_refused_by_sniff(tmp_path: Path) -> None:
    path = write_csv(tmp_path / "other.csv", ["a", "b", "c"], [["1", "2", "3"]] * 200)
    reason = "not a flight log: a CSV without accelerometer columns (found: a, b, c)"
    with pytest.raises(LogFormatError) as err:
        sniff(str(path))
    assert str(err.value) == reason
    _refused(path, reason)


@pytest.mark.parametrize(("header", "reason"), [
    (["idx", "ax", "ay", "az"], "a CSV without a time column (found: idx, ax, ay, az)"),
    (["time", "ax", "ay", "gz"], "a CSV with fewer than three accelerometer axes (found: ax, ay)"),
    (["time", "acc_x", "accel_y", "a_z"], "a CSV with fewer than three accelerometer axes "
                                          "(found: acc_x, accel_y, a_z)"),  # one spelling for all three
    (["12.5", "0.1", "0.2", "9.8"], "a CSV without a header line (the first line holds values, not column "
                                    "names)"),
])
def test_header_errors(tmp_path: Path, header: list[str], reason: str) -> None:
    path = write_csv(tmp_path / "imu.csv", header, [["12.5", "0.1", "0.2", "9.8"]] * 200)
    _refused(path, "not a flight log: " + reason)
    with pytest.raises(LogFormatError) as err:
        read_imu_csv(str(path))  # the reader's own check says the same
    assert str(err.value) == "not a flight log: " + reason


def test_too_few_rows(tmp_path: Path) -> None:
    path = imu_file(tmp_path / "imu.csv", "time", ["ax", "ay", "az"], seconds(50))
    _refused(path, "an IMU CSV with only 50 rows (at least 100 needed)")


def test_too_few_usable_rows(tmp_path: Path) -> None:
    path = imu_file(tmp_path / "imu.csv", "time", ["ax", "ay", "az"], ["12.5"] * 300)  # one instant
    _refused(path, "an IMU CSV with only 1 usable rows (at least 100 needed)")


def test_not_utf8_text(tmp_path: Path) -> None:
    path = imu_file(tmp_path / "imu.csv", "time", ["ax", "ay", "az"], seconds())
    data = path.read_bytes()
    at = len(data) // 2
    path.write_bytes(data[:at] + b"\xff\xfe" + data[at:])
    assert sniff(str(path)) == "imu-csv"  # the header is fine; the reader finds the damage
    _refused(path, f"a CSV that is not UTF-8 text (invalid byte at offset {at})")
    with pytest.raises(LogFormatError, match="not UTF-8 text"):
        read_imu_csv(str(path))


@pytest.mark.parametrize("content", [
    "flight notes: props changed on Tuesday\n" * 20,
    "props changed, motors checked\nall fine, flew twice\n",  # commas, but no values below the first line
    "time,ax,ay,az\n",  # a header and nothing more
])
def test_text_that_is_no_csv_is_still_not_a_flight_log(tmp_path: Path, content: str) -> None:
    path = tmp_path / "notes.txt"
    path.write_text(content)
    with pytest.raises(LogFormatError, match="^not a flight log: text that is neither .* nor an IMU CSV"):
        read_log(path)


# --- real files -------------------------------------------------------------------------------------


@pytest.mark.realdata
@pytest.mark.parametrize(("relative", "rate_hz"), REAL_CSVS)
def test_real_csvs(relative: str, rate_hz: float) -> None:
    path = realdata_path(relative)
    assert sniff(str(path)) == "imu-csv"
    log = read_log(path)
    assert log.format == "imu-csv" and log.warnings == []
    (stream,) = log.accel
    rows = path.read_bytes().count(b"\n") - 1
    assert len(stream) == rows  # clean files: every row kept
    assert stream.rate_hz == pytest.approx(rate_hz, rel=0.01)
    assert 95.0 < log.duration_s < 135.0  # whole flights, take-off to landing
    assert np.all(np.diff(stream.t_s) > 0)
    median = np.median(stream.accel_mps2, axis=0)
    assert -10.1 < median[2] < -9.6  # z points down in these files: gravity reads about -9.8 m/s^2
    assert abs(median[0]) < 1.0 and abs(median[1]) < 1.0


@pytest.mark.realdata
def test_inspect_json_of_a_real_csv(tmp_path: Path) -> None:
    path = realdata_path(REAL_CSVS[0][0])
    run = propwatch("inspect", "--json", path, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
    report = json.loads(run.stdout)
    assert report["file"] == path.name
    assert report["format"] == "imu-csv"
    assert report["firmware"] is None and report["board_id"] is None
    assert report["warnings"] == []
    (accel,) = report["accel"]
    assert (accel["source"], accel["instance"], accel["samples"]) == ("CSV", 0, len(read_log(path).accel[0]))
    assert accel["rate_hz"] == pytest.approx(222.0, rel=0.01)
    assert -10.5 < accel["mean"][2] < -9.5
    assert 95.0 < report["duration_s"] < 135.0
    for w in report["hover_windows"]:
        # a window running to the end of the log ends on the hover grid's next 0.1 s step
        assert 0 <= w["start_s"] < w["end_s"] <= report["duration_s"] + 0.1
        assert "not checked: no flight modes" in w["reason"]  # the rules without modes or altitude


@pytest.mark.realdata
def test_inspect_text_of_a_real_csv() -> None:
    run = propwatch("inspect", realdata_path(REAL_CSVS[4][0]))
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("hexaF550_M1_Hnominal_inertial.csv: imu-csv, ")
    assert "CSV[0]" in run.stdout
