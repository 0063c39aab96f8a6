"""POST /api/v1/logs over real HTTP: kept once, refused with a reason, and nothing stored when refused."""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from sqlalchemy import select

from app.db.models import Airframe, FlightLog
from tests.conftest import realdata_path
from tests.web.api_support import nothing_stored, problem, run_jobs, stored, upload
from tests.web.conftest import SMALL_UPLOAD_BYTES, Server

PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 200
# multipart bodies built by hand, for what httpx would not send: chunked bodies, raw control characters
MULTIPART = {"content-type": "multipart/form-data; boundary=b0undary"}
TAIL = b"\r\n--b0undary--\r\n"


def _head(filename: bytes) -> bytes:
    return b'--b0undary\r\nContent-Disposition: form-data; name="file"; filename="' + filename + b'"\r\n\r\n'


def test_new_bytes_are_202_and_the_same_bytes_again_200(server: Server,
                                                        sim_log: Callable[..., Path]) -> None:
    path = sim_log(duration_s=49.0, imu_rate_hz=25)
    with server.client(server.token("maintainer")) as client:
        first = upload(client, path, name="hover.bin")
        again = upload(client, path, name="renamed.bin")
    assert first.status_code == 202, first.text
    body = first.json()
    assert set(body) == {"id", "status", "airframe_id", "url", "api_url", "duplicate_of", "airframe",
                         "notice"}
    assert body["status"] == "queued" and body["airframe_id"] is None
    assert body["url"] == f"{server.url}/flights/{body['id']}"
    assert body["api_url"] == first.headers["location"] == f"{server.url}/api/v1/logs/{body['id']}"
    assert again.status_code == 200 and again.headers["location"] == body["api_url"]
    assert again.json() == body | {"duplicate_of": body["id"]}  # the same log, said to be the one stored
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    assert stored(server) == (1, 1, [server.settings.blobs_dir / sha], [])


def test_the_upload_comes_back_as_uploaded(server: Server, sim_log: Callable[..., Path]) -> None:
    path = sim_log(duration_s=49.0, imu_rate_hz=25)
    with server.client(server.token("maintainer")) as client:
        log_id = upload(client, path, name="hover.bin").json()["id"]
        answer = client.get(f"/api/v1/logs/{log_id}/file")
        log = client.get(f"/api/v1/logs/{log_id}").json()
    assert answer.status_code == 200 and answer.content == path.read_bytes()
    assert answer.headers["content-disposition"] == 'attachment; filename="hover.bin"'
    assert answer.headers["content-type"] == "application/octet-stream"
    assert log == {"id": log_id, "status": "queued", "airframe_id": None, "file": "hover.bin",
                   "url": f"{server.url}/flights/{log_id}", "api_url": f"{server.url}/api/v1/logs/{log_id}",
                   "error": None, "analysis": None}


def test_a_log_whose_file_is_missing_is_404_with_a_reason(server: Server,
                                                          sim_log: Callable[..., Path]) -> None:
    with server.client(server.token("viewer")) as reader, server.client(server.token("maintainer")) as client:
        log_id = upload(client, sim_log(duration_s=49.0, imu_rate_hz=25)).json()["id"]
        next(server.settings.blobs_dir.iterdir()).unlink()  # e.g. the data dir is not mounted on this host
        answer = reader.get(f"/api/v1/logs/{log_id}/file")
    assert problem(answer, 404) == f"the file of log {log_id} is missing from the data dir"


@pytest.mark.parametrize(("data", "says"), [
    (PNG, "a PNG image"), (b"flight notes: props changed\n" * 20, "text"), (b"\0" * 4096, "zero bytes"),
    (b"%PDF-1.7\n", "a PDF"), (b"\x8a\x01\xfe\x20" * 500, "binary data")])
def test_a_file_that_is_no_flight_log_is_refused(server: Server, data: bytes, says: str) -> None:
    with server.client(server.token("maintainer")) as client:
        detail = problem(upload(client, data, name="flight.bin"), 400)  # the name does not count
    assert "not a flight log" in detail and says in detail
    nothing_stored(server)


def test_an_empty_file_is_refused(server: Server) -> None:
    with server.client(server.token("maintainer")) as client:
        assert "empty" in problem(upload(client, b""), 400)
    nothing_stored(server)


def test_a_request_without_a_file_is_422(server: Server) -> None:
    with server.client(server.token("maintainer")) as client:
        assert "file" in problem(client.post("/api/v1/logs", data={"airframe": "quad"}), 422)
    nothing_stored(server)


@pytest.mark.parametrize(("name", "kept"), [
    ("../../etc/passwd", "passwd"), ("C:\\logs\\..\\boot.ini", "boot.ini"),
    ("<script>alert(1)</script>.bin", "script_.bin"), ("..", "upload.bin")])
def test_a_hostile_file_name_is_sanitized(server: Server, sim_log: Callable[..., Path], name: str,
                                          kept: str) -> None:
    path = sim_log(duration_s=49.0, imu_rate_hz=25)
    with server.client(server.token("maintainer")) as client:
        log_id = upload(client, path, name=name).json()["id"]
        assert client.get(f"/api/v1/logs/{log_id}").json()["file"] == kept
        disposition = client.get(f"/api/v1/logs/{log_id}/file").headers["content-disposition"]
    assert disposition == f'attachment; filename="{kept}"'
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    assert [p.name for p in server.settings.blobs_dir.iterdir()] == [sha]


def test_control_characters_in_a_file_name_are_dropped(server: Server, sim_log: Callable[..., Path]) -> None:
    # httpx would percent-encode them; the server must cope with a client that does not
    data = sim_log(duration_s=49.0, imu_rate_hz=25).read_bytes()
    with server.client(server.token("maintainer")) as client:
        answer = client.post("/api/v1/logs", content=_head(b"\x1b[31m;red\x7f.bin") + data + TAIL,
                             headers=MULTIPART)
        assert answer.status_code == 202, answer.text
        assert client.get(f"/api/v1/logs/{answer.json()['id']}").json()["file"] == "_31m_red_.bin"


@pytest.mark.parametrize("name", ["<script>alert(1)</script>", "quad\x00one", "quad\nX-Injected: 1",
                                  "q" * 500, "\u202eevil", "   "])
def test_a_hostile_airframe_name_is_refused(server: Server, sim_log: Callable[..., Path], name: str) -> None:
    path = sim_log(duration_s=49.0, imu_rate_hz=25)
    with server.client(server.token("maintainer")) as client:
        answer = upload(client, path, airframe=name)
    if not name.strip():
        assert answer.status_code == 202  # a blank field means: no name given
        return
    assert "airframe name" in problem(answer, 400)
    nothing_stored(server)
    with server.factory() as session:
        assert session.scalars(select(Airframe)).all() == []


def test_the_airframe_named_at_upload_is_kept(server: Server, sim_log: Callable[..., Path]) -> None:
    path = sim_log(duration_s=49.0, imu_rate_hz=25)
    with server.client(server.token("maintainer")) as client:
        body = upload(client, path, airframe="  Quad #7 (spare)  ").json()
        airframe = client.get(f"/api/v1/airframes/{body['airframe_id']}").json()
    assert airframe["name"] == "Quad #7 (spare)" and airframe["flights"] == 1
    assert airframe["has_baseline"] is False and airframe["verdict"] == "unknown"


def test_an_upload_declared_too_large_is_refused_before_it_is_read(small_server: Server,
                                                                   sim_log: Callable[..., Path]) -> None:
    path = sim_log(duration_s=49.0, imu_rate_hz=25)
    assert path.stat().st_size > 2 * SMALL_UPLOAD_BYTES
    with small_server.client(small_server.token("maintainer")) as client:
        answer = upload(client, path)
    assert f"limit of {SMALL_UPLOAD_BYTES} bytes" in problem(answer, 413)
    nothing_stored(small_server)


def test_an_upload_streamed_too_large_is_refused_while_it_is_written(small_server: Server,
                                                                     sim_log: Callable[..., Path]) -> None:
    data = sim_log(duration_s=49.0, imu_rate_hz=25).read_bytes()

    def body() -> Iterator[bytes]:  # sent chunked: no Content-Length to refuse early
        yield _head(b"big.bin")
        for at in range(0, len(data), 65536):
            yield data[at:at + 65536]
        yield TAIL

    with small_server.client(small_server.token("maintainer")) as client:
        answer = client.post("/api/v1/logs", content=body(), headers=MULTIPART)
    assert answer.request.headers["transfer-encoding"] == "chunked"
    assert f"limit of {SMALL_UPLOAD_BYTES} bytes" in problem(answer, 413)
    nothing_stored(small_server)


def test_an_upload_at_the_limit_is_taken(small_server: Server) -> None:
    data = _dataflash_of_size(SMALL_UPLOAD_BYTES)
    with small_server.client(small_server.token("maintainer")) as client:
        answer = upload(client, data)
    assert answer.status_code == 202, answer.text
    with small_server.factory() as session:
        assert session.scalar(select(FlightLog.size_bytes)) == SMALL_UPLOAD_BYTES


def _dataflash_of_size(size: int) -> bytes:
    """A DataFlash file's opening FMT record, padded to ``size`` bytes: sniffed as a log."""
    fmt = (b"\xa3\x95\x80\x80\x59FMT\0" + b"BBnNZ".ljust(16, b"\0")
           + b"Type,Length,Name,Format,Columns".ljust(64, b"\0"))
    return (fmt * 2).ljust(size, b"\0")


@pytest.mark.realdata
def test_a_duplicate_says_where_it_stays_and_a_maintainer_can_move_it(server: Server) -> None:
    csv = realdata_path("csv/hexaF550_M1_Hnominal_inertial.csv")  # an IMU CSV names no board
    with server.client(server.token("maintainer")) as client:
        first = upload(client, csv, name="hexa.csv", airframe="hexa 1")
        assert first.status_code == 202 and first.json()["airframe"] == "hexa 1"
        assert first.json()["duplicate_of"] is None and first.json()["notice"] is None
        log_id = first.json()["id"]
        same = upload(client, csv, name="hexa.csv", airframe="hexa 1")
        assert same.status_code == 200 and same.json()["duplicate_of"] == log_id
        assert same.json()["notice"] is None  # the same name: nothing left undone
        other = upload(client, csv, name="hexa.csv", airframe="hexa 2")
        body = other.json()
        assert other.status_code == 200 and body["duplicate_of"] == log_id and body["airframe"] == "hexa 1"
        assert "'hexa 2' given now was not applied" in body["notice"]
        assert f"PUT /api/v1/logs/{log_id}/airframe" in body["notice"]
        first_airframe = body["airframe_id"]

        moved = client.put(f"/api/v1/logs/{log_id}/airframe", json={"airframe": "hexa 2"})
        assert moved.status_code == 200, moved.text
        assert moved.json()["airframe_id"] != first_airframe and moved.json()["status"] == "queued"
        names = {a["id"]: a["name"] for a in client.get("/api/v1/airframes").json()}
        assert names[moved.json()["airframe_id"]] == "hexa 2"
        problem(client.put(f"/api/v1/logs/{log_id}/airframe", json={"airframe": "x\u0000"}), 400)
        problem(client.put("/api/v1/logs/999999/airframe", json={"airframe": "hexa 3"}), 404)
    with server.client(server.token("viewer")) as viewer:
        assert "maintainer" in problem(viewer.put(f"/api/v1/logs/{log_id}/airframe",
                                                  json={"airframe": "hexa 3"}), 403)


def test_a_log_whose_board_decides_its_airframe_is_not_moved(server: Server,
                                                              sim_log: Callable[..., Path]) -> None:
    with server.client(server.token("maintainer")) as client:
        log_id = upload(client, sim_log(duration_s=49.0, imu_rate_hz=25)).json()["id"]
        run_jobs(server)
        assert client.get(f"/api/v1/logs/{log_id}").json()["airframe_id"] is not None
        refused = client.put(f"/api/v1/logs/{log_id}/airframe", json={"airframe": "other"})
        assert "merge" in problem(refused, 409)
