"""Slow clients cannot hold `propwatch serve`'s connections: headers must arrive within
PROPWATCH_HEADER_TIMEOUT_S, a body must not pause longer than PROPWATCH_BODY_IDLE_TIMEOUT_S, and at most
PROPWATCH_MAX_CONNECTIONS are served at once. Against a real serve process."""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from app.cli import main
from tests.serve_support import free_port, healthy, serve_env, serving


@dataclass
class Serve:
    port: int
    token: str

    def connect(self) -> socket.socket:
        return socket.create_connection(("127.0.0.1", self.port), timeout=10)

    def healthy(self) -> bool:
        return healthy(f"http://127.0.0.1:{self.port}/healthz")


@pytest.fixture
def serve(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
          capsys: pytest.CaptureFixture[str]) -> Iterator[Serve]:
    for name in list(os.environ):
        if name.startswith("PROPWATCH_"):
            monkeypatch.delenv(name)
    data_dir = tmp_path / "data"
    monkeypatch.setenv("PROPWATCH_DATA_DIR", str(data_dir))
    assert main(["migrate"]) == 0
    capsys.readouterr()
    assert main(["token", "create", "uploader", "--role", "maintainer"]) == 0
    token = capsys.readouterr().out.strip()
    port = free_port()
    env = serve_env(data_dir, header_timeout_s="1", body_idle_timeout_s="1", max_connections="40")
    with serving(env, port):
        yield Serve(port, token)


def _response(sock: socket.socket) -> bytes:
    """One whole response of a kept-alive connection: headers, then Content-Length bytes of body."""
    data = b""
    while b"\r\n\r\n" not in data:
        data += sock.recv(4096)
    head, _, body = data.partition(b"\r\n\r\n")
    length = next(int(line.split(b":")[1]) for line in head.split(b"\r\n")
                  if line.lower().startswith(b"content-length:"))
    while len(body) < length:
        body += sock.recv(4096)
    return head


def _closed_by_server(sock: socket.socket, within_s: float) -> bool:
    """Whether the server closes ``sock`` within ``within_s`` (an answer before the close is allowed)."""
    sock.settimeout(within_s)
    deadline = time.monotonic() + within_s
    try:
        while time.monotonic() < deadline:
            if sock.recv(4096) == b"":
                return True
    except TimeoutError:
        return False
    except ConnectionError:
        return True
    return False


def test_half_sent_headers_are_cut_off_and_others_are_served(serve: Serve) -> None:
    stalled = [serve.connect() for _ in range(50)]  # more than the 40 connections serve takes
    try:
        for n, sock in enumerate(stalled):
            if n % 2:
                sock.sendall(b"POST /api/v1/logs HTTP/1.1\r\nHost: x\r\n")  # headers that never end
        started = time.monotonic()
        assert all(_closed_by_server(sock, 5.0) for sock in stalled)
        assert time.monotonic() - started < 5.0
        assert serve.healthy()
    finally:
        for sock in stalled:
            sock.close()


def test_a_body_that_stops_arriving_is_answered_408(serve: Serve) -> None:
    with serve.connect() as sock:
        sock.sendall(f"POST /api/v1/logs HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {serve.token}\r\n"
                     "Content-Type: multipart/form-data; boundary=b0undary\r\nContent-Length: 100000\r\n\r\n"
                     "--b0undary\r\n".encode())
        sock.settimeout(10)
        received = b""
        while chunk := sock.recv(4096):  # the answer, then the close
            received += chunk
    answer = received.decode()
    assert answer.startswith("HTTP/1.1 408"), answer
    assert "the request body stalled: nothing arrived for 1 s" in answer


def test_a_kept_alive_connection_gets_a_new_clock_for_each_request(serve: Serve) -> None:
    with serve.connect() as sock:
        for _ in range(3):  # each request well within the timeout, the connection older than it
            sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
            sock.settimeout(5)
            assert _response(sock).startswith(b"HTTP/1.1 200")
            time.sleep(0.6)
        sock.sendall(b"GET /healthz HTTP/1.1\r\n")  # this one never ends its headers
        assert _closed_by_server(sock, 5.0)
