"""A fleet of 100,000 flights: page and API latency on a seeded database, then under 20 uploaders and 50
readers, against `propwatch serve --workers 2` in a subprocess.

    python bench/scale.py [--flights 100000] [--airframes 200] [--seconds 120] [--database-url URL]
                          [--web-processes 1] [--route raw|form]

The database (a new SQLite file, or the empty database at URL) is migrated and seeded through the
models' tables: FLIGHTS logs over AIRFRAMES airframes, each with an analysis (three axes) and a done job;
their files are not written (no page reads them). Then, one request at a time, each read endpoint is
timed; then UPLOADERS threads upload a log every UPLOAD_EVERY s each (simulated 50 s flights at
400 Hz, 3.5 MB, made distinct by a few trailing bytes the reader skips; as the file body, as `propwatch
upload` sends it, or with --route form as a browser's form) to an airframe with a baseline,
while READERS threads each read a random endpoint every THINK s, for SECONDS; with the CPU the web
server, the workers and the clients used meanwhile. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import random
import secrets
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from datetime import timedelta
from pathlib import Path

import httpx
from served import wait_healthy
from sqlalchemy import func, insert, select

from app.db.engine import make_engine, session_factory
from app.db.migrate import upgrade
from app.db.models import Airframe, Analysis, AxisResult, FlightLog, Job, utcnow
from app.sim.simulator import FlightOptions, simulate_flight

VERDICTS = ("healthy", "healthy", "healthy", "suspect", "fault", "unknown")
BATCH = 5000


def seed(url: str, flights: int, airframes: int) -> tuple[list[int], list[int]]:
    """Airframe ids and a sample of log ids; the flights spread evenly over the airframes."""
    engine = make_engine(url)
    upgrade(engine)
    now = utcnow()
    rng = random.Random(1)
    with session_factory(engine)() as session:
        frame_ids = list(session.scalars(insert(Airframe).returning(Airframe.id), [
            {"name": f"quad {a:03d}", "notes": "", "created_at": now} for a in range(airframes)]))
        sample: list[int] = []
        for start in range(0, flights, BATCH):
            rows = []
            for n in range(start, min(flights, start + BATCH)):
                when = now - timedelta(minutes=2 * (flights - n))
                rows.append({"sha256": secrets.token_hex(32), "original_name": f"flight-{n}.bin",
                             "size_bytes": 3_467_312, "format": "dataflash-bin", "uploader": "bench",
                             "uploaded_at": when, "flown_at": when, "flight_start_utc": when,
                             "duration_s": 50.0, "airframe_id": frame_ids[n % airframes]})
            log_ids = list(session.scalars(insert(FlightLog).returning(FlightLog.id), rows))
            analysis_ids = list(session.scalars(insert(Analysis).returning(Analysis.id), [
                {"log_id": i, "engine_version": "0.4", "params": {}, "status": "ok",
                 "verdict": rng.choice(VERDICTS), "reason": "seeded", "hover_windows": [], "details": {},
                 "created_at": now} for i in log_ids]))
            session.execute(insert(AxisResult), [
                {"analysis_id": a, "axis": axis, "similarity": 0.8, "threshold": 0.5, "suspect_below": 0.6,
                 "verdict": "healthy"} for a in analysis_ids for axis in "xyz"])
            session.execute(insert(Job), [
                {"kind": "analyze", "log_id": i, "status": "done", "priority": 0, "attempts": 1,
                 "max_attempts": 3, "run_after": now, "created_at": now} for i in log_ids])
            sample += rng.sample(log_ids, min(50, len(log_ids)))
        session.commit()
    if engine.dialect.name == "postgresql":
        with engine.connect().execution_options(isolation_level="AUTOCOMMIT") as conn:
            conn.exec_driver_sql("VACUUM ANALYZE")  # as autovacuum would after a bulk load
    engine.dispose()
    return frame_ids, sample


class Endpoints:
    """The read endpoints, each with random ids of the seeded fleet."""

    def __init__(self, frame_ids: list[int], log_ids: list[int]) -> None:
        self.frames, self.logs = frame_ids, log_ids
        self.names = ["fleet page", "GET /api/v1/airframes", "airframe page", "history API", "flight page",
                      "GET /api/v1/logs/{id}"]

    def path(self, name: str, rng: random.Random) -> str:
        frame, log = rng.choice(self.frames), rng.choice(self.logs)
        return {"fleet page": "/", "GET /api/v1/airframes": "/api/v1/airframes",
                "airframe page": f"/airframes/{frame}", "history API": f"/api/v1/airframes/{frame}/history",
                "flight page": f"/flights/{log}", "GET /api/v1/logs/{id}": f"/api/v1/logs/{log}"}[name]


def _row(label: str, ms: list[float], errors: int) -> str:
    ms = sorted(ms)
    if not ms:
        return f"| {label} | 0 | {errors} | | | |"
    p95 = ms[min(len(ms) - 1, int(0.95 * len(ms)))]
    return f"| {label} | {len(ms)} | {errors} | {statistics.median(ms):.0f} | {p95:.0f} | {ms[-1]:.0f} |"


def _timed(client: httpx.Client, method: str, path: str, **kw: object) -> tuple[float, int]:
    started = time.perf_counter()
    try:
        status = client.request(method, path, **kw).status_code  # type: ignore[arg-type]
    except httpx.HTTPError:
        status = 0
    return (time.perf_counter() - started) * 1000, status


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--flights", type=int, default=100_000)
    parser.add_argument("--airframes", type=int, default=200)
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--uploaders", type=int, default=20)
    parser.add_argument("--upload-every", type=float, default=2.0)
    parser.add_argument("--readers", type=int, default=50)
    parser.add_argument("--think", type=float, default=0.5)
    parser.add_argument("--quiet-requests", type=int, default=40)
    parser.add_argument("--database-url", help="an empty database (default: a new SQLite file)")
    parser.add_argument("--port", type=int, default=8767)
    parser.add_argument("--web-processes", type=int, default=1, help="serve --web-processes (1)")
    parser.add_argument("--route", choices=("raw", "form"), default="raw",
                        help="uploads as the file body (POST /api/v1/logs/raw, as `propwatch upload`) or "
                        "as a form (POST /api/v1/logs, as the browser)")
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp, "data")
        db_url = args.database_url or f"sqlite:///{data / 'propwatch.db'}"
        data.mkdir()
        started = time.perf_counter()
        frame_ids, log_ids = seed(db_url, args.flights, args.airframes)
        seeded_s = time.perf_counter() - started
        env = {k: v for k, v in os.environ.items() if not k.startswith("PROPWATCH_")}
        env |= {"PROPWATCH_DATA_DIR": str(data), "PROPWATCH_DATABASE_URL": db_url,
                "PROPWATCH_SECRET_KEY": "b" * 40}
        cli = [sys.executable, "-m", "app.cli"]

        def token(role: str) -> str:
            return subprocess.run([*cli, "token", "create", f"bench-{role}", "--role", role], env=env,
                                  check=True, capture_output=True, text=True).stdout.strip()

        viewer, maintainer = token("viewer"), token("maintainer")
        pool = []
        for n in range(args.uploaders):
            pool.append(Path(tmp, f"pool{n}.bin"))
            simulate_flight(pool[-1], FlightOptions(duration_s=50.0, seed=100 + n))
        serve = subprocess.Popen([*cli, "serve", "--port", str(args.port), "--workers", "2",
                                  "--web-processes", str(args.web_processes)], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        url = f"http://127.0.0.1:{args.port}"
        endpoints = Endpoints(frame_ids, log_ids)
        try:
            wait_healthy(url)
            quiet = _quiet(url, viewer, endpoints, args.quiet_requests)
            base_airframe = _baseline(url, maintainer, tmp)
            cpu_before = _cpu_by_role(serve.pid)
            started = time.monotonic()
            load, uploads, analysed = _load(url, viewer, maintainer, endpoints, pool, base_airframe, args,
                                            db_url)
            cpu = {role: (s - cpu_before.get(role, 0.0)) / (time.monotonic() - started)
                   for role, s in _cpu_by_role(serve.pid).items()}
        finally:
            serve.terminate()
            serve.wait(timeout=60)
    kind = "PostgreSQL" if db_url.startswith("postgresql") else "SQLite"
    print(f"{args.flights:,} flights over {args.airframes} airframes on {kind}, seeded in {seeded_s:.0f} s; "
          f"`serve --workers 2 --web-processes {args.web_processes}` on this machine's 2 cores, the clients "
          "on the same machine.\n")
    print(f"One request at a time, {args.quiet_requests} of each:\n")
    print("| request | n | errors | median ms | p95 ms | max ms |\n|---|---:|---:|---:|---:|---:|")
    for name in endpoints.names:
        print(_row(name, [ms for ms, ok in quiet[name] if ok], sum(1 for _, ok in quiet[name] if not ok)))
    print(f"\n{args.uploaders} uploaders (a log every {args.upload_every:g} s each) and {args.readers} "
          f"readers (a request every {args.think:g} s each) for {args.seconds:g} s; {analysed} uploads "
          "analysed by the workers meanwhile:\n")
    print("| request | n | errors | median ms | p95 ms | max ms |\n|---|---:|---:|---:|---:|---:|")
    every = [ms for name in endpoints.names for ms, ok in load[name] if ok]
    errors = sum(1 for name in endpoints.names for _, ok in load[name] if not ok)
    for name in endpoints.names:
        print(_row(name, [ms for ms, ok in load[name] if ok], sum(1 for _, ok in load[name] if not ok)))
    print(_row("every read", every, errors))
    route = "POST /api/v1/logs/raw" if args.route == "raw" else "POST /api/v1/logs"
    print(_row(route, [ms for ms, ok in uploads if ok], sum(1 for _, ok in uploads if not ok)))
    print("\nCPU used during the load phase, in cores (CPU seconds per second): " +
          ", ".join(f"{role} {cores:.2f}" for role, cores in cpu.items()))


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _cpu_by_role(serve_pid: int) -> dict[str, float]:
    """CPU seconds so far of the web server (serve and the web processes it started), the workers and
    this process (the clients)."""
    out = {"web server": _cpu_s(serve_pid), "workers": 0.0, "clients": _cpu_s(os.getpid())}
    for task in Path(f"/proc/{serve_pid}/task").iterdir():
        for child in (task / "children").read_text().split():
            try:
                role = "workers" if b"worker" in Path(f"/proc/{child}/cmdline").read_bytes() else "web server"
                out[role] += _cpu_s(int(child))
            except FileNotFoundError:
                continue  # exited meanwhile
    return out


def _quiet(url: str, token: str, endpoints: Endpoints, count: int) -> dict[str, list[tuple[float, bool]]]:
    rng = random.Random(2)
    out: dict[str, list[tuple[float, bool]]] = defaultdict(list)
    with httpx.Client(base_url=url, timeout=60, headers={"Authorization": f"Bearer {token}"}) as client:
        for name in endpoints.names:
            _timed(client, "GET", endpoints.path(name, rng))  # warm
            for _ in range(count):
                ms, status = _timed(client, "GET", endpoints.path(name, rng))
                out[name].append((ms, status == 200))
    return out


def _baseline(url: str, token: str, tmp: str) -> int:
    """An airframe with a baseline of one simulated healthy flight, for the uploads to be scored on."""
    path = Path(tmp, "baseline.bin")
    simulate_flight(path, FlightOptions(duration_s=120.0, seed=1))
    with httpx.Client(base_url=url, timeout=60, headers={"Authorization": f"Bearer {token}"}) as client:
        with path.open("rb") as body:
            log_id = client.post("/api/v1/logs", files={"file": (path.name, body)},
                                 data={"airframe": "bench uploads"}).json()["id"]
        deadline = time.monotonic() + 60
        while (state := client.get(f"/api/v1/logs/{log_id}").json())["status"] != "done":
            if time.monotonic() > deadline:
                raise SystemExit("the baseline flight was not analysed")
            time.sleep(0.05)
        airframe = int(state["airframe_id"])
        client.post(f"/api/v1/airframes/{airframe}/baselines", json={"log_ids": [log_id]}).raise_for_status()
    return airframe


def _load(url: str, viewer: str, maintainer: str, endpoints: Endpoints, pool: list[Path], airframe: int,
          args: argparse.Namespace, db_url: str) -> tuple[dict[str, list[tuple[float, bool]]],
                                                          list[tuple[float, bool]], int]:
    until = time.monotonic() + args.seconds
    reads: dict[str, list[tuple[float, bool]]] = defaultdict(list)
    uploads: list[tuple[float, bool]] = []
    lock = threading.Lock()
    blobs = [p.read_bytes() for p in pool]

    def read(n: int) -> None:
        rng = random.Random(1000 + n)
        with httpx.Client(base_url=url, timeout=60, headers={"Authorization": f"Bearer {viewer}"}) as client:
            while time.monotonic() < until:
                name = rng.choice(endpoints.names)
                ms, status = _timed(client, "GET", endpoints.path(name, rng))
                with lock:
                    reads[name].append((ms, status == 200))
                time.sleep(args.think)

    def upload(n: int) -> None:
        auth = {"Authorization": f"Bearer {maintainer}"}
        with httpx.Client(base_url=url, timeout=120, headers=auth) as client:
            k = 0
            while time.monotonic() < until:
                body = blobs[n] + f"upload {n} {k}".encode()  # distinct bytes, skipped by the reader
                if args.route == "raw":  # as `propwatch upload` sends a log
                    ms, status = _timed(client, "POST", "/api/v1/logs/raw", content=body,
                                        params={"filename": f"u{n}-{k}.bin", "airframe": "bench uploads"})
                else:
                    ms, status = _timed(client, "POST", "/api/v1/logs", data={"airframe": "bench uploads"},
                                        files={"file": (f"u{n}-{k}.bin", body)})
                with lock:
                    uploads.append((ms, status == 202))
                k += 1
                time.sleep(args.upload_every)

    done_before = _done_jobs(db_url)
    threads = [threading.Thread(target=read, args=(n,)) for n in range(args.readers)]
    threads += [threading.Thread(target=upload, args=(n,)) for n in range(args.uploaders)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return reads, uploads, _done_jobs(db_url) - done_before


def _done_jobs(db_url: str) -> int:
    engine = make_engine(db_url)
    with session_factory(engine)() as session:
        count = session.scalar(select(func.count()).select_from(Job).where(Job.status == "done")) or 0
    engine.dispose()
    return int(count)


if __name__ == "__main__":
    main()
