"""The whole way by REST with a token, on SQLite and PostgreSQL: upload real (and simulated) flights, run
the jobs, set a baseline, and read the verdicts, what they rest on, snowflakes and history back."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import httpx
import numpy as np
import pytest

from app.db.engine import session_scope
from app.services import audit, baselines
from app.store import features_key
from tests.conftest import realdata_path
from tests.web.api_support import PNG_MAGIC, problem, run_jobs, upload
from tests.web.conftest import Server

BOARD = "001A002F3039511333333539"  # the flight controller of every propcut flight
ENGINE_KEYS = {"version", "mode", "lag", "delta_deg", "arms", "image_px"}
FLIGHT_KEYS = {"engine", "baseline", "file", "status", "error", "hover_windows", "axes", "verdict", "reason",
               "evidence", "second_opinion", "suspect_rotor"}
BASELINE_KEYS = {"id", "files", "log_ids", "note", "axes", "strength"}
EVIDENCE_KEYS = {"steady_s", "windows", "segments", "used_s", "needed_s"}
STRENGTH_KEYS = {"flights", "thin", "between_flight_std", "between_flight_measured", "advice"}
SIGNALS = ["motor_outputs", "rotor_line", "vibe", "accel_level"]


def _log(client: httpx.Client, log_id: int) -> dict[str, Any]:
    answer = client.get(f"/api/v1/logs/{log_id}")
    assert answer.status_code == 200, answer.text
    body: dict[str, Any] = answer.json()
    return body


def _snowflake(client: httpx.Client, log_id: int, axis: str) -> np.ndarray:
    answer = client.get(f"/api/v1/logs/{log_id}/snowflakes/{axis}.png")
    assert answer.status_code == 200, answer.text
    assert answer.headers["content-type"] == "image/png" and answer.content.startswith(PNG_MAGIC)
    image = cv2.imdecode(np.frombuffer(answer.content, np.uint8), cv2.IMREAD_UNCHANGED)
    assert image is not None
    return image


def check_evidence(evidence: dict[str, Any], scored: bool) -> None:
    """The steady flight a score rests on: enough of it exactly when the flight was scored."""
    assert set(evidence) == EVIDENCE_KEYS
    assert all(isinstance(evidence[k], int) for k in ("windows", "segments"))
    assert evidence["windows"] >= 1 and evidence["segments"] >= 0
    assert 0 <= evidence["used_s"] <= evidence["steady_s"] + 1e-9 and evidence["needed_s"] > 0
    assert (evidence["used_s"] >= evidence["needed_s"]) == scored


def check_second_opinion(analysis: dict[str, Any]) -> None:
    """Three signals, each saying damage, healthy or no data with a text; a rotor only for a damage
    verdict, and then the one the second opinion names."""
    second = analysis["second_opinion"]
    assert set(second) == {"signals", "suspect_rotor", "rotor_text"}
    assert [s["name"] for s in second["signals"]] == SIGNALS
    for signal in second["signals"]:
        assert set(signal) == {"name", "value", "baseline", "says", "text"}
        assert signal["says"] in {"damage", "healthy", "no_data"} and signal["text"]
        numbers = (signal["value"], signal["baseline"])
        if signal["says"] == "no_data":
            assert numbers == (None, None)
        else:
            assert all(isinstance(n, float) for n in numbers)
    assert isinstance(second["rotor_text"], str) and second["rotor_text"]
    assert second["suspect_rotor"] is None or second["suspect_rotor"] >= 1
    damaged = analysis["verdict"] in {"suspect", "fault"}
    assert analysis["suspect_rotor"] == (second["suspect_rotor"] if damaged else None)


def check_strength(strength: dict[str, Any], flights: int) -> None:
    assert set(strength) == STRENGTH_KEYS and strength["flights"] == flights
    assert set(strength["between_flight_std"]) == {"x", "y", "z"}
    assert all(v > 0 for v in strength["between_flight_std"].values())
    measured = strength["between_flight_measured"]
    assert measured is None or set(measured) == {"x", "y", "z"}
    assert strength["thin"] == (flights < 3)
    assert (strength["advice"] is not None) == strength["thin"]


@pytest.mark.realdata
def test_upload_score_set_a_baseline_and_read_the_history(any_server: Server) -> None:
    good, cut = realdata_path("propcut/good_prop_hover_2.BIN"), realdata_path("propcut/25_mm_cut_hover_1.BIN")
    with any_server.client(any_server.token("maintainer", name="fleet-ci")) as client:
        ids = [upload(client, path, name=path.name) for path in (good, cut)]
        assert [a.status_code for a in ids] == [202, 202]
        good_id, cut_id = (a.json()["id"] for a in ids)
        assert run_jobs(any_server) == 2

        # scored without a baseline: done, but no verdict yet
        first = _log(client, cut_id)
        airframe_id = first["airframe_id"]
        assert first["status"] == "done" and airframe_id is not None
        assert _log(client, good_id)["airframe_id"] == airframe_id  # one board, one airframe
        assert first["analysis"]["verdict"] == "unknown" and first["analysis"]["baseline"] is None
        assert set(first["analysis"]) == FLIGHT_KEYS  # not scored: nothing more to say of it
        assert [first["analysis"][k] for k in ("second_opinion", "suspect_rotor")] == [None] * 2
        assert first["analysis"]["evidence"]["used_s"] >= first["analysis"]["evidence"]["needed_s"]
        assert first["analysis"]["hover_windows"]  # what a maintainer judges a baseline flight by
        assert "baseline" in first["analysis"]["reason"]
        problem(client.get(f"/api/v1/logs/{cut_id}/snowflakes/z.png"), 404)

        made = client.post(f"/api/v1/airframes/{airframe_id}/baselines",
                           json={"log_ids": [good_id], "note": "new props, balanced"})
        assert made.status_code == 201, made.text
        baseline = made.json()
        assert baseline["active"] and baseline["log_ids"] == [good_id]
        assert baseline["created_by"] == "token:fleet-ci" and baseline["note"] == "new props, balanced"
        assert set(baseline["axes"]) == {"x", "y", "z"}
        assert all(0 < a["threshold"] < 1 for a in baseline["axes"].values())
        check_strength(baseline["strength"], flights=1)
        assert "add two more healthy flights" in baseline["strength"]["advice"]
        assert _log(client, cut_id)["status"] == "queued"  # every flight of the airframe is scored again
        assert _log(client, cut_id)["analysis"] is None
        assert run_jobs(any_server) == 2

        log = _log(client, cut_id)
        assert log["status"] == "done" and log["error"] is None
        assert log["url"] == f"{any_server.url}/flights/{cut_id}"
        analysis = log["analysis"]
        assert set(analysis) == FLIGHT_KEYS and set(analysis["engine"]) == ENGINE_KEYS
        check_evidence(analysis["evidence"], scored=True)
        check_second_opinion(analysis)
        assert set(analysis["baseline"]) == BASELINE_KEYS
        assert analysis["baseline"]["strength"] == baseline["strength"]
        assert analysis["status"] == "ok" and analysis["file"] == cut.name and analysis["hover_windows"]
        assert analysis["verdict"] in {"suspect", "fault"}, analysis["reason"]
        assert set(analysis["axes"]) == {"x", "y", "z"}
        for score in analysis["axes"].values():
            assert set(score) == {"similarity", "threshold", "verdict"}
            assert 0 <= score["similarity"] <= 1 and score["verdict"] in {"healthy", "suspect", "fault"}
        assert analysis["baseline"]["id"] == baseline["id"]
        assert analysis["baseline"]["files"] == [good.name]
        assert analysis["baseline"]["axes"] == baseline["axes"]
        shapes = {_snowflake(client, cut_id, axis).shape for axis in "xyz"}
        assert len(shapes) == 1 and min(next(iter(shapes))[:2]) >= 100

        history = client.get(f"/api/v1/airframes/{airframe_id}/history").json()
        assert {f["id"] for f in history["flights"]} == {good_id, cut_id}
        times = [f["time"] for f in history["flights"]]
        assert times == sorted(times, reverse=True)  # newest first
        flight = next(f for f in history["flights"] if f["id"] == cut_id)
        assert flight["verdict"] == analysis["verdict"] and flight["status"] == "done"
        assert flight["axes"] == {a: {"similarity": s["similarity"], "threshold": s["threshold"]}
                                  for a, s in analysis["axes"].items()}
        assert [(b["id"], b["active"], b["log_ids"], b["created_by"]) for b in history["baselines"]] == [
            (baseline["id"], True, [good_id], "token:fleet-ci")]
        assert history["airframe"]["board_id"] == BOARD and history["airframe"]["has_baseline"]

        # another healthy flight of the same drone, flown later, is no fault
        other = upload(client, realdata_path("propcut/good_prop_hover_1.BIN"), name="good_prop_hover_1.BIN")
        assert other.status_code == 202
        assert run_jobs(any_server) == 1
        healthy = _log(client, other.json()["id"])
        assert healthy["airframe_id"] == airframe_id
        assert healthy["analysis"]["verdict"] in {"healthy", "suspect"}, healthy["analysis"]["reason"]

        fleet = client.get("/api/v1/airframes").json()
        assert [(a["id"], a["flights"], a["has_baseline"], a["board_id"]) for a in fleet] == [
            (airframe_id, 3, True, BOARD)]
        assert fleet[0]["last_flight_at"] is not None and fleet[0]["frame"] and fleet[0]["firmware"]


@pytest.mark.realdata
def test_a_baseline_is_set_while_a_worker_commits(server: Server, monkeypatch: pytest.MonkeyPatch) -> None:
    # SQLite: a request that read, then writes after another connection committed, would fail at once
    build = baselines.from_kept

    def meanwhile(*args: Any, **kwargs: Any) -> Any:
        with session_scope(server.factory) as other:
            audit.record(session=other, actor="worker", action="analyze", target="log 1")
        return build(*args, **kwargs)

    monkeypatch.setattr(baselines, "from_kept", meanwhile)
    with server.client(server.token("maintainer")) as client:
        good = upload(client, realdata_path("propcut/good_prop_hover_2.BIN")).json()["id"]
        run_jobs(server)
        airframe_id = _log(client, good)["airframe_id"]
        answer = client.post(f"/api/v1/airframes/{airframe_id}/baselines", json={"log_ids": [good]})
    assert answer.status_code == 201, answer.text


def test_a_simulated_flight_tells_what_its_verdict_rests_on(any_server: Server,
                                                            sim_log: Callable[..., Path]) -> None:
    # simulated logs of one airframe (one board): a healthy baseline flight, a flight with an imbalanced
    # rotor, and one too short to judge; no real data needed
    healthy, imbalanced = sim_log(), sim_log(seed=3, imbalance_gmm=80.0, rotor=3)
    short = sim_log(seed=4, duration_s=49.0)
    with any_server.client(any_server.token("maintainer")) as client:
        good_id, bad_id, short_id = (upload(client, p, name=n).json()["id"] for p, n in
                                     ((healthy, "healthy.bin"), (imbalanced, "imbalanced.bin"),
                                      (short, "short.bin")))
        assert run_jobs(any_server) == 3
        airframe_id = _log(client, good_id)["airframe_id"]
        assert {_log(client, i)["airframe_id"] for i in (bad_id, short_id)} == {airframe_id}
        made = client.post(f"/api/v1/airframes/{airframe_id}/baselines", json={"log_ids": [good_id]})
        assert made.status_code == 201, made.text
        check_strength(made.json()["strength"], flights=1)
        assert run_jobs(any_server) == 3

        scored = _log(client, bad_id)["analysis"]
        assert set(scored) == FLIGHT_KEYS and scored["status"] == "ok"
        check_evidence(scored["evidence"], scored=True)
        assert scored["evidence"]["windows"] == 1 and scored["evidence"]["used_s"] >= 60
        check_second_opinion(scored)
        assert scored["verdict"] == "suspect"  # a fault by the numbers: a 1-flight baseline cannot confirm it
        # the simulator drives its motors evenly: no motor stands out, so none is named
        assert scored["suspect_rotor"] is None
        assert "no motor stands out" in scored["second_opinion"]["rotor_text"]
        assert set(scored["baseline"]) == BASELINE_KEYS
        check_strength(scored["baseline"]["strength"], flights=1)
        assert scored["baseline"]["strength"] == made.json()["strength"]

        unknown = _log(client, short_id)["analysis"]
        assert (unknown["status"], unknown["verdict"], unknown["axes"]) == ("no_hover", "unknown", {})
        check_evidence(unknown["evidence"], scored=False)  # why there is no verdict: too little of it
        assert f"a verdict needs {unknown['evidence']['needed_s']:.0f} s" in unknown["reason"]
        assert unknown["second_opinion"] is None and unknown["suspect_rotor"] is None


def test_a_baseline_whose_features_are_gone_is_built_by_a_worker_and_followed_until_ready(
        any_server: Server, sim_log: Callable[..., Path]) -> None:
    with any_server.client(any_server.token("maintainer")) as client:
        good = upload(client, sim_log(), name="healthy.bin").json()["id"]
        assert run_jobs(any_server) == 1
        airframe_id = _log(client, good)["airframe_id"]
        (any_server.settings.data_dir / features_key(good)).unlink()  # e.g. analysed by an older release
        made = client.post(f"/api/v1/airframes/{airframe_id}/baselines", json={"log_ids": [good]})
        assert made.status_code == 202, made.text
        building = made.json()
        assert (building["state"], building["active"], building["axes"], building["error"]) == (
            "building", False, {}, None)
        url = f"/api/v1/airframes/{airframe_id}/baselines/{building['id']}"
        assert client.get(url).json() == building
        page = client.get(f"/airframes/{airframe_id}")
        assert page.status_code == 200
        assert f"Baseline {building['id']} is being built" in page.text
        assert '<meta name="reload-after-s"' in page.text  # until it is built
        assert _log(client, good)["status"] == "done"  # the flight's own status is untouched by the build

        assert run_jobs(any_server) == 2  # the build, then the flight scored against it
        ready = client.get(url).json()
        assert (ready["state"], ready["active"], set(ready["axes"])) == ("ready", True, {"x", "y", "z"})
        check_strength(ready["strength"], flights=1)
        history = client.get(f"/api/v1/airframes/{airframe_id}/history").json()
        assert [(b["id"], b["state"], b["active"]) for b in history["baselines"]] == [
            (building["id"], "ready", True)]
        assert _log(client, good)["analysis"]["baseline"]["id"] == building["id"]
        assert '<meta name="reload-after-s"' not in client.get(f"/airframes/{airframe_id}").text
        assert problem(client.get(f"/api/v1/airframes/{airframe_id + 1}/baselines/{building['id']}"), 404)
