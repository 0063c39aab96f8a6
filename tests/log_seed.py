"""Logs seeded straight through the models, with every field the log list filters on: latest verdicts
(after a re-score), latest job states, airframes, uploaders, file names and flight times in known cycles."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import insert, select
from sqlalchemy.orm import Session, sessionmaker

from app.db.models import Airframe, Analysis, FlightLog, Job

START = datetime(2026, 3, 1, tzinfo=UTC)
VERDICT_CYCLE = ["healthy", "suspect", "fault", "healthy", None]  # None: never analysed
JOB_CYCLE = ["done", "done", "failed", "queued", None, "running"]  # None: no job row


def seed_logs(factory: sessionmaker[Session], count: int, first: int = 0) -> list[dict[str, Any]]:
    """``count`` logs with what every filter looks at; returns the truth per log, newest id first."""
    with factory() as session:
        frames = list(session.scalars(select(Airframe.id).order_by(Airframe.id)))
        if not frames:
            session.add_all([Airframe(name=f"quad {k}") for k in range(3)])
            session.flush()
            frames = list(session.scalars(select(Airframe.id).order_by(Airframe.id)))
        rows = [{"sha256": f"{first + n:064d}", "original_name": f"Flight_{first + n:05d}.BIN" if n % 7
                 else f"hover_{first + n}.tlog", "size_bytes": 1, "format": "dataflash-bin",
                 "uploader": "ci" if n % 3 else "ana", "uploaded_at": START + timedelta(minutes=first + n),
                 "flown_at": START + timedelta(hours=(first + n) % 500),
                 "airframe_id": None if n % 4 == 3 else frames[n % 3]} for n in range(count)]
        session.execute(insert(FlightLog), rows)
        shas = [r["sha256"] for r in rows]
        logs = list(session.scalars(select(FlightLog).where(FlightLog.sha256.in_(shas))))
        truth = []
        analyses, jobs = [], []
        for log in logs:
            n = int(log.sha256)
            verdict, job = VERDICT_CYCLE[n % len(VERDICT_CYCLE)], JOB_CYCLE[n % len(JOB_CYCLE)]
            if verdict is not None:  # re-scored once: the latest analysis counts
                analyses += [{"log_id": log.id, "engine_version": "0.5", "params": {}, "status": "ok",
                              "verdict": v, "reason": "", "hover_windows": []} for v in ("fault", verdict)]
            if job is not None:
                jobs += [{"kind": "analyze", "log_id": log.id, "status": s} for s in ("failed", job)]
            status = job if job is not None else ("done" if verdict is not None else "queued")
            truth.append({"id": log.id, "airframe_id": log.airframe_id, "verdict": verdict or "unknown",
                          "status": status, "flown_at": log.flown_at, "uploader": log.uploader,
                          "file": log.original_name})
        if analyses:
            session.execute(insert(Analysis), analyses)
        if jobs:
            session.execute(insert(Job), jobs)
        session.commit()
    return sorted(truth, key=lambda t: -t["id"])
