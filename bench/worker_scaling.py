"""How much faster two workers are than one on PostgreSQL, with uploads arriving while they work.

    python bench/worker_scaling.py --database-url postgresql+psycopg://postgres@127.0.0.1:5432/EMPTY_DB
        [--flights 48] [--duration 60] [--every 0] [--runs 2]

One airframe with a baseline; then, per run, FLIGHTS simulated 400 Hz flights (distinct bytes each run)
are uploaded through the ingest service one every EVERY seconds while 1 or 2 `propwatch worker`
processes run; timed from the first upload until every job is done. Runs alternate 1, 2, 1, 2 ... so
both see the same machine. Prints Markdown.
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

from sqlalchemy import func, select

from app.config import Settings
from app.db.engine import make_engine, session_factory
from app.db.migrate import upgrade
from app.db.models import FlightLog, Job
from app.services import baselines
from app.services.ingest import ingest_upload
from app.sim.simulator import FlightOptions, simulate_flight
from app.worker import run_worker


def _pending(factory: object) -> int:
    with factory() as session:  # type: ignore[operator]
        return int(session.scalar(select(func.count()).select_from(Job)
                                  .where(Job.status.in_(("queued", "running")))) or 0)


def _run(settings: Settings, factory: object, env: dict[str, str], blobs: list[bytes], workers: int,
         every_s: float, tag: int) -> float:
    procs = [subprocess.Popen([sys.executable, "-m", "app.cli", "worker"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(workers)]
    try:
        time.sleep(3.0)  # the workers' start-up (imports, the store check) is not what is compared
        started = time.perf_counter()
        for n, blob in enumerate(blobs):
            with factory() as session:  # type: ignore[operator]
                ingest_upload(session=session, settings=settings, chunks=[blob + f"run {tag} {n}".encode()],
                              filename=f"r{tag}-{n}.bin", airframe_name="bench scaling", uploader="bench")
            time.sleep(every_s)
        while _pending(factory):
            time.sleep(0.05)
        return time.perf_counter() - started
    finally:
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.wait(timeout=60)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--database-url", required=True, help="an empty PostgreSQL database")
    parser.add_argument("--flights", type=int, default=48)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--every", type=float, default=0.0,
                        help="seconds between uploads (0: as fast as they are taken)")
    parser.add_argument("--runs", type=int, default=2, help="runs of each worker count")
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(data_dir=Path(tmp, "data"), database_url=args.database_url)
        engine = make_engine(settings.db_url)
        upgrade(engine)
        factory = session_factory(engine)
        base = Path(tmp, "base.bin")
        simulate_flight(base, FlightOptions(duration_s=120.0, seed=1))  # long enough for a baseline
        with factory() as session:
            log = ingest_upload(session=session, settings=settings, chunks=[base.read_bytes()],
                                filename="base.bin", airframe_name="bench scaling", uploader="bench").log
            log_id = log.id
        run_worker(settings, idle_exit=True, factory=factory)
        with factory() as session:
            airframe = session.get_one(FlightLog, log_id).airframe_id
            assert airframe is not None
            baselines.set_baseline(session=session, settings=settings, airframe_id=airframe, log_ids=[log_id],
                                   note="", actor="bench")
        run_worker(settings, idle_exit=True, factory=factory)
        blobs = []
        for n in range(args.flights):
            path = Path(tmp, f"f{n}.bin")
            simulate_flight(path, FlightOptions(duration_s=args.duration, seed=10 + n,
                                                imbalance_gmm=8.0 if n % 3 == 0 else 0.0))
            blobs.append(path.read_bytes())
        env = {k: v for k, v in os.environ.items() if not k.startswith("PROPWATCH_")}
        env |= {"PROPWATCH_DATA_DIR": str(settings.data_dir), "PROPWATCH_DATABASE_URL": args.database_url}
        times: dict[int, list[float]] = {1: [], 2: []}
        for k in range(args.runs):
            for workers in (1, 2):
                tag = 10 * k + workers
                times[workers].append(_run(settings, factory, env, blobs, workers, args.every, tag))
        engine.dispose()
    mb = statistics.median(len(b) for b in blobs) / 1e6
    one, two = statistics.median(times[1]), statistics.median(times[2])
    print(f"{args.flights} flights of {args.duration:.0f} s at 400 Hz ({mb:.1f} MB each), one uploaded every "
          f"{args.every:g} s; PostgreSQL; medians of {args.runs} runs each.\n")
    print("| workers | seconds until all are done (each run) | flights per second |\n|---:|---|---:|")
    for workers, label in ((1, one), (2, two)):
        runs = " / ".join(f"{t:.1f}" for t in times[workers])
        print(f"| {workers} | {runs} | {args.flights / label:.2f} |")
    print(f"\nTwo workers: {one / two:.2f}x one worker's throughput.")


if __name__ == "__main__":
    main()
