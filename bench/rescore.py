"""Setting a baseline and re-scoring an airframe after it: from the features kept at first analysis, and
from the logs (features removed), through the real services and worker on a SQLite file.

    python bench/rescore.py [--flights N] [--duration S] [--runs R]

Simulates N flights of one airframe (400 Hz IMU), uploads them through ingest, analyses them once (which
keeps their features), then sets a baseline of three healthy ones R times each way, interleaved, and
times setting it and one worker re-scoring every flight. Prints Markdown: medians, and the kept
features' size.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.engine import make_engine, session_factory
from app.db.migrate import upgrade
from app.db.models import FlightLog
from app.services import baselines
from app.services.ingest import ingest_upload
from app.sim.simulator import FlightOptions, simulate_flight
from app.worker import run_worker


def _rescore(settings: Settings, factory: sessionmaker[Session], airframe_id: int, base: list[int],
             drop: bool) -> tuple[float, float]:
    """Seconds to set the baseline, and per flight to re-score the airframe after it."""
    if drop:
        for path in settings.features_dir.glob("*.npz"):
            path.unlink()
    started = time.perf_counter()
    with factory() as session:
        baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id, log_ids=base,
                               note="", actor="bench")
    built = time.perf_counter()
    done = run_worker(settings, idle_exit=True, factory=factory)
    return built - started, (time.perf_counter() - built) / done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--flights", type=int, default=8)
    parser.add_argument("--duration", type=float, default=300.0, help="seconds per simulated flight")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(data_dir=Path(tmp, "data"), database_url=f"sqlite:///{tmp}/bench.db",
                            worker_poll_s=0.05)
        engine = make_engine(settings.db_url)
        upgrade(engine)
        factory = session_factory(engine)
        sizes = []
        for n in range(args.flights):
            path = Path(tmp, f"flight{n}.bin")
            simulate_flight(path, FlightOptions(duration_s=args.duration, seed=n + 1,
                                                imbalance_gmm=8.0 if n % 2 else 0.0))
            sizes.append(path.stat().st_size)
            with factory() as session:
                ingest_upload(session=session, settings=settings, chunks=[path.read_bytes()],
                              filename=path.name, airframe_name="bench quad", uploader="bench")
            path.unlink()
        run_worker(settings, idle_exit=True, factory=factory)
        with factory() as session:
            logs = list(session.scalars(select(FlightLog).order_by(FlightLog.id)))
            airframe_id = logs[0].airframe_id
            assert airframe_id is not None
            base = [logs[0].id, logs[2].id, logs[4].id]  # three healthy flights
        kept = [p.stat().st_size for p in settings.features_dir.glob("*.npz")]
        features_s, logs_s = [], []
        for _ in range(args.runs):  # interleaved, so both ways see the same machine state
            features_s.append(_rescore(settings, factory, airframe_id, base, drop=False))
            logs_s.append(_rescore(settings, factory, airframe_id, base, drop=True))
        engine.dispose()
    print(f"{args.flights} simulated flights of {args.duration:.0f} s at 400 Hz, logs of "
          f"{statistics.median(sizes) / 1e6:.1f} MB, kept features {statistics.median(kept) / 1e6:.2f} MB "
          f"(medians); one worker, SQLite; median of {args.runs} runs")
    print()
    print("| from | setting a baseline of 3 flights, s | re-scoring, s per flight |")
    print("|---|---:|---:|")
    for label, runs in (("the kept features", features_s), ("the logs (features removed)", logs_s)):
        print(f"| {label} | {statistics.median(r[0] for r in runs):.3f} | "
              f"{statistics.median(r[1] for r in runs):.3f} |")


if __name__ == "__main__":
    main()
