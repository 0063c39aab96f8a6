"""`propwatch serve` for the benchmarks that talk to it over HTTP: waiting until it answers."""

from __future__ import annotations

import time

import httpx


def wait_healthy(url: str, timeout_s: float = 120.0) -> None:
    """Until ``url``/healthz answers 200; SystemExit when the server does not start in time."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/healthz", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise SystemExit("the server did not start")
