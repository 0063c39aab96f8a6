"""Upload -> verdict latency over HTTP: `propwatch serve` with one worker in subprocesses (SQLite, or
the empty PostgreSQL database at URL), one airframe with a baseline, then logs uploaded one at a time,
each timed from the POST until its GET answers `done`; with both routes, uploads alternate between the
raw body (`POST /api/v1/logs/raw`, as `propwatch upload` sends) and the multipart form.

    python bench/upload_latency.py [--uploads N] [--duration S] [--port 8766] [--database-url URL]
                                   [--routes raw,form]

The logs are simulated 400 Hz flights of S seconds (72 s: about 5 MB), each distinct. The GET is
polled every 10 ms, so a latency is known to 10 ms. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
from served import wait_healthy

from app.sim.simulator import FlightOptions, simulate_flight

POLL_S = 0.01


def _upload(client: httpx.Client, path: Path, route: str = "raw") -> int:
    with path.open("rb") as body:
        if route == "raw":
            answer = client.post("/api/v1/logs/raw", params={"filename": path.name, "airframe": "bench quad"},
                                 content=iter(lambda: body.read(1 << 20), b""),
                                 headers={"Content-Length": str(path.stat().st_size)})
        else:
            answer = client.post("/api/v1/logs", files={"file": (path.name, body)},
                                 data={"airframe": "bench quad"})
    answer.raise_for_status()
    return int(answer.json()["id"])


def _done(client: httpx.Client, log_id: int) -> dict[str, object]:
    while True:
        state = client.get(f"/api/v1/logs/{log_id}").json()
        if state["status"] in ("done", "failed"):
            return dict(state)
        time.sleep(POLL_S)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--uploads", type=int, default=15)
    parser.add_argument("--duration", type=float, default=72.0)
    parser.add_argument("--port", type=int, default=8766)
    parser.add_argument("--database-url", help="an empty database (default: SQLite in the data dir)")
    parser.add_argument("--routes", default="raw,form", help="upload routes to alternate: raw, form")
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    url = f"http://127.0.0.1:{args.port}"
    with tempfile.TemporaryDirectory() as tmp:
        env = {k: v for k, v in os.environ.items() if not k.startswith("PROPWATCH_")}
        env |= {"PROPWATCH_DATA_DIR": str(Path(tmp) / "data"), "PROPWATCH_SECRET_KEY": "b" * 40}
        if args.database_url:
            env["PROPWATCH_DATABASE_URL"] = args.database_url
        cli = [sys.executable, "-m", "app.cli"]
        subprocess.run([*cli, "migrate"], env=env, check=True, capture_output=True)
        token = subprocess.run([*cli, "token", "create", "bench", "--role", "maintainer"], env=env,
                               check=True, capture_output=True, text=True).stdout.strip()
        base = Path(tmp, "baseline.bin")
        simulate_flight(base, FlightOptions(duration_s=120.0, seed=1000))
        flights = []
        for n in range(args.uploads):
            flights.append(Path(tmp, f"flight{n}.bin"))
            simulate_flight(flights[-1], FlightOptions(duration_s=args.duration, seed=n + 1))
        serve = subprocess.Popen([*cli, "serve", "--port", str(args.port), "--workers", "1"], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            wait_healthy(url)
            auth = {"Authorization": f"Bearer {token}"}
            with httpx.Client(base_url=url, timeout=60, headers=auth) as client:
                base_id = _upload(client, base)
                airframe = _done(client, base_id)["airframe_id"]
                client.post(f"/api/v1/airframes/{airframe}/baselines",
                            json={"log_ids": [base_id]}).raise_for_status()
                _done(client, base_id)
                routes = args.routes.split(",")
                seconds: dict[str, list[float]] = {r: [] for r in routes}
                verdicts = []
                for n, path in enumerate(flights):
                    route = routes[n % len(routes)]
                    time.sleep(1.0)  # the worker idle again, as between a crew's uploads
                    started = time.perf_counter()
                    state = _done(client, _upload(client, path, route))
                    seconds[route].append(time.perf_counter() - started)
                    analysis = state.get("analysis")
                    verdicts.append(analysis.get("verdict") if isinstance(analysis, dict) else None)
        finally:
            serve.terminate()
            serve.wait(timeout=30)
        size = statistics.median(p.stat().st_size for p in flights)
    kind = "PostgreSQL" if args.database_url else "SQLite"
    print(f"{len(flights)} uploads of {size / 1e6:.1f} MB logs (400 Hz, {args.duration:.0f} s), one "
          f"worker, {kind}; verdicts: {', '.join(sorted({str(v) for v in verdicts}))}\n")
    print("| upload -> done, one log at a time | n | median ms | p90 ms | max ms |")
    print("|---|---:|---:|---:|---:|")
    names = {"raw": "raw body (POST /api/v1/logs/raw)", "form": "multipart form (POST /api/v1/logs)"}
    for route, taken in seconds.items():
        ms = sorted(s * 1000 for s in taken)
        p90 = ms[min(len(ms) - 1, int(0.9 * len(ms)))]
        print(f"| {names[route]} | {len(ms)} | {statistics.median(ms):.0f} | {p90:.0f} | {ms[-1]:.0f} |")


if __name__ == "__main__":
    main()
