"""The maintenance log over HTTP: the API (checked fields, keyset pages, roles) and the airframe page's
form, list, chart marks and the call for a new baseline after a propeller change."""

from __future__ import annotations

import json
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from pathlib import Path

from tests.web.api_support import problem, run_jobs, upload
from tests.web.conftest import Server
from tests.web.pages_support import Browsers, csrf_of, logged_in, one, soup, text


def _airframe(server: Server, sim_log: Callable[..., Path]) -> int:
    with server.client(server.token("maintainer")) as client:
        log_id = upload(client, sim_log(), "one.bin").json()["id"]
        run_jobs(server)
        return int(client.get(f"/api/v1/logs/{log_id}").json()["airframe_id"])


def test_the_api_keeps_events_checked_and_pages_through_them(any_server: Server,
                                                             sim_log: Callable[..., Path]) -> None:
    airframe = _airframe(any_server, sim_log)
    url = f"/api/v1/airframes/{airframe}/events"
    with any_server.client(any_server.token("maintainer")) as crew:
        made = crew.post(url, json={"kind": "motor", "rotor": 2, "note": "new motor 2",
                                    "done_at": "2026-01-06T10:00:00Z"})
        assert made.status_code == 201, made.text
        event = made.json()
        assert (event["kind"], event["rotor"], event["created_by"]) == ("motor", 2, "token:maintainer-token")
        assert event["text"] == "motor changed on motor 2 on 2026-01-06"
        assert event["retired_baseline_id"] is None  # there was no baseline to retire
        problem(crew.post(url, json={"kind": "repainted"}), 422)
        problem(crew.post(url, json={"kind": "motor", "rotor": 0}), 422)
        future = (datetime.now(UTC) + timedelta(days=2)).isoformat()
        assert "future" in problem(crew.post(url, json={"kind": "other", "done_at": future}), 400)
        problem(crew.post("/api/v1/airframes/999/events", json={"kind": "other"}), 404)
        for n in range(4):
            assert crew.post(url, json={"kind": "inspection", "note": f"check {n}"}).status_code == 201
        seen, cursor = [], None
        while True:
            page = crew.get(url, params={"limit": 2, **({"before": cursor} if cursor else {})}).json()
            seen += [e["id"] for e in page["events"]]
            cursor = page["next"]
            if cursor is None:
                break
        assert len(seen) == 5 and seen == sorted(seen, reverse=True)  # complete, no duplicates
    with any_server.client(any_server.token("viewer")) as viewer:
        assert len(viewer.get(url).json()["events"]) == 5
        assert "maintainer" in problem(viewer.post(url, json={"kind": "other"}), 403)


def test_the_airframe_page_records_a_propeller_change_and_asks_for_a_new_baseline(
        server: Server, browsers: Browsers, sim_log: Callable[..., Path]) -> None:
    crew = logged_in(server, browsers, "maintainer")
    with server.client(server.token("maintainer")) as client:
        first = upload(client, sim_log(), "first.bin").json()["id"]
        run_jobs(server)
        airframe = int(client.get(f"/api/v1/logs/{first}").json()["airframe_id"])
        made = client.post(f"/api/v1/airframes/{airframe}/baselines", json={"log_ids": [first]})
        assert made.status_code == 201
        run_jobs(server)
    page = soup(crew.get(f"/airframes/{airframe}"))
    assert "Nothing recorded yet." in text(page, "#maintenance") and not page.select("#new-baseline-needed")
    form = one(page, "#maintenance-form")
    answer = crew.post(str(form["action"]), data={"kind": "propeller", "rotor": "3", "note": "chipped tip",
                                                  "done_on": "", "csrf_token": csrf_of(form)})
    assert answer.status_code == 303
    after = soup(crew.get(answer.headers["location"]))
    flashed = text(after, ".flash-ok")
    assert flashed.startswith("recorded: propeller changed on motor 3 on ")
    assert "baseline 1 no longer applies: mark the next healthy flights as the new baseline" in flashed
    assert text(after, "#maintenance ul.events li").startswith("propeller changed on motor 3 on ")
    assert text(after, "#new-baseline-needed").startswith("New baseline needed. Propeller changed on motor 3")
    chart = json.loads(str(one(after, "#history-chart")["data-chart"]))
    assert [e["kind"] for e in chart["events"]] == ["propeller"]  # after the last flight: its right edge
    bad = crew.post(str(form["action"]), data={"kind": "motor", "rotor": "two", "csrf_token": csrf_of(form)})
    assert "the motor must be a number" in text(soup(crew.get(bad.headers["location"])), ".flash-error")
