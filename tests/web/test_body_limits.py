"""Bodies are bounded before anything reads them: no credentials, no upload; too big, no parsing."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from urllib.parse import urlsplit

from tests.web.api_support import nothing_stored, problem
from tests.web.conftest import SMALL_UPLOAD_BYTES, Server

MULTIPART = {"content-type": "multipart/form-data; boundary=b0undary"}
HEAD = (b'--b0undary\r\nContent-Disposition: form-data; name="file"; filename="big.bin"\r\n'
        b"Content-Type: application/octet-stream\r\n\r\n")
TAIL = b"\r\n--b0undary--\r\n"


def _chunked(total: int) -> Iterator[bytes]:
    yield HEAD
    for _ in range(total // 65536):
        yield b"\0" * 65536
    yield TAIL


def _answer_to_a_body_never_sent(server: Server, path: str, headers: str) -> str:
    """The status line the server answers to a request that declares 10 GB and sends none of it: a
    server that waited for the body would time out instead."""
    address = urlsplit(server.url)
    with socket.create_connection((address.hostname, address.port), timeout=5) as sock:
        sock.sendall(f"POST {path} HTTP/1.1\r\nHost: x\r\nContent-Length: 10000000000\r\n{headers}\r\n"
                     .encode())
        return sock.recv(4096).decode().split("\r\n", 1)[0]


def test_a_body_is_refused_without_being_waited_for(small_server: Server) -> None:
    multipart = "Content-Type: multipart/form-data; boundary=b0undary\r\n"
    assert _answer_to_a_body_never_sent(small_server, "/api/v1/logs", multipart).startswith("HTTP/1.1 401")
    token = f"Authorization: Bearer {small_server.token('maintainer')}\r\n"
    assert _answer_to_a_body_never_sent(small_server, "/api/v1/logs", multipart + token).startswith(
        "HTTP/1.1 413")
    assert _answer_to_a_body_never_sent(small_server, "/login", "").startswith("HTTP/1.1 413")
    nothing_stored(small_server)


def test_an_upload_without_credentials_is_401(small_server: Server) -> None:
    with small_server.client() as client:
        declared = client.post("/api/v1/logs", content=HEAD + b"\0" * (4 * SMALL_UPLOAD_BYTES) + TAIL,
                               headers=MULTIPART)
        chunked = client.post("/api/v1/logs", content=_chunked(4 * SMALL_UPLOAD_BYTES), headers=MULTIPART)
    for answer in (declared, chunked):
        assert "API token" in problem(answer, 401)
        assert answer.headers["www-authenticate"] == "Bearer"
    nothing_stored(small_server)


def test_the_upload_page_without_a_session_goes_to_the_login(small_server: Server) -> None:
    with small_server.client() as client:
        answer = client.post("/upload", content=HEAD + b"\0" * 1000 + TAIL, headers=MULTIPART)
    assert answer.status_code == 303 and answer.headers["location"] == "/login?next=/upload"


def test_a_chunked_upload_over_the_limit_is_cut_off_with_413(small_server: Server) -> None:
    token = small_server.token("maintainer")
    with small_server.client(token) as client:
        answer = client.post("/api/v1/logs", content=_chunked(8 * SMALL_UPLOAD_BYTES), headers=MULTIPART)
    assert answer.request.headers["transfer-encoding"] == "chunked"
    assert f"limit of {SMALL_UPLOAD_BYTES} bytes" in problem(answer, 413)
    nothing_stored(small_server)


def test_other_bodies_are_limited_to_a_mebibyte(server: Server) -> None:
    with server.client() as client:
        login = client.post("/login", content=b"name=" + b"a" * (2 << 20),
                            headers={"content-type": "application/x-www-form-urlencoded"})
    assert "limit of 1048576 bytes" in problem(login, 413)
    with server.client(server.token("maintainer")) as client:
        def big_json() -> Iterator[bytes]:
            yield b'{"log_ids": [1], "note": "'
            for _ in range(40):
                yield b"x" * 65536
            yield b'"}'
        answer = client.post("/api/v1/airframes/1/baselines", content=big_json(),
                             headers={"content-type": "application/json"})
    assert "limit of 1048576 bytes" in problem(answer, 413)
