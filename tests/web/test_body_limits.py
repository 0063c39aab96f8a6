"""Bodies are bounded before anything reads them: no credentials, no upload; too big, no parsing."""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlsplit

from tests.web.api_support import nothing_stored, problem
from tests.web.conftest import SMALL_UPLOAD_BYTES, Server

MULTIPART = {"content-type": "multipart/form-data; boundary=b0undary"}
HEAD = (b'--b0undary\r\nContent-Disposition: form-data; name="file"; filename="big.bin"\r\n'
        b"Content-Type: application/octet-stream\r\n\r\n")
TAIL = b"\r\n--b0undary--\r\n"
RAW = "/api/v1/logs/raw?filename=big.bin"  # the file as the whole body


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
    token = f"Authorization: Bearer {small_server.token('maintainer')}\r\n"
    for path in ("/api/v1/logs", RAW):
        assert _answer_to_a_body_never_sent(small_server, path, multipart).startswith("HTTP/1.1 401"), path
        assert _answer_to_a_body_never_sent(small_server, path, multipart + token).startswith(
            "HTTP/1.1 413"), path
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
        answers = [client.post("/api/v1/logs", content=_chunked(8 * SMALL_UPLOAD_BYTES), headers=MULTIPART),
                   client.post(RAW, content=_chunked(8 * SMALL_UPLOAD_BYTES))]
        # within the web limit (the form's slack) but over the upload's: the staging stops it
        answers.append(client.post(RAW, content=_chunked(SMALL_UPLOAD_BYTES + 65536)))
    for answer in answers:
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


def _written_bytes() -> int:
    """What this process (and so the in-process test server) has sent to storage so far."""
    for line in Path("/proc/self/io").read_text().splitlines():
        if line.startswith("write_bytes:"):
            return int(line.split()[1])
    raise AssertionError("no write_bytes in /proc/self/io")


def _stream_until_answered(server: Server, path: str, headers: str,
                           seconds: float = 5.0) -> tuple[str, float]:
    """POST a 1 GB multipart body as fast as the server takes it; the status line and how long the
    answer took. A server that read the body first would answer after it all, seconds later."""
    address = urlsplit(server.url)
    chunk = b"\0" * 65536
    with socket.create_connection((address.hostname, address.port), timeout=5) as sock:
        started = time.monotonic()
        sock.sendall(f"POST {path} HTTP/1.1\r\nHost: x\r\nContent-Length: 1000000000\r\n"
                     f"Content-Type: multipart/form-data; boundary=b0undary\r\n{headers}\r\n".encode() + HEAD)
        sock.setblocking(False)
        while time.monotonic() - started < seconds:
            readable, writable, _ = select.select([sock], [sock], [], 0.5)
            if readable:
                sock.setblocking(True)
                return sock.recv(4096).decode().split("\r\n", 1)[0], time.monotonic() - started
            if writable:
                try:
                    sock.send(chunk)
                except (BlockingIOError, ConnectionError):
                    pass
    return "no answer", seconds


def test_a_made_up_credential_is_refused_before_its_body_is_read(server: Server) -> None:
    viewer = server.token("viewer")
    callers = {
        "Authorization: Bearer x\r\n": "401",
        "Cookie: propwatch_session=x\r\n": "401",
        "Cookie: propwatch_session=eyJ1c2VyX2lkIjogMX0=.aaaa.bbbb\r\n": "401",  # a session never signed
        f"Authorization: Bearer {viewer}\r\n": "403",  # a real caller who may not upload
    }
    for path in ("/api/v1/logs", RAW, "/upload"):
        for headers, status in callers.items():
            before = _written_bytes()
            line, took = _stream_until_answered(server, path, headers)
            written = _written_bytes() - before
            expected = "303" if path == "/upload" and status == "401" else status  # the page: to the login
            assert line.startswith(f"HTTP/1.1 {expected}"), (path, headers, line)
            assert took < 1.0, (path, headers, took)
            assert written < 1 << 20, (path, headers, written)
    nothing_stored(server)
