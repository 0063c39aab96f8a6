"""Where one re-scoring job's time goes: loading a flight's kept features, scoring them, drawing and
storing its three pictures.

    python bench/rescore_parts.py [--duration 300] [--runs 5]

Two simulated 400 Hz flights (a healthy baseline, 8 g*mm on rotor 1) ingested and analysed by a worker
on SQLite, the baseline set from the first; then each part of a job on the second, in-process, medians
of RUNS. Prints Markdown.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from sqlalchemy import select
from timing import median_ms

from app.analysis.pipeline import score_features
from app.analysis.render import render_axis_png
from app.config import Settings
from app.db.engine import make_engine, session_factory
from app.db.migrate import upgrade
from app.db.models import Baseline, FlightLog
from app.services import baselines, kept_features
from app.services.analyses import _engine_baseline, _images
from app.services.ingest import ingest_upload
from app.sim.simulator import FlightOptions, simulate_flight
from app.worker import run_worker


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--duration", type=float, default=300.0)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(data_dir=Path(tmp, "data"), database_url=f"sqlite:///{tmp}/bench.db")
        engine = make_engine(settings.db_url)
        upgrade(engine)
        factory = session_factory(engine)
        for n, gmm in enumerate((0.0, 8.0)):
            path = Path(tmp, f"f{n}.bin")
            simulate_flight(path, FlightOptions(duration_s=args.duration, seed=n + 1, imbalance_gmm=gmm))
            with factory() as session:
                ingest_upload(session=session, settings=settings, chunks=[path.read_bytes()],
                              filename=path.name, airframe_name="bench quad", uploader="bench")
        run_worker(settings, idle_exit=True, factory=factory)
        with factory() as session:
            first, second = list(session.scalars(select(FlightLog).order_by(FlightLog.id)))
            assert first.airframe_id is not None
            baselines.set_baseline(session=session, settings=settings, airframe_id=first.airframe_id,
                                   log_ids=[first.id], note="", actor="bench")
            stored = session.scalar(select(Baseline).where(Baseline.active))
            log_id = second.id
        run_worker(settings, idle_exit=True, factory=factory)
        rows = []
        ms, features = median_ms(lambda: kept_features.load(settings, log_id), args.runs)
        rows.append(("load the kept features", ms))
        ms, base = median_ms(lambda: _engine_baseline(stored), args.runs)
        rows.append(("read the stored baseline", ms))
        ms, result = median_ms(lambda: score_features(features, base), args.runs)
        rows.append(("score (three axes in threads, fine snowflakes, second opinion)", ms))
        ms, _ = median_ms(lambda: render_axis_png(result, base, "x", caption=False), args.runs)
        rows.append(("draw and encode one picture", ms))
        ms, _ = median_ms(lambda: _images(settings, log_id, result, base), args.runs)
        rows.append(("the three pictures, drawn and stored", ms))
        engine.dispose()
    print(f"One re-scoring job's parts, a {args.duration:.0f} s flight at 400 Hz; medians of {args.runs}.\n")
    print("| part | ms |\n|---|---:|")
    for label, ms in rows:
        print(f"| {label} | {ms:.1f} |")


if __name__ == "__main__":
    main()
