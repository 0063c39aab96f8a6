"""A worker's peak memory on one log: `propwatch worker --max-jobs 1` in its own process, on a SQLite
file, analysing a simulated 400 Hz log of each size against a baseline (its features are not kept yet,
so the log is read), and an idle worker for comparison; with ``--baseline-flights N``, then one worker
building a baseline of N logs of the last size from the logs themselves (their kept features removed).

    python bench/worker_memory.py [--minutes 5 24] [--baseline-flights 3]

Peak memory is the worker's VmHWM (its resident set's high-water mark, /proc/PID/status), read every
5 ms until it exits: not ``wait4``'s ru_maxrss, which Linux carries over from the forked copy of this
process (hundreds of MB after simulating a long flight) across exec. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sqlalchemy import select

from app.config import Settings
from app.db.engine import make_engine, session_factory
from app.db.migrate import upgrade
from app.db.models import Baseline, FlightLog, Job
from app.services import baselines
from app.services.ingest import ingest_upload
from app.sim.simulator import FlightOptions, simulate_flight
from app.store import features_key
from app.worker import run_worker

AIRFRAME = "bench quad"


def _high_water_kb(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except (FileNotFoundError, ProcessLookupError):
        pass
    return None  # exited (or a zombie, whose memory is gone)


def _worker_peak_mb(env: dict[str, str], *args: str) -> float:
    """Run one worker process to its end; its peak resident set in MB."""
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "worker", *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, _high_water_kb(proc.pid) or 0)
        time.sleep(0.005)
    if proc.returncode != 0:
        raise SystemExit(f"the worker exited with {proc.returncode}")
    return peak / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[5.0, 24.0])
    parser.add_argument("--baseline-flights", type=int, default=0)
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(data_dir=Path(tmp, "data"), database_url=f"sqlite:///{tmp}/bench.db")
        engine = make_engine(settings.db_url)
        upgrade(engine)
        factory = session_factory(engine)
        env = {k: v for k, v in os.environ.items() if not k.startswith("PROPWATCH_")}
        env |= {"PROPWATCH_DATA_DIR": str(settings.data_dir), "PROPWATCH_DATABASE_URL": settings.db_url}

        def ingest(minutes: float, seed: int, imbalance: float = 0.0) -> tuple[int, int]:
            path = Path(tmp, f"flight{seed}.bin")
            simulate_flight(path, FlightOptions(duration_s=60 * minutes, seed=seed, imbalance_gmm=imbalance))
            with factory() as session, path.open("rb") as body:
                chunks = iter(lambda: body.read(1 << 20), b"")
                log = ingest_upload(session=session, settings=settings, chunks=chunks, filename=path.name,
                                    airframe_name=AIRFRAME, uploader="bench").log
                size = path.stat().st_size
            path.unlink()
            return log.id, size

        base, _ = ingest(2.0, seed=1)
        run_worker(settings, idle_exit=True, factory=factory)
        with factory() as session:
            airframe_id = session.get_one(FlightLog, base).airframe_id
            assert airframe_id is not None
            baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                   log_ids=[base], note="", actor="bench")
        run_worker(settings, idle_exit=True, factory=factory)
        idle = _worker_peak_mb(env, "--exit-when-idle")
        print(f"Idle worker (imports, database, no job): peak {idle:.0f} MB.\n")
        print("| log MB | worker peak MB | peak / log | (peak - idle) / log | verdict |")
        print("|---:|---:|---:|---:|---|")
        for n, minutes in enumerate(args.minutes):
            log_id, size = ingest(minutes, seed=10 + n, imbalance=8.0)
            peak = _worker_peak_mb(env, "--max-jobs", "1")
            with factory() as session:
                job = session.scalars(select(Job).where(Job.log_id == log_id)).one()
                verdict = job.log.analyses[-1].verdict if job.status == "done" else job.status
            mb = size / 1e6
            print(f"| {mb:.1f} | {peak:.0f} | {peak / mb:.2f} | {(peak - idle) / mb:.2f} | {verdict} |")
        if args.baseline_flights:
            sources = [ingest(args.minutes[-1], seed=100 + k) for k in range(args.baseline_flights)]
            run_worker(settings, idle_exit=True, factory=factory)  # analysed: flights of the airframe
            for log_id, _ in sources:
                (settings.data_dir / features_key(log_id)).unlink()
            with factory() as session:
                stored = baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                                log_ids=[i for i, _ in sources], note="", actor="bench")
            assert stored.state == "building"
            peak = _worker_peak_mb(env, "--max-jobs", "1")
            with factory() as session:
                state = session.get_one(Baseline, stored.id).state
            mb = max(size for _, size in sources) / 1e6
            print(f"\nA baseline of {len(sources)} logs of {mb:.1f} MB, built by one worker from the logs "
                  f"(state {state}): peak {peak:.0f} MB, {peak / mb:.2f}x one log, "
                  f"{(peak - idle) / mb:.2f}x above idle.")


if __name__ == "__main__":
    main()
