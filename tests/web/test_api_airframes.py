"""Airframes over REST on simulated flights: baselines refused with a reason, renames, merges, failed jobs,
missing things, and the OpenAPI document."""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.web.api_support import problem, run_jobs, upload
from tests.web.conftest import Server

SHORT = {"duration_s": 49.0, "imu_rate_hz": 25}  # 12 s of hover: a flight, but too little for a baseline


def _flight(client: httpx.Client, server: Server, path: Path, airframe: str | None = None,
            run: bool = True) -> dict[str, Any]:
    """Upload a flight (and run its job): its log as GET /logs/{id} gives it."""
    answer = upload(client, path, name=path.name, airframe=airframe)
    assert answer.status_code == 202, answer.text
    if run:
        run_jobs(server)
    body: dict[str, Any] = client.get(f"/api/v1/logs/{answer.json()['id']}").json()
    return body


@pytest.fixture
def two_drones(server: Server, sim_log: Callable[..., Path]) -> Iterator[tuple[httpx.Client, dict[str, Any],
                                                                                 dict[str, Any]]]:
    """A maintainer's client and one processed flight of each of two simulated drones."""
    with server.client(server.token("maintainer")) as client:
        one = _flight(client, server, sim_log(airframe=1, **SHORT))
        two = _flight(client, server, sim_log(airframe=2, **SHORT))
        assert None not in (one["airframe_id"], two["airframe_id"])
        assert one["airframe_id"] != two["airframe_id"]
        yield client, one, two


def test_a_baseline_with_too_little_hover_is_422_and_changes_nothing(server: Server, two_drones: Any) -> None:
    client, one, _ = two_drones
    detail = problem(client.post(f"/api/v1/airframes/{one['airframe_id']}/baselines",
                                 json={"log_ids": [one["id"]], "note": ""}), 422)
    assert "hover" in detail
    history = client.get(f"/api/v1/airframes/{one['airframe_id']}/history").json()
    assert history["baselines"] == [] and [f["status"] for f in history["flights"]] == ["done"]


def test_a_baseline_of_unknown_or_foreign_flights_is_refused(server: Server, two_drones: Any) -> None:
    client, one, two = two_drones
    url = f"/api/v1/airframes/{one['airframe_id']}/baselines"
    assert "not a flight of" in problem(client.post(url, json={"log_ids": [two["id"]]}), 400)
    assert "no log 999" in problem(client.post(url, json={"log_ids": [one["id"], 999]}), 404)
    assert "no airframe" in problem(client.post("/api/v1/airframes/999/baselines",
                                                json={"log_ids": [one["id"]]}), 404)
    assert "log_ids" in problem(client.post(url, json={"log_ids": []}), 422)
    assert "log_ids" in problem(client.post(url, json={"note": "x"}), 422)
    assert "note" in problem(client.post(url, json={"log_ids": [one["id"]], "note": "n" * 501}), 400)
    with server.client(server.token("viewer")) as viewer:
        problem(viewer.post(url, json={"log_ids": [one["id"]]}), 403)


def test_rename_an_airframe(server: Server, two_drones: Any) -> None:
    client, one, two = two_drones
    renamed = client.patch(f"/api/v1/airframes/{one['airframe_id']}", json={"name": "Quad 7"})
    assert renamed.status_code == 200 and renamed.json()["name"] == "Quad 7"
    assert client.get(f"/api/v1/airframes/{one['airframe_id']}").json()["name"] == "Quad 7"
    assert "already" in problem(client.patch(f"/api/v1/airframes/{two['airframe_id']}",
                                             json={"name": "Quad 7"}), 409)
    assert "airframe name" in problem(client.patch(f"/api/v1/airframes/{two['airframe_id']}",
                                                   json={"name": "<b>x</b>"}), 400)
    problem(client.patch("/api/v1/airframes/999", json={"name": "Quad 8"}), 404)
    problem(client.patch(f"/api/v1/airframes/{two['airframe_id']}", json={"title": "Quad 8"}), 422)


def test_merge_an_airframe_named_at_upload_into_the_drone_it_is(server: Server, two_drones: Any,
                                                                 sim_log: Callable[..., Path]) -> None:
    client, one, two = two_drones
    spare = _flight(client, server, sim_log(airframe=1, seed=5, **SHORT), airframe="spare", run=False)
    keep, drop = one["airframe_id"], spare["airframe_id"]
    merged = client.post(f"/api/v1/airframes/{keep}/merge", json={"from_id": drop})
    assert merged.status_code == 200, merged.text
    assert merged.json()["id"] == keep and merged.json()["flights"] == 2
    assert client.get(f"/api/v1/logs/{spare['id']}").json()["airframe_id"] == keep
    assert "no airframe" in problem(client.get(f"/api/v1/airframes/{drop}"), 404)
    assert "boards" in problem(client.post(f"/api/v1/airframes/{keep}/merge",
                                           json={"from_id": two["airframe_id"]}), 409)
    assert "itself" in problem(client.post(f"/api/v1/airframes/{keep}/merge", json={"from_id": keep}), 400)
    problem(client.post(f"/api/v1/airframes/{keep}/merge", json={"from_id": 999}), 404)


def test_a_log_that_cannot_be_read_shows_why(server: Server) -> None:
    # opens like DataFlash, so it is kept; the worker then finds no data in it
    fmt = (b"\xa3\x95\x80\x80\x59FMT\0" + b"BBnNZ".ljust(16, b"\0")
           + b"Type,Length,Name,Format,Columns".ljust(64, b"\0"))
    with server.client(server.token("maintainer")) as client:
        answer = upload(client, fmt * 2 + b"\xff" * 500, name="broken.bin")
        assert answer.status_code == 202
        run_jobs(server)
        log = client.get(f"/api/v1/logs/{answer.json()['id']}").json()
    assert log["status"] == "failed" and log["analysis"] is None
    assert isinstance(log["error"], str) and log["error"]


def test_missing_things_are_404_with_a_reason(server: Server, two_drones: Any) -> None:
    client, one, _ = two_drones
    assert "no log 999" in problem(client.get("/api/v1/logs/999"), 404)
    problem(client.get("/api/v1/logs/999/file"), 404)
    problem(client.get("/api/v1/logs/999/snowflakes/x.png"), 404)
    assert "snowflake" in problem(client.get(f"/api/v1/logs/{one['id']}/snowflakes/x.png"), 404)
    assert "axis" in problem(client.get(f"/api/v1/logs/{one['id']}/snowflakes/w.png"), 422)
    problem(client.get("/api/v1/airframes/999"), 404)
    problem(client.get("/api/v1/airframes/999/history"), 404)
    assert "id" in problem(client.get("/api/v1/logs/abc"), 422)
    problem(client.get("/api/v1/nothing-here"), 404)


def test_the_openapi_document_describes_the_api(server: Server) -> None:
    with server.client(server.token("viewer")) as client:
        spec = client.get("/openapi.json").json()
    paths = spec["paths"]
    assert {"/api/v1/logs", "/api/v1/logs/raw", "/api/v1/logs/{log_id}",
            "/api/v1/logs/{log_id}/snowflakes/{axis}.png",
            "/api/v1/logs/{log_id}/file", "/api/v1/airframes", "/api/v1/airframes/{airframe_id}",
            "/api/v1/airframes/{airframe_id}/history", "/api/v1/airframes/{airframe_id}/baselines",
            "/api/v1/airframes/{airframe_id}/baselines/{baseline_id}",
            "/api/v1/airframes/{airframe_id}/merge", "/api/v1/tokens", "/api/v1/tokens/{token_id}",
            "/api/v1/users"} <= set(paths)
    upload_op = paths["/api/v1/logs"]["post"]
    assert {"200", "202", "400", "401", "403", "413"} <= set(upload_op["responses"])
    assert upload_op["responses"]["413"]["content"]["application/json"]["schema"]["$ref"].endswith("/Problem")
    schemas = spec["components"]["schemas"]
    assert {"LogDetail", "FlightAnalysis", "AirframeOut", "AirframeHistoryOut", "BaselineOut"} <= set(schemas)
    assert schemas["AxisScore"]["properties"]["verdict"]["enum"] == ["healthy", "suspect", "fault"]


def test_every_field_of_the_log_and_analysis_shapes_is_described(server: Server) -> None:
    with server.client(server.token("viewer")) as client:
        schemas = client.get("/openapi.json").json()["components"]["schemas"]
    undescribed, seen = [], set()

    def walk(name: str) -> None:
        if name in seen:
            return
        seen.add(name)
        for field, spec in schemas[name].get("properties", {}).items():
            if not spec.get("description"):
                undescribed.append(f"{name}.{field}")
            for ref in re.findall(r'"#/components/schemas/(\w+)"', json.dumps(spec)):
                walk(ref)

    for shape in ("LogDetail", "Uploaded", "LogPage", "FlightAnalysis"):
        walk(shape)
    assert {"FlightAnalysis", "AxisScore", "SecondOpinion", "Signal", "LogRow"} <= seen
    assert undescribed == []
    threshold = schemas["AxisStats"]["properties"]["threshold"]["description"]
    assert "one group" in threshold and "axes.<axis>.threshold" in threshold  # why two thresholds differ
