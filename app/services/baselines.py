"""Baselines: healthy flights of one airframe, chosen by a maintainer, built from the features kept
when each flight was analysed (its log is read only when they are missing or cut otherwise); setting
one re-scores the airframe's flights in the background, and the previous baseline stays in the history."""

from __future__ import annotations

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from app.analysis import ENGINE_VERSION
from app.analysis.document import baseline_dict
from app.analysis.pipeline import Baseline as EngineBaseline
from app.analysis.pipeline import baseline_from_features, build_baseline
from app.analysis.stored import baseline_to_dict
from app.config import Settings
from app.db.engine import begin_write
from app.db.models import Airframe, Baseline, BaselineLog, FlightLog, Job
from app.errors import InputError, LogFormatError, NotFoundError
from app.logs import FlightLog as ParsedLog
from app.logs import read_log
from app.services import audit, jobs, kept_features, maintenance
from app.store import blob_key, open_store

MAX_NOTE_CHARS = 500


def _flights(session: Session, airframe_id: int, ids: list[int]) -> tuple[Airframe, list[FlightLog]]:
    """The airframe and the chosen flights of it, as stored now; NotFoundError or InputError otherwise."""
    airframe = session.get(Airframe, airframe_id, populate_existing=True)
    if airframe is None:
        raise NotFoundError(f"no airframe {airframe_id}")
    rows = list(session.scalars(select(FlightLog).where(FlightLog.id.in_(ids)).order_by(FlightLog.id)
                                .execution_options(populate_existing=True)))
    missing = sorted(set(ids) - {r.id for r in rows})
    if missing:
        raise NotFoundError(f"no log {missing[0]}")
    foreign = [r.id for r in rows if r.airframe_id != airframe.id]
    if foreign:
        raise InputError(f"log {foreign[0]} is not a flight of airframe {airframe.name!r}")
    return airframe, rows


def _from_kept(settings: Settings, rows: list[FlightLog]) -> EngineBaseline | None:
    """The baseline from the flights' kept features, without reading their logs; None when a flight has
    none, or none cut as this baseline needs."""
    kept = [kept_features.load(settings, row.id) for row in rows]
    found = [k for k in kept if k is not None]
    return baseline_from_features(found) if len(found) == len(kept) else None


def _read(settings: Settings, rows: list[FlightLog]) -> list[ParsedLog]:
    parsed, store = [], open_store(settings)
    for row in rows:
        try:
            with store.local_copy(blob_key(row.sha256)) as path:
                parsed.append(read_log(path))
        except FileNotFoundError:
            raise InputError(f"log {row.id} cannot be a baseline: its file is missing from {store.where} "
                             "(`propwatch check` lists such logs; upload the file again to restore it)"
                             ) from None
        except LogFormatError as err:
            raise InputError(f"log {row.id} cannot be a baseline: {err}") from None
    return parsed


def set_baseline(*, session: Session, settings: Settings, airframe_id: int, log_ids: list[int], note: str,
                 actor: str | None) -> Baseline:
    """Make the given flights of an airframe its active baseline and queue every flight of it again.

    AnalysisError when the flights hold too little hover; nothing changes then.
    """
    ids = sorted(set(log_ids))
    airframe, rows = _flights(session, airframe_id, ids)
    if not ids:
        raise InputError("a baseline needs at least one flight")
    if len(note) > MAX_NOTE_CHARS:
        raise InputError(f"the note is longer than {MAX_NOTE_CHARS} characters")
    change = maintenance.last_change(session=session, airframe_id=airframe.id)
    older = [r.id for r in rows if change is not None and r.flown_at < change.done_at]
    if change is not None and older:
        raise InputError(f"log {older[0]} was flown before the {maintenance.describe(change)}: a baseline "
                         "is made from healthy flights flown since")
    session.commit()  # the baseline is built outside any transaction
    engine = _from_kept(settings, rows) or build_baseline(_read(settings, rows))
    described = baseline_dict(engine)
    stats, strength = described["axes"], described["strength"]
    # a fresh, writing transaction, and the flights read again: one may have been deleted, or the
    # airframe merged into another, while the baseline was built
    begin_write(session)
    airframe, rows = _flights(session, airframe_id, ids)
    change = maintenance.last_change(session=session, airframe_id=airframe.id)
    session.execute(update(Baseline).where(Baseline.airframe_id == airframe.id, Baseline.active)
                    .values(active=False))
    stored = Baseline(airframe_id=airframe.id, note=note.strip(), created_by=actor, active=True,
                      engine_version=ENGINE_VERSION, params=engine.config.as_dict(), stats=stats,
                      reference=baseline_to_dict(engine), details={"strength": strength})
    stored.sources = [BaselineLog(log_id=r.id) for r in rows]
    session.add(stored)
    # a running job may still score against the old baseline: only a queued one is up to date. Flights
    # before the last propeller or motor change keep their verdicts: they flew other propellers.
    flights = select(FlightLog.id).where(FlightLog.airframe_id == airframe.id)
    if change is not None:
        flights = flights.where(FlightLog.flown_at >= change.done_at)
    queued = set(session.scalars(select(Job.log_id).where(Job.status == "queued", Job.log_id.in_(flights))))
    for log_id in session.scalars(flights):
        if log_id not in queued:
            jobs.enqueue(session=session, log_id=log_id, max_attempts=settings.job_max_attempts,
                         priority=jobs.RESCORE)
    session.flush()
    audit.record(session=session, actor=actor, action="set_baseline", target=f"airframe {airframe.id}",
                 detail={"baseline": stored.id, "logs": ids, "note": stored.note})
    session.commit()
    return stored
