"""`propwatch inspect` as a user runs it: a subprocess, its exit code, what it prints and where.

Exit codes: 0 a readable log (damaged parts are warnings), 1 an unusable file with exactly one line on
stderr, 2 a usage error.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from app.logs import read_log
from app.logs.dataflash import read_dataflash
from tests.conftest import realdata_path

GOOD = "propcut/good_prop_hover_1.BIN"
BATCH = "parser/2023-07-06_10-12-18.bin"
ACCEL_KEYS = {"source", "instance", "samples", "rate_hz", "mean", "std"}


def propwatch(*args: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *map(str, args)],
        capture_output=True, text=True, timeout=120, cwd=cwd,
    )


def assert_unusable(run: subprocess.CompletedProcess[str], reason: str) -> None:
    assert run.returncode == 1, run
    assert run.stdout == ""
    lines = run.stderr.splitlines()
    assert len(lines) == 1 and run.stderr == lines[0] + "\n", run.stderr
    assert lines[0].startswith("propwatch: ") and reason in lines[0], lines[0]


def test_text_report_of_a_good_log() -> None:
    run = propwatch("inspect", realdata_path(GOOD))
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
    out = run.stdout
    assert out.startswith("good_prop_hover_1.BIN: dataflash-bin, 96.4 s")
    assert "firmware  ArduCopter V4.1.3" in out and "board id  001A002F3039511333333539" in out
    assert out.count("samples") == 3  # one line per IMU
    windows = out.split("hover windows:\n", 1)[1].splitlines()
    assert windows[0].strip() and "none found" not in windows[0]
    assert any(line.strip().startswith("rules: altitude-holding mode") for line in windows)


@pytest.mark.parametrize("relative", [GOOD, BATCH])
def test_json_report_matches_the_flight_log(relative: str, tmp_path: Path) -> None:
    path = realdata_path(relative)
    run = propwatch("inspect", "--json", path, cwd=tmp_path)  # any working directory will do
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
    report = json.loads(run.stdout)
    assert set(report) == {
        "file", "format", "firmware", "board_id", "duration_s", "accel", "hover_windows", "warnings",
    }
    log = read_log(path)
    assert report["file"] == path.name
    assert report["format"] == "dataflash-bin"
    assert report["firmware"] == log.identity.firmware and report["firmware"].startswith("ArduCopter")
    assert report["board_id"] == log.identity.board_id
    assert report["duration_s"] == pytest.approx(log.duration_s, abs=1e-3)
    assert report["warnings"] == log.warnings
    assert [(a["source"], a["instance"], a["samples"]) for a in report["accel"]] == [
        (a.source, a.instance, len(a)) for a in log.accel
    ]
    for entry, stream in zip(report["accel"], log.accel, strict=True):
        assert set(entry) == ACCEL_KEYS
        assert entry["rate_hz"] == pytest.approx(stream.rate_hz, abs=1e-3)
        assert len(entry["mean"]) == len(entry["std"]) == 3
        assert -10.5 < entry["mean"][2] < -9.0  # gravity on z, in m/s^2
        assert all(s >= 0 for s in entry["std"])
    assert bool(report["hover_windows"]) == (relative == GOOD)  # the batch log never hovers steadily
    for w in report["hover_windows"]:
        assert set(w) == {"start_s", "end_s", "reason"}
        assert 0 <= w["start_s"] < w["end_s"] <= report["duration_s"] + 1e-6
        assert isinstance(w["reason"], str) and w["reason"]


def test_json_report_of_a_damaged_log_carries_its_warnings(tmp_path: Path) -> None:
    data = realdata_path(GOOD).read_bytes()
    middle = len(data) // 2
    damaged = tmp_path / "damaged.bin"
    damaged.write_bytes(data[:middle] + bytes(4096) + data[middle:] + bytes(1 << 20))
    run = propwatch("inspect", "--json", damaged)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
    report = json.loads(run.stdout)
    assert report["file"] == "damaged.bin"
    assert any("corrupt bytes" in w for w in report["warnings"])
    assert any("trailing zero bytes" in w for w in report["warnings"])
    assert [a["samples"] for a in report["accel"]] == [len(a) for a in read_log(damaged).accel]


def test_a_corrupt_last_timestamp_does_not_exhaust_memory(tmp_path: Path) -> None:
    """The hover grid spans the log's duration; one bad timestamp must not make that millennia."""
    path = realdata_path(GOOD)
    data = bytearray(path.read_bytes())
    imu_head = int(read_dataflash(path).tables["IMU"].order[-1])  # the last IMU message
    data[imu_head + 3 : imu_head + 11] = (2**52).to_bytes(8, "little")
    path = tmp_path / "late.bin"
    path.write_bytes(data)
    run = propwatch("inspect", "--json", path)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["duration_s"] < 200


def test_png_is_unusable(tmp_path: Path) -> None:
    path = tmp_path / "photo.bin"  # the name says log, the bytes say image
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 8)
    assert_unusable(propwatch("inspect", path), "not a flight log: the file is a PNG image")


@pytest.mark.parametrize("flag", [[], ["--json"]])
def test_empty_file_is_unusable(tmp_path: Path, flag: list[str]) -> None:
    path = tmp_path / "empty.bin"
    path.write_bytes(b"")
    assert_unusable(propwatch("inspect", *flag, path), "empty file")


def test_missing_file_is_unusable(tmp_path: Path) -> None:
    assert_unusable(propwatch("inspect", tmp_path / "no_such.bin"), "cannot read file")


def test_directory_is_unusable(tmp_path: Path) -> None:
    assert_unusable(propwatch("inspect", tmp_path), "cannot read file")


def test_only_format_definitions_is_unusable(tmp_path: Path) -> None:
    path = tmp_path / "header.bin"
    path.write_bytes(realdata_path(GOOD).read_bytes()[:89])  # the FMT of FMT and nothing else
    assert_unusable(propwatch("inspect", path), "no DataFlash")


def test_truncated_log_still_inspects(tmp_path: Path) -> None:
    path = tmp_path / "cut.bin"
    path.write_bytes(realdata_path(GOOD).read_bytes()[:500_000])
    run = propwatch("inspect", path)
    assert run.returncode == 0, run.stderr
    assert "warning: ignored" in run.stdout and "trailing bytes" in run.stdout


@pytest.mark.parametrize("args", [[], ["inspect"], ["frobnicate", "x.bin"]])
def test_usage_errors_exit_2(args: list[str]) -> None:
    run = propwatch(*args)
    assert run.returncode == 2
    assert run.stdout == ""
    assert "usage: propwatch" in run.stderr


def test_help_exits_0() -> None:
    run = propwatch("inspect", "--help")
    assert run.returncode == 0
    assert "--json" in run.stdout
