"""Baselines: healthy flights of one airframe, chosen by a maintainer. Built at once from the features
kept when each flight was analysed; when those cannot make it (missing, or cut otherwise), the baseline
is stored as ``building`` and a worker reads the logs (app.services.baseline_builds): the web server
never reads a log. Once built, it becomes the active one and re-scores the airframe's flights in the
background; the previous baseline stays in the history."""

from __future__ import annotations

from sqlalchemy import ColumnElement, func, select, update
from sqlalchemy.orm import Session

from app.analysis import ENGINE_VERSION
from app.analysis.document import baseline_dict
from app.analysis.pipeline import AnalysisConfig, baseline_from_features
from app.analysis.pipeline import Baseline as EngineBaseline
from app.analysis.stored import baseline_to_dict
from app.config import Settings
from app.db.engine import begin_write
from app.db.models import Airframe, Baseline, BaselineLog, FlightLog, Job
from app.errors import InputError, NotFoundError
from app.services import audit, jobs, kept_features, maintenance

MAX_NOTE_CHARS = 500
READY, BUILDING, FAILED = "ready", "building", "failed"


def flights(session: Session, airframe_id: int, ids: list[int]) -> tuple[Airframe, list[FlightLog]]:
    """The airframe (its row locked: a propeller change recorded meanwhile is waited for and seen) and
    the chosen flights of it, as stored now; NotFoundError or InputError otherwise."""
    airframe = session.get(Airframe, airframe_id, populate_existing=True, with_for_update=True)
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
    change = maintenance.last_change(session=session, airframe_id=airframe.id)
    older = [r.id for r in rows if change is not None and r.flown_at < change.done_at]
    if change is not None and older:
        raise InputError(f"log {older[0]} was flown before the {maintenance.describe(change)}: a baseline "
                         "is made from healthy flights flown since")
    return airframe, rows


def made_from(session: Session, log_id: int) -> str | None:
    """Why the log must stay as it is: a baseline was made, or is being built, from it (a failed one
    holds no flight); None otherwise."""
    found = session.execute(select(Baseline.id, Baseline.state).join(BaselineLog)
                            .where(BaselineLog.log_id == log_id, Baseline.state != FAILED)
                            .order_by(Baseline.id).limit(1)).first()
    if found is None:
        return None
    made = "is being built" if found.state == BUILDING else "was made"
    return f"baseline {found.id} {made} from this log; set a new baseline first"


def from_kept(settings: Settings, log_ids: list[int]) -> EngineBaseline | None:
    """The baseline from the flights' kept features, without reading their logs; None when a flight has
    none, or none cut as this baseline needs. AnalysisError when they hold too little hover."""
    kept = [kept_features.load(settings, log_id) for log_id in log_ids]
    found = [k for k in kept if k is not None]
    return baseline_from_features(found) if len(found) == len(kept) else None


def set_baseline(*, session: Session, settings: Settings, airframe_id: int, log_ids: list[int], note: str,
                 actor: str | None) -> Baseline:
    """Make the given flights of an airframe its baseline: active at once when their kept features make
    it, else ``building`` until a worker has read their logs.

    AnalysisError when the flights' kept features hold too little hover; nothing changes then.
    """
    ids = sorted(set(log_ids))
    if not ids:
        raise InputError("a baseline needs at least one flight")
    if len(note) > MAX_NOTE_CHARS:
        raise InputError(f"the note is longer than {MAX_NOTE_CHARS} characters")
    flights(session, airframe_id, ids)
    session.commit()  # the baseline is built outside any transaction
    engine = from_kept(settings, ids)
    # a fresh, writing transaction, and the flights read again: one may have been deleted, or the
    # airframe merged into another, while the baseline was built
    begin_write(session)
    airframe, rows = flights(session, airframe_id, ids)
    stored = Baseline(airframe_id=airframe.id, note=note.strip(), created_by=actor, active=False,
                      state=BUILDING, engine_version=ENGINE_VERSION, params=AnalysisConfig().as_dict(),
                      stats={}, reference={})
    stored.sources = [BaselineLog(log_id=r.id) for r in rows]
    session.add(stored)
    session.flush()
    # one still being built would replace this one once built: the newest choice stands
    fail_building(session=session, airframe_id=airframe.id, error=f"replaced by baseline {stored.id} before "
                  "it was built", besides=stored.id)
    if engine is None:
        jobs.enqueue_build(session=session, baseline_id=stored.id, max_attempts=settings.job_max_attempts)
    else:
        activate(session=session, settings=settings, stored=stored, engine=engine)
    audit.record(session=session, actor=actor, action="set_baseline", target=f"airframe {airframe.id}",
                 detail={"baseline": stored.id, "logs": ids, "note": stored.note, "state": stored.state})
    session.commit()
    return stored


def activate(*, session: Session, settings: Settings, stored: Baseline, engine: EngineBaseline) -> None:
    """Fill a building baseline with what the engine built, make it the airframe's active one and queue
    every flight of the airframe again, in the caller's writing transaction."""
    described = baseline_dict(engine)
    stored.engine_version, stored.params = ENGINE_VERSION, engine.config.as_dict()
    stored.stats = described["axes"]
    stored.reference, stored.details = baseline_to_dict(engine), {"strength": described["strength"]}
    session.execute(update(Baseline).where(Baseline.airframe_id == stored.airframe_id, Baseline.active)
                    .values(active=False))
    stored.active, stored.state, stored.error = True, READY, None
    # a running job may still score against the old baseline: only a queued one is up to date. Flights
    # before the last propeller or motor change keep their verdicts: they flew other propellers.
    change = maintenance.last_change(session=session, airframe_id=stored.airframe_id)
    airframe_flights = select(FlightLog.id).where(FlightLog.airframe_id == stored.airframe_id)
    if change is not None:
        airframe_flights = airframe_flights.where(FlightLog.flown_at >= change.done_at)
    queued = set(session.scalars(select(Job.log_id).where(Job.status == "queued",
                                                          Job.log_id.in_(airframe_flights))))
    for log_id in session.scalars(airframe_flights):
        if log_id not in queued:
            jobs.enqueue(session=session, log_id=log_id, max_attempts=settings.job_max_attempts,
                         priority=jobs.RESCORE)
    session.flush()


def fail(*, session: Session, baseline_id: int, error: str) -> None:
    """A building baseline that cannot be built, in the caller's transaction; the active one stays."""
    _fail(session, Baseline.id == baseline_id, error)


def fail_building(*, session: Session, airframe_id: int, error: str, besides: int | None = None) -> None:
    """Every baseline of the airframe still being built (but ``besides``) fails, in the caller's
    transaction."""
    _fail(session, (Baseline.airframe_id == airframe_id) & (Baseline.id != (besides or 0)), error)


def _fail(session: Session, which: ColumnElement[bool], error: str) -> None:
    session.execute(update(Baseline).where(which, Baseline.state == BUILDING)
                    .values(state=FAILED, error=error[:2000]))


def fail_unfinished(*, session: Session) -> None:
    """Baselines still marked building whose job ended without building them (it failed for good, or its
    worker stopped on the last attempt) fail with the job's error, in the caller's transaction."""
    open_job = (select(Job.id).where(Job.baseline_id == Baseline.id, Job.status.in_(("queued", "running")))
                .exists())
    last_error = (select(Job.last_error).where(Job.baseline_id == Baseline.id).order_by(Job.id.desc())
                  .limit(1).scalar_subquery())
    session.execute(update(Baseline).where(Baseline.state == BUILDING, ~open_job)
                    .values(state=FAILED, error=func.coalesce(last_error, "its build ended unfinished"))
                    .execution_options(synchronize_session=False))
