"""`propwatch simulate` and `propwatch simulate-fleet`: exit codes, the one-line summary, the files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.cli import main
from app.logs import read_log


def test_simulate_writes_the_log_and_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "flight.bin"
    code = main(["simulate", str(out), "--imbalance", "6", "--rotor", "3", "--seed", "2", "--duration", "50",
                 "--imu-rate", "100", "--start", "2025-01-02T03:04:05Z", "--batch"])
    printed = capsys.readouterr()
    assert code == 0 and printed.err == ""
    assert printed.out.count("\n") == 1 and printed.out.startswith(f"{out}: ")
    assert "rotor 3 +6 g*mm" in printed.out
    log = read_log(out)
    assert {s.source for s in log.accel} == {"IMU", "ISBD"}
    assert round(next(s for s in log.accel if s.source == "IMU").rate_hz) == 100
    assert log.utc_start is not None and log.utc_start.year == 2025


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--duration", "20"], "too short"), (["--rotor", "5"], "motors 1..4"), (["--imbalance", "-1"], ">= 0"),
     (["--mass", "6"], "to hover"), (["--imbalance", "5000"], "16 g"),
     (["--model", "paper", "--frame", "hexa"], "the paper's quad")],
)
def test_unusable_settings_exit_1_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                args: list[str], message: str) -> None:
    assert main(["simulate", str(tmp_path / "x.bin"), *args]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("propwatch: ") and message in err


def test_unwritable_output_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", str(tmp_path / "missing" / "x.bin"), "--duration", "50"]) == 1
    assert "cannot write" in capsys.readouterr().err


@pytest.mark.parametrize("args", [["--model", "matlab"], ["--imu-rate", "300"], ["--start", "yesterday"]])
def test_usage_errors_exit_2(tmp_path: Path, args: list[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["simulate", str(tmp_path / "x.bin"), *args])
    assert exc.value.code == 2


def test_simulate_fleet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "fleet"
    assert main(["simulate-fleet", str(folder), "--airframes", "2", "--flights", "2", "--seed", "1",
                 "--duration", "60"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1 and "4 flights of 2 airframes" in out
    truth = json.loads((folder / "truth.json").read_text())
    assert [f["label"] for f in truth["flights"]] == ["healthy", "healthy", "healthy", "damaged"]
    with pytest.raises(SystemExit) as exc:
        main(["simulate-fleet", str(folder), "--flights", "2"])
    assert exc.value.code == 2
