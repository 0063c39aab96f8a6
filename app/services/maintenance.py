"""The maintenance log of an airframe: what a crew did, when, to which motor. A propeller or motor change
retires the active baseline (it describes vibration that is gone): flights after it are not scored
until the next healthy flights make a new baseline, and they say so."""

from __future__ import annotations

from datetime import datetime, timedelta

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db.models import Baseline, MaintenanceEvent, utcnow
from app.errors import InputError
from app.services import airframes, audit

KINDS = {"propeller": "propeller changed", "motor": "motor changed", "inspection": "inspected",
         "other": "other work"}
CHANGES = frozenset({"propeller", "motor"})  # they change what the baseline describes
MAX_NOTE_CHARS = 2000
MAX_ROTOR = 12
PAGE_EVENTS = 20
CLOCK_SLACK = timedelta(minutes=10)  # a crew's phone clock a little ahead is not "the future"


def record(*, session: Session, airframe_id: int, kind: str, rotor: int | None, note: str,
           done_at: datetime | None, actor: str | None) -> MaintenanceEvent:
    """Keep one event (the caller's write transaction, committed here); a change retires the active
    baseline. InputError for an unknown kind, a motor number out of range, a long note or a future date."""
    if kind not in KINDS:
        raise InputError(f"the kind of work must be one of {', '.join(KINDS)}, not {kind!r}")
    if rotor is not None and not 1 <= rotor <= MAX_ROTOR:
        raise InputError(f"the motor number must be 1 to {MAX_ROTOR}")
    if len(note) > MAX_NOTE_CHARS:
        raise InputError(f"the note is longer than {MAX_NOTE_CHARS} characters")
    now = utcnow()
    when = done_at or now
    if when.tzinfo is None:
        raise InputError("the date of the work needs a time zone (e.g. 2026-12-20T09:30:00Z)")
    if when > now + CLOCK_SLACK:
        raise InputError("the work cannot be done in the future")
    airframe = airframes.get(session=session, airframe_id=airframe_id, lock=True)  # vs. a baseline set now
    event = MaintenanceEvent(airframe_id=airframe.id, kind=kind, rotor=rotor, note=note.strip(), done_at=when,
                             created_by=actor, created_at=now)
    if kind in CHANGES:
        active = session.scalar(select(Baseline).where(Baseline.airframe_id == airframe.id, Baseline.active))
        if active is not None:
            active.active = False
            event.retired_baseline_id = active.id
    session.add(event)
    session.flush()
    audit.record(session=session, actor=actor, action="maintenance", target=f"airframe {airframe.id}",
                 detail={"event": event.id, "kind": kind, "rotor": rotor,
                         "retired_baseline": event.retired_baseline_id})
    session.commit()
    return event


def events(*, session: Session, airframe_id: int, before: int | None = None,
           limit: int = PAGE_EVENTS) -> list[MaintenanceEvent]:
    """The airframe's events, last recorded first; ``before``: only those recorded before that event."""
    query = select(MaintenanceEvent).where(MaintenanceEvent.airframe_id == airframe_id)
    if before is not None:
        query = query.where(MaintenanceEvent.id < before)
    return list(session.scalars(query.order_by(MaintenanceEvent.id.desc()).limit(limit)))


def last_change(*, session: Session, airframe_id: int) -> MaintenanceEvent | None:
    """The latest propeller or motor change, by when it was done."""
    return session.scalar(select(MaintenanceEvent).where(
        MaintenanceEvent.airframe_id == airframe_id, MaintenanceEvent.kind.in_(CHANGES))
        .order_by(MaintenanceEvent.done_at.desc(), MaintenanceEvent.id.desc()).limit(1))


def retired_by(*, session: Session, airframe_id: int) -> str | None:
    """The change that retired the airframe's last baseline, in words, while no new one is active."""
    if session.scalar(select(Baseline.id).where(Baseline.airframe_id == airframe_id, Baseline.active)):
        return None
    change = last_change(session=session, airframe_id=airframe_id)
    return describe(change) if change is not None and change.retired_baseline_id is not None else None


def describe(event: MaintenanceEvent) -> str:
    """In crew words: "propeller changed on motor 2 on 2026-12-20"."""
    motor = f" on motor {event.rotor}" if event.rotor else ""
    return f"{KINDS.get(event.kind, event.kind)}{motor} on {event.done_at:%Y-%m-%d}"
