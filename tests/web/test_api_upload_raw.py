"""POST /api/v1/logs/raw over real HTTP, on SQLite and PostgreSQL: the file as the whole body, kept as
the form upload keeps it, refused for the same reasons, and nothing stored when refused."""

from __future__ import annotations

import hashlib
import socket
import time
from collections.abc import Callable
from pathlib import Path
from urllib.parse import urlsplit

import httpx
import pytest

from tests.web.api_support import nothing_stored, problem, upload
from tests.web.conftest import Server
from tests.web.pages_support import Browsers, logged_in, page_csrf

FileFactory = Callable[..., Path]


def _raw(client: httpx.Client, data: bytes, name: str | None = "flight.bin", airframe: str | None = None,
         headers: dict[str, str] | None = None) -> httpx.Response:
    query = {k: v for k, v in (("filename", name), ("airframe", airframe)) if v is not None}
    return client.post("/api/v1/logs/raw", params=query, content=data, headers=headers)


def test_a_raw_upload_is_kept_as_the_form_keeps_it(any_server: Server, sim_log: FileFactory) -> None:
    data = sim_log(duration_s=49.0, imu_rate_hz=25).read_bytes()
    with any_server.client(any_server.token("maintainer")) as client:
        first = _raw(client, data, name="../../logs/<hover>.bin", airframe="Quad 7")
        assert first.status_code == 202, first.text
        body = first.json()
        assert body["status"] == "queued" and body["airframe"] == "Quad 7"
        assert first.headers["location"] == body["api_url"] == f"{any_server.url}/api/v1/logs/{body['id']}"
        assert client.get(f"/api/v1/logs/{body['id']}").json()["file"] == "_hover_.bin"
        again, form = _raw(client, data, airframe="Quad 8"), upload(client, data, name="form.bin")
    assert again.status_code == 200 and again.json()["duplicate_of"] == body["id"]
    assert "'Quad 8' given now was not applied" in again.json()["notice"]
    assert form.status_code == 200 and form.json()["duplicate_of"] == body["id"]  # hashed alike
    assert [p.name for p in any_server.settings.blobs_dir.iterdir()] == [hashlib.sha256(data).hexdigest()]
    assert list(any_server.settings.tmp_dir.iterdir()) == []


@pytest.mark.parametrize(("data", "name", "airframe", "status", "says"), [
    (b"flight notes: props changed\n" * 20, "flight.bin", None, 400, "not a flight log"),
    (b"", "flight.bin", None, 400, "the upload is empty"),
    (b"\0" * 64, "flight.bin", "quad\x00one", 400, "airframe name"),
    (b"\0" * 64, None, None, 422, "filename"),
])
def test_a_raw_upload_that_cannot_be_kept_stores_nothing(any_server: Server, data: bytes,
                                                         name: str | None, airframe: str | None, status: int,
                                                         says: str) -> None:
    with any_server.client(any_server.token("maintainer")) as client:
        assert says in problem(_raw(client, data, name=name, airframe=airframe), status)
    nothing_stored(any_server)


def test_a_browser_session_needs_its_csrf_header(any_server: Server, browsers: Browsers,
                                                 sim_log: FileFactory) -> None:
    data = sim_log(duration_s=49.0, imu_rate_hz=25).read_bytes()
    crew = logged_in(any_server, browsers, "maintainer")
    assert "did not come from this site" in problem(_raw(crew, data, headers={"accept": "application/json"}),
                                                    403)
    nothing_stored(any_server)
    answer = _raw(crew, data, headers={"x-csrf-token": page_csrf(crew), "accept": "application/json"})
    assert answer.status_code == 202, answer.text


def test_a_form_sent_to_the_raw_route_is_refused(any_server: Server, sim_log: FileFactory) -> None:
    with any_server.client(any_server.token("maintainer")) as client:
        answer = client.post("/api/v1/logs/raw", params={"filename": "f.bin"},
                             files={"file": ("f.bin", sim_log(duration_s=49.0, imu_rate_hz=25).read_bytes())})
    assert "send a form to POST /api/v1/logs" in problem(answer, 400)
    nothing_stored(any_server)


def test_a_body_cut_off_midway_leaves_nothing(any_server: Server) -> None:
    address, tmp = urlsplit(any_server.url), any_server.settings.tmp_dir
    with socket.create_connection((address.hostname, address.port), timeout=5) as sock:
        sock.sendall(f"POST /api/v1/logs/raw?filename=f.bin HTTP/1.1\r\nHost: x\r\nContent-Length: 4000000"
                     f"\r\nAuthorization: Bearer {any_server.token('maintainer')}\r\n\r\n".encode()
                     + b"\0" * 2_500_000)
        _wait(lambda: any(tmp.glob("upload-*")))  # being staged, the rest awaited
    _wait(lambda: not any(tmp.glob("upload-*")))  # the client is gone: so is what it sent
    nothing_stored(any_server)


def _wait(condition: Callable[[], bool]) -> None:
    deadline = time.monotonic() + 10
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)
