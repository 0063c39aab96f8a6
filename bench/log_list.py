"""GET /api/v1/logs on a fleet of 100,000 flights: each filter's first page, and pages deep in the list.

    python bench/log_list.py [--flights 100000] [--airframes 200] [--requests 20] [--database-url URL]

The database is seeded as bench/scale.py does (through the models' tables), `propwatch serve` runs in
a subprocess, and one client times each request, one at a time, with a viewer token. "page 50" follows
`next` 49 times first and times the 50th page. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import httpx
from scale import seed
from served import wait_healthy


def _timed(client: httpx.Client, path: str, params: dict[str, object]) -> float:
    started = time.perf_counter()
    answer = client.get(path, params=params)
    answer.raise_for_status()
    return (time.perf_counter() - started) * 1000


def _measure(http: httpx.Client, cases: dict[str, Callable[[], dict[str, object]]],
             requests: int) -> list[tuple[str, list[float]]]:
    rows = []
    for name, params in cases.items():
        _timed(http, "/api/v1/logs", params())  # warm
        rows.append((name, [_timed(http, "/api/v1/logs", params()) for _ in range(requests)]))
    deep = []
    for _ in range(max(1, requests // 5)):
        after = None
        for _ in range(49):
            after = http.get("/api/v1/logs", params={"after": after} if after else {}).json()["next"]
        deep.append(_timed(http, "/api/v1/logs", {"after": after}))
    rows.append(("every log, page 50", deep))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--flights", type=int, default=100_000)
    parser.add_argument("--airframes", type=int, default=200)
    parser.add_argument("--requests", type=int, default=20)
    parser.add_argument("--database-url", help="an empty database (default: a new SQLite file)")
    parser.add_argument("--port", type=int, default=8768)
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp, "data")
        data.mkdir()
        db_url = args.database_url or f"sqlite:///{data / 'propwatch.db'}"
        frames, _ = seed(db_url, args.flights, args.airframes)
        env = {k: v for k, v in os.environ.items() if not k.startswith("PROPWATCH_")}
        env |= {"PROPWATCH_DATA_DIR": str(data), "PROPWATCH_DATABASE_URL": db_url,
                "PROPWATCH_SECRET_KEY": "b" * 40}
        cli = [sys.executable, "-m", "app.cli"]
        token = subprocess.run([*cli, "token", "create", "bench-viewer", "--role", "viewer"], env=env,
                               check=True, capture_output=True, text=True).stdout.strip()
        serve = subprocess.Popen([*cli, "serve", "--port", str(args.port), "--workers", "0"], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        url = f"http://127.0.0.1:{args.port}"
        rng = random.Random(3)
        cases = {
            "every log, first page": lambda: {},
            "one airframe's": lambda: {"airframe_id": rng.choice(frames)},
            "verdict fault": lambda: {"verdict": "fault"},
            "verdict fault, one airframe": lambda: {"verdict": "fault", "airframe_id": rng.choice(frames)},
            "status done, uploaded by": lambda: {"status": "done", "uploaded_by": "bench"},
            "a part of the file name": lambda: {"file": f"flight-{rng.randrange(args.flights)}"},
        }
        rows = []
        try:
            wait_healthy(url)
            with httpx.Client(base_url=url, timeout=60, headers={"Authorization": f"Bearer {token}"}) as http:
                rows = _measure(http, cases, args.requests)
        finally:
            serve.terminate()
            serve.wait(timeout=60)
    kind = "PostgreSQL" if db_url.startswith("postgresql") else "SQLite"
    print(f"{args.flights:,} flights over {args.airframes} airframes on {kind}; 100 logs a page.\n")
    print("| GET /api/v1/logs | n | median ms | p95 ms | max ms |\n|---|---:|---:|---:|---:|")
    for name, ms in rows:
        ms = sorted(ms)
        p95 = ms[min(len(ms) - 1, int(0.95 * len(ms)))]
        print(f"| {name} | {len(ms)} | {statistics.median(ms):.0f} | {p95:.0f} | {ms[-1]:.0f} |")


if __name__ == "__main__":
    main()
