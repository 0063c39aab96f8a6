"""`propwatch serve` as a real process, for the tests that need one: a free port, the environment it
runs with (no PROPWATCH_ setting of the caller's leaks in), and the server running until the block ends."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx

from tests.services.conftest import wait_for

SECRET = "s" * 40


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def healthy(url: str) -> bool:
    try:
        return httpx.get(url, timeout=2).status_code == 200
    except httpx.HTTPError:
        return False


def serve_env(data_dir: Path, **settings: str) -> dict[str, str]:
    """The environment of a serve on ``data_dir``; ``settings`` are PROPWATCH_ names without the prefix."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PROPWATCH_")}
    env |= {"PROPWATCH_DATA_DIR": str(data_dir), "PROPWATCH_SECRET_KEY": SECRET}
    return env | {f"PROPWATCH_{name.upper()}": value for name, value in settings.items()}


@contextmanager
def serving(env: dict[str, str], port: int | None = None, workers: int = 0
            ) -> Iterator[tuple[subprocess.Popen[bytes], str]]:
    """serve started with ``env``, answering /healthz; stopped with SIGTERM afterwards."""
    port = port or free_port()
    command = [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", str(workers)]
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    try:
        wait_for(lambda: healthy(f"{url}/healthz"), timeout_s=60)
        yield process, url
    finally:
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=60)
