"""Airframes: found by the board identity a log carries, or by the name given at upload."""

from __future__ import annotations

import re
import unicodedata

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from app.db.models import Airframe, Baseline, FlightLog, Job, MaintenanceEvent
from app.errors import ConflictError, InputError, NotFoundError
from app.services import audit, baselines, jobs

MAX_NAME_CHARS = 64
_NAME = re.compile(r"[\w .,:()#/+-]+")


def clean_name(name: str) -> str:
    """An airframe name as stored: trimmed, normalised; InputError for anything a page could not show
    plainly (control characters, markup, over MAX_NAME_CHARS)."""
    text = unicodedata.normalize("NFKC", name).strip()
    if not text:
        raise InputError("the airframe name is empty")
    if len(text) > MAX_NAME_CHARS:
        raise InputError(f"the airframe name is longer than {MAX_NAME_CHARS} characters")
    if not _NAME.fullmatch(text):
        raise InputError("the airframe name may hold letters, digits, spaces and . , : ( ) # / + - _ only")
    return text


def get(*, session: Session, airframe_id: int, lock: bool = False) -> Airframe:
    """The airframe; with ``lock``, its row locked until the transaction ends (PostgreSQL: writes that
    decide what its active baseline is take turns; SQLite has one writer at a time anyway)."""
    airframe = session.get(Airframe, airframe_id, with_for_update=lock, populate_existing=lock)
    if airframe is None:
        raise NotFoundError(f"no airframe {airframe_id}")
    return airframe


def by_name(*, session: Session, name: str, create: bool) -> Airframe | None:
    """The airframe called ``name`` (cleaned); created when asked and missing."""
    cleaned = clean_name(name)
    airframe = session.scalar(select(Airframe).where(Airframe.name == cleaned))
    if airframe is None and create:
        airframe = Airframe(name=cleaned)
        session.add(airframe)
        session.flush()
    return airframe


def for_board(*, session: Session, board_id: str, name_hint: str, frame: str | None,
              firmware: str | None) -> Airframe:
    """The airframe of a flight controller board, created on its first log under a free name."""
    airframe = session.scalar(select(Airframe).where(Airframe.board_id == board_id))
    if airframe is None:
        name, n = name_hint, 1
        while session.scalar(select(Airframe.id).where(Airframe.name == name)) is not None:
            n += 1
            name = f"{name_hint} ({n})"
        airframe = Airframe(name=name, board_id=board_id)
        session.add(airframe)
    airframe.frame = frame or airframe.frame
    airframe.firmware = firmware or airframe.firmware
    session.flush()
    return airframe


def assign_log(*, session: Session, log_id: int, name: str, actor: str | None,
               max_attempts: int = 3) -> Airframe:
    """Put a log whose board is unknown on the airframe called ``name`` (made when new), and queue it
    to be scored there. ConflictError for a log whose board decides its airframe (merge the airframes
    instead) or that a baseline was made from (that baseline's record of its flights would change)."""
    log = session.get(FlightLog, log_id)
    if log is None:
        raise NotFoundError(f"no log {log_id}")
    if log.airframe is not None and log.airframe.board_id is not None:
        raise ConflictError("the board in this log decides its airframe; merge the two airframes instead")
    used = baselines.made_from(session, log_id)
    if used is not None:
        raise ConflictError(used)
    airframe = by_name(session=session, name=name, create=True)
    assert airframe is not None
    if log.airframe_id == airframe.id:
        return airframe
    audit.record(session=session, actor=actor, action="assign", target=f"log {log_id}",
                 detail={"from": log.airframe_id, "to": airframe.id})
    log.airframe_id = airframe.id
    queued = session.scalar(select(Job.id).where(Job.log_id == log_id, Job.status == "queued"))
    if queued is None:
        jobs.enqueue(session=session, log_id=log_id, max_attempts=max_attempts, priority=jobs.NEW_FLIGHT)
    session.flush()
    return airframe


def rename(*, session: Session, airframe_id: int, name: str, actor: str | None) -> Airframe:
    """Give an airframe a new, unused name."""
    airframe = get(session=session, airframe_id=airframe_id)
    cleaned = clean_name(name)
    taken = session.scalar(select(Airframe.id).where(Airframe.name == cleaned, Airframe.id != airframe_id))
    if taken is not None:
        raise ConflictError(f"another airframe is already called {cleaned!r}")
    audit.record(session=session, actor=actor, action="rename", target=f"airframe {airframe_id}",
                 detail={"from": airframe.name, "to": cleaned})
    airframe.name = cleaned
    return airframe


def merge(*, session: Session, keep_id: int, drop_id: int, actor: str | None,
          max_attempts: int = 3) -> Airframe:
    """Two airframes that are the same drone: every log, baseline and maintenance event of ``drop_id``
    moves to ``keep_id``, which keeps its own active baseline; ``drop_id`` is deleted, and the moved
    flights are queued to be scored against the baseline they now fall under."""
    if keep_id == drop_id:
        raise InputError("an airframe cannot be merged into itself")
    # both rows locked first, as every write that decides an airframe's baselines takes its row first
    keep = get(session=session, airframe_id=keep_id, lock=True)
    drop = get(session=session, airframe_id=drop_id, lock=True)
    if keep.board_id and drop.board_id and keep.board_id != drop.board_id:
        raise ConflictError("the two airframes carry different flight controller boards")
    keep_has_active = session.scalar(
        select(Baseline.id).where(Baseline.airframe_id == keep_id, Baseline.active)) is not None
    # counted, not loaded: a loaded collection would still hold the moved baselines when ``drop`` is
    # deleted, and the delete would clear their airframe
    moved = session.scalar(select(func.count()).where(Baseline.airframe_id == drop_id))
    # one still being built would replace keep's active baseline once built, unasked
    baselines.fail_building(session=session, airframe_id=drop_id,
                            error=f"its airframe was merged into {keep.name!r} before it was built; "
                                  "set the baseline again there")
    session.execute(
        update(Baseline).where(Baseline.airframe_id == drop_id)
        .values(airframe_id=keep_id, **({"active": False} if keep_has_active else {}))
    )
    moved_logs = list(session.scalars(select(FlightLog.id).where(FlightLog.airframe_id == drop_id)))
    session.execute(update(FlightLog).where(FlightLog.airframe_id == drop_id).values(airframe_id=keep_id))
    session.execute(update(MaintenanceEvent).where(MaintenanceEvent.airframe_id == drop_id)
                    .values(airframe_id=keep_id))  # the drone's maintenance log goes with its flights
    if keep_has_active:  # a queued job reads the airframe when it runs: it is up to date already
        queued = set(session.scalars(select(Job.log_id).where(Job.status == "queued",
                                                              Job.log_id.in_(moved_logs))))
        for log_id in moved_logs:
            if log_id not in queued:
                jobs.enqueue(session=session, log_id=log_id, max_attempts=max_attempts, priority=jobs.RESCORE)
    board = drop.board_id
    audit.record(session=session, actor=actor, action="merge", target=f"airframe {keep_id}",
                 detail={"merged": drop_id, "merged_name": drop.name, "baselines": moved})
    session.delete(drop)
    session.flush()
    keep.board_id = keep.board_id or board
    return keep
