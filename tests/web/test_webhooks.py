"""Webhooks against a real local HTTP receiver: a flight judged suspect and an analysis that fails for good
are POSTed, signed with the webhook's secret, sent again after the receiver fails twice, and shown in
the delivery log, which only admins may read; a healthy flight sends nothing."""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import threading
import time
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import pytest

from app.db.models import FlightLog
from app.services import webhooks
from app.worker import run_worker
from tests.conftest import realdata_path
from tests.web.api_support import problem, upload
from tests.web.conftest import Server
from tests.web.pages_support import Browsers, csrf_of, logged_in, one, soup, text

SECRET = "a-webhook-secret-of-some-length"
HEALTHY = "csv/quadcarbono_M1_Hnominal_corto_inertial.csv"
DAMAGED = "csv/quadcarbono_M1_Hasymm164_inertial.csv"


class _Receiver(BaseHTTPRequestHandler):
    """Answers the statuses in ``answers`` in turn (then 200) and keeps what it was sent."""

    answers: list[int] = []
    got: list[dict[str, Any]] = []

    def do_POST(self) -> None:  # noqa: N802 - http.server's name
        body = self.rfile.read(int(self.headers["content-length"]))
        self.got.append({"headers": dict(self.headers), "body": body})
        status = self.answers.pop(0) if self.answers else 200
        self.send_response(status)
        self.send_header("content-length", "0")
        self.end_headers()

    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture
def receiver() -> Iterator[str]:
    _Receiver.answers, _Receiver.got = [500, 503], []
    http = ThreadingHTTPServer(("127.0.0.1", 0), _Receiver)
    thread = threading.Thread(target=http.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{http.server_port}/hook"
    http.shutdown()
    http.server_close()
    thread.join(timeout=10)


def _work(server: Server, until: int, timeout_s: float = 20.0) -> None:
    """Run the jobs, then send deliveries as workers do (their retries 0.05 s apart) until the receiver
    has ``until`` requests."""
    fast = server.settings.model_copy(update={"webhook_retry_base_s": 0.05})
    run_worker(fast, name="hook-tests", idle_exit=True, factory=server.factory)
    deadline = time.monotonic() + timeout_s
    while len(_Receiver.got) < until and time.monotonic() < deadline:
        webhooks.deliver_due(factory=server.factory, settings=fast)
        time.sleep(0.05)


@pytest.mark.realdata
def test_a_suspect_flight_and_a_failed_analysis_reach_a_webhook_signed_and_retried(
        any_server: Server, receiver: str) -> None:
    admin, maintainer = any_server.token("admin"), any_server.token("maintainer")
    with any_server.client(admin) as client:
        made = client.post("/api/v1/webhooks", json={"name": "ci", "url": receiver, "secret": SECRET})
        assert made.status_code == 201, made.text
        hook = made.json()
        assert hook["airframe_id"] is None and "secret" not in hook
        problem(client.post("/api/v1/webhooks", json={"url": "ftp://x", "secret": SECRET}), 400)
        problem(client.post("/api/v1/webhooks", json={"url": receiver, "secret": "short"}), 422)
        problem(client.post("/api/v1/webhooks", json={"url": receiver, "secret": SECRET,
                                                        "airframe_id": 999}), 404)
    with any_server.client(maintainer) as client:
        base = upload(client, realdata_path(HEALTHY), name="healthy.csv", airframe="csv quad").json()
        _work(any_server, until=0)
        assert client.post(f"/api/v1/airframes/{base['airframe_id']}/baselines",
                           json={"log_ids": [base["id"]]}).status_code == 201
        _work(any_server, until=0)
        assert _Receiver.got == []  # the healthy flight, scored against itself: nothing to tell
        cut = upload(client, realdata_path(DAMAGED), name="cut.csv", airframe="csv quad").json()
        _work(any_server, until=3)
        assert client.get(f"/api/v1/logs/{cut['id']}").json()["analysis"]["verdict"] == "suspect"

    assert len(_Receiver.got) == 3  # 500, 503, then taken
    bodies = {r["body"] for r in _Receiver.got}
    assert len(bodies) == 1  # the same delivery each time
    sent = _Receiver.got[-1]
    body = sent["body"]
    expected = "sha256=" + hmac.new(SECRET.encode(), body, hashlib.sha256).hexdigest()
    assert hmac.compare_digest(sent["headers"]["X-Propwatch-Signature"], expected)
    assert sent["headers"]["X-Propwatch-Event"] == "verdict"
    event = json.loads(body)
    assert (event["event"], event["verdict"], event["log"]["id"]) == ("verdict", "suspect", cut["id"])
    assert event["delivery"] == int(sent["headers"]["X-Propwatch-Delivery"]) and event["reason"]

    with any_server.client(maintainer) as client:
        broken = upload(client, b"\xa3\x95\x80\x80" + os.urandom(4000), name="broken.bin").json()
        _work(any_server, until=4)
    failed = json.loads(_Receiver.got[-1]["body"])
    assert failed["event"] == "job_failed" and failed["log"]["id"] == broken["id"]
    assert "DataFlash" in failed["error"]

    with any_server.client(admin) as client:
        log = client.get(f"/api/v1/webhooks/{hook['id']}/deliveries").json()
        assert [d["event"] for d in log["deliveries"]] == ["job_failed", "verdict"] and log["next"] is None
        verdict = log["deliveries"][1]
        assert (verdict["status"], verdict["attempts"], verdict["last_status"]) == ("delivered", 3, 200)
        assert verdict["body"] == body.decode() and verdict["delivered_at"]
        first = client.get(f"/api/v1/webhooks/{hook['id']}/deliveries", params={"limit": 1}).json()
        assert len(first["deliveries"]) == 1 and first["next"] is not None
        assert [w["id"] for w in client.get("/api/v1/webhooks").json()] == [hook["id"]]
    with any_server.client(maintainer) as client:
        assert "admin" in problem(client.get(f"/api/v1/webhooks/{hook['id']}/deliveries"), 403)
    with any_server.client(admin) as client:
        assert client.delete(f"/api/v1/webhooks/{hook['id']}").status_code == 204
        problem(client.get(f"/api/v1/webhooks/{hook['id']}/deliveries"), 404)


def test_a_receiver_that_never_takes_it_fails_the_delivery_after_its_attempts(
        server: Server, receiver: str) -> None:
    _Receiver.answers = [500] * 10
    fast = server.settings.model_copy(update={"webhook_retry_base_s": 0.01, "webhook_max_attempts": 3})
    with server.factory() as session:
        hook = webhooks.create(session=session, name="", url=receiver, secret=SECRET, airframe_id=None,
                               actor="tests")
        log = FlightLog(sha256="f" * 64, original_name="x.bin", size_bytes=1, format="dataflash-bin")
        session.add(log)
        session.flush()
        assert webhooks.queue(session=session, settings=fast, log=log, event="job_failed",
                              detail={"error": "test"}) == 1
        session.commit()
        hook_id = hook.id
    deadline = time.monotonic() + 10
    while len(_Receiver.got) < 3 and time.monotonic() < deadline:
        webhooks.deliver_due(factory=server.factory, settings=fast)
        time.sleep(0.02)
    time.sleep(0.1)
    assert webhooks.deliver_due(factory=server.factory, settings=fast) == 0  # nothing left to try
    with server.factory() as session:
        (row,), _ = webhooks.deliveries(session=session, webhook_id=hook_id, before=None, limit=10)
        assert (row.status, row.attempts, row.last_status) == ("failed", 3, 500)
        assert row.last_error == "the receiver answered 500"
    assert len(_Receiver.got) == 3


def test_an_admin_adds_and_deletes_a_webhook_on_its_page(server: Server, browsers: Browsers,
                                                        receiver: str) -> None:
    client = logged_in(server, browsers, "admin")
    form = one(soup(client.get("/admin/webhooks")), "#webhook-form")
    added = client.post("/admin/webhooks", data={"csrf_token": csrf_of(form), "name": "ci", "url": receiver,
                                                 "secret": SECRET, "airframe_id": ""})
    assert added.status_code == 303
    listed = soup(client.get("/admin/webhooks"))
    assert "webhook ci added" in text(listed, ".flash")
    section = one(listed, "section.webhook")
    assert text(section, "code.url") == receiver and "the whole fleet" in text(section, "p.where")
    refused = client.post("/admin/webhooks", data={"csrf_token": csrf_of(form), "url": "ftp://x",
                                                   "secret": SECRET})
    assert refused.status_code == 303 and "http://" in text(soup(client.get("/admin/webhooks")), ".flash")
    delete = one(section, "form[action$='/delete']")
    assert client.post(str(delete["action"]), data={"csrf_token": csrf_of(delete)}).status_code == 303
    assert not soup(client.get("/admin/webhooks")).select("section.webhook")
