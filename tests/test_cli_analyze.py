"""`propwatch analyze` as a user runs it: real flights against a real baseline, JSON shape, PNGs.

The verdicts of the shipped defaults on these flights are asserted in tests/analysis/test_propcut_verdicts.py.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from app.analysis.render import HEIGHT_PX, WIDTH_PX
from tests.conftest import realdata_path
from tests.test_cli_inspect import assert_unusable, propwatch

BASELINE = "propcut/good_prop_hover_1.BIN"
GOOD = "propcut/good_prop_hover_2.BIN"
CUT = "propcut/25_mm_cut_hover_1.BIN"
NO_HOVER = "parser/erlebrain_APM_22.BIN"  # flies in STABILIZE only
AXES = {"x", "y", "z"}
FLIGHT_KEYS = {"file", "status", "error", "hover_windows", "axes", "verdict", "reason", "evidence",
               "second_opinion", "suspect_rotor"}
SIGNALS = ["motor_outputs", "rotor_line", "vibe", "accel_level"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def photo(tmp_path: Path) -> Path:
    path = tmp_path / "photo.bin"  # the name says log, the bytes say image
    path.write_bytes(PNG_MAGIC + bytes(range(256)) * 8)
    return path


def _is_number(value: Any) -> bool:
    return isinstance(value, float) or (isinstance(value, int) and not isinstance(value, bool))


def test_json_document_has_the_contract_shape(photo: Path, tmp_path: Path) -> None:
    flights = [realdata_path(GOOD), realdata_path(CUT), photo, realdata_path(NO_HOVER)]
    run = propwatch("analyze", *flights, "--baseline", realdata_path(BASELINE), "--json", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
    report = json.loads(run.stdout)
    assert set(report) == {"engine", "baseline", "flights"}

    engine = report["engine"]
    assert set(engine) == {"version", "mode", "lag", "delta_deg", "arms", "image_px"}
    assert isinstance(engine["version"], str) and engine["mode"] in {"paper", "baseline"}
    assert (engine["lag"], engine["delta_deg"], engine["arms"]) == (2, 35.0, 6)
    assert isinstance(engine["delta_deg"], float) and isinstance(engine["image_px"], int)

    base = report["baseline"]
    assert set(base) == {"files", "axes", "strength"} and base["files"] == ["good_prop_hover_1.BIN"]
    strength = base["strength"]
    assert strength["flights"] == 1 and strength["thin"] is True and "add two more" in strength["advice"]
    assert strength["between_flight_measured"] is None and set(strength["between_flight_std"]) == AXES
    assert set(base["axes"]) == AXES
    for stats in base["axes"].values():
        assert set(stats) == {"healthy_mean", "healthy_std", "threshold"}
        assert all(_is_number(v) for v in stats.values())
        assert stats["healthy_std"] > 0

    assert [f["file"] for f in report["flights"]] == [p.name for p in flights]
    assert [f["status"] for f in report["flights"]] == ["ok", "ok", "unreadable", "no_hover"]
    for flight in report["flights"]:
        assert set(flight) == FLIGHT_KEYS
        assert flight["verdict"] in {"healthy", "suspect", "fault", "unknown"}
        for w in flight["hover_windows"]:
            assert set(w) == {"start_s", "end_s"} and 0 <= w["start_s"] < w["end_s"]
    for flight in report["flights"][:2]:
        assert flight["error"] is None and flight["verdict"] != "unknown" and flight["hover_windows"]
        assert set(flight["axes"]) == AXES
        for score in flight["axes"].values():
            assert set(score) == {"similarity", "threshold", "verdict"}
            assert _is_number(score["similarity"]) and 0.0 <= score["similarity"] <= 1.0
            assert _is_number(score["threshold"])
            assert score["verdict"] in {"healthy", "suspect", "fault"}
        evidence = flight["evidence"]
        assert set(evidence) == {"steady_s", "windows", "segments", "used_s", "needed_s"}
        assert evidence["used_s"] >= evidence["needed_s"] == pytest.approx(16.0, abs=0.2)
        assert evidence["windows"] == 1
        second = flight["second_opinion"]
        assert [s["name"] for s in second["signals"]] == SIGNALS
        for signal in second["signals"]:
            assert signal["says"] in {"damage", "healthy", "no_data"} and signal["text"]
        assert "second opinion" in flight["reason"]
    cut = report["flights"][1]
    motors = cut["second_opinion"]["signals"][0]
    assert motors["says"] == "damage" and cut["second_opinion"]["suspect_rotor"] == 1
    assert cut["suspect_rotor"] == (1 if cut["verdict"] in {"suspect", "fault"} else None)
    unreadable, no_hover = report["flights"][2:]
    assert unreadable == {
        "file": "photo.bin", "status": "unreadable", "error": "not a flight log: the file is a PNG image",
        "hover_windows": [], "axes": {}, "verdict": "unknown",
        "reason": "not a flight log: the file is a PNG image",
        "evidence": None, "second_opinion": None, "suspect_rotor": None,
    }
    assert no_hover["error"] is None and no_hover["axes"] == {} and no_hover["verdict"] == "unknown"
    assert no_hover["reason"].startswith("no steady flight found")


def test_text_report_has_one_line_per_flight(photo: Path) -> None:
    run = propwatch("analyze", realdata_path(GOOD), photo, "--baseline", realdata_path(BASELINE),
                    "--mode", "paper")
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0] == "baseline good_prop_hover_1.BIN (mode paper, engine " + lines[0].rsplit(" ", 1)[1]
    good, bad = lines[-2:]
    assert good.split()[0] in {"healthy", "suspect", "fault"} and "good_prop_hover_2.BIN" in good
    assert all(f" {axis} 0." in good for axis in AXES)
    assert bad.split()[:2] == ["unknown", "photo.bin"] and "unreadable: not a flight log" in bad


def test_mode_is_recorded_in_the_engine() -> None:
    for mode in ("paper", "baseline"):
        run = propwatch("analyze", realdata_path(GOOD), "--baseline", realdata_path(BASELINE),
                        "--mode", mode, "--json")
        assert run.returncode == 0, run.stderr
        assert json.loads(run.stdout)["engine"]["mode"] == mode


def test_unreadable_baseline_is_unusable(photo: Path) -> None:
    run = propwatch("analyze", realdata_path(GOOD), "--baseline", realdata_path(BASELINE),
                    "--baseline", photo, "--json")
    assert_unusable(run, "baseline photo.bin: not a flight log")


def test_baseline_without_hover_is_unusable() -> None:
    run = propwatch("analyze", realdata_path(GOOD), "--baseline", realdata_path(NO_HOVER))
    assert_unusable(run, "no hover segment")


def test_png_dir_gets_the_snowflakes_of_every_scored_flight(photo: Path, tmp_path: Path) -> None:
    out = tmp_path / "png"
    run = propwatch("analyze", realdata_path(GOOD), photo, realdata_path(NO_HOVER),
                    "--baseline", realdata_path(BASELINE), "--png-dir", out)
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in out.iterdir()) == [f"good_prop_hover_2_{a}.png" for a in sorted(AXES)]
    for path in out.iterdir():
        image = cv2.imdecode(np.frombuffer(path.read_bytes(), np.uint8), cv2.IMREAD_COLOR)
        assert image is not None and image.shape == (HEIGHT_PX, WIDTH_PX, 3)


@pytest.mark.parametrize(
    "args",
    [
        ["analyze", "x.bin"],
        ["analyze", "--baseline", "b.bin"],
        ["analyze", "x.bin", "--baseline", "b.bin", "--mode", "fancy"],
    ],
)
def test_usage_errors_exit_2(args: list[str]) -> None:
    run = propwatch(*args)
    assert run.returncode == 2 and run.stdout == "" and "usage: propwatch" in run.stderr
