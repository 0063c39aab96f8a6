"""A simulated fleet: airframes of their own, flights spread over weeks, and truth.json labels that match
what the logs hold."""

from __future__ import annotations

import json
from datetime import datetime
from pathlib import Path
from typing import Any

import pytest

from app.logs import read_log
from app.sim.fleet import CHIPPED, HEALTHY, SWAPPED, simulate_fleet


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    folder = tmp_path_factory.mktemp("fleet")
    simulate_fleet(folder, airframes=4, flights=4, seed=9, duration_s=65.0)
    return folder, json.loads((folder / "truth.json").read_text())


def test_every_flight_is_written_and_labelled(fleet: tuple[Path, dict[str, Any]]) -> None:
    folder, truth = fleet
    assert sorted(p.name for p in folder.glob("*.bin")) == sorted(f["file"] for f in truth["flights"])
    assert len(truth["flights"]) == 16 and truth["imbalance_unit"] == "g*mm"
    assert [a["scenario"] for a in truth["airframes"]] == [HEALTHY, CHIPPED, SWAPPED, HEALTHY]
    assert len({a["board_id"] for a in truth["airframes"]}) == 4
    assert [a["sysid"] for a in truth["airframes"]] == [1, 2, 3, 4]


def test_scenarios(fleet: tuple[Path, dict[str, Any]]) -> None:
    _, truth = fleet
    by_airframe: dict[str, list[dict[str, Any]]] = {}
    for flight in truth["flights"]:
        by_airframe.setdefault(flight["airframe"], []).append(flight)
    healthy, chipped, swapped, other = by_airframe.values()
    for flights in (healthy, swapped, other):
        assert {f["label"] for f in flights} == {"healthy"} and {f["rotor"] for f in flights} == {None}
    labels = [f["label"] for f in chipped]
    assert labels == ["healthy", "healthy", "damaged", "damaged"]  # chipped at flight k = M / 2
    assert 0 < chipped[2]["imbalance_gmm"] < chipped[3]["imbalance_gmm"]  # and it gets worse
    assert chipped[2]["rotor"] == chipped[3]["rotor"] and chipped[2]["notes"]
    assert [bool(f["notes"]) for f in swapped] == [False, False, True, False]
    props = [f["prop_imbalance_gmm"] for f in swapped]
    assert props[0] == props[1] != props[2] == props[3]
    for flights in by_airframe.values():
        starts = [datetime.fromisoformat(f["start_utc"]) for f in flights]
        assert all(1 <= (b - a).days <= 5 for a, b in zip(starts, starts[1:], strict=False))


def test_logs_carry_the_identity_the_truth_names(fleet: tuple[Path, dict[str, Any]]) -> None:
    folder, truth = fleet
    for flight in truth["flights"][3::4]:
        log = read_log(folder / flight["file"])
        assert log.identity.board_id == flight["board_id"] and log.identity.sysid == flight["sysid"]
        assert log.utc_start is not None
        assert abs((log.utc_start - datetime.fromisoformat(flight["start_utc"])).total_seconds()) < 0.2
