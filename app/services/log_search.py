"""Every stored log, filtered and in keyset pages, newest upload first: what fleet scripts page through.

A log's verdict and status are those of its latest analysis and job (a log never analysed is
``unknown``; one whose job is queued again for a re-score is ``queued``), as every page shows them. A
page takes a fixed number of statements whatever the number of logs, analyses and jobs.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import Select, case, func, select
from sqlalchemy.orm import Session, aliased
from sqlalchemy.sql.selectable import ScalarSelect

from app.db.models import Analysis, FlightLog, Job
from app.errors import InputError
from app.services.history import FlightEntry, entries

VERDICTS = ("healthy", "suspect", "fault", "unknown")
STATUSES = ("queued", "running", "done", "failed")


@dataclass(frozen=True)
class LogFilter:
    airframe_id: int | None = None
    unassigned: bool = False  # logs on no airframe (airframe_id must be None then)
    verdict: str | None = None
    status: str | None = None
    flown_after: datetime | None = None  # inclusive
    flown_before: datetime | None = None  # exclusive
    uploader: str | None = None  # exactly
    file: str | None = None  # a part of the file name, any case


def _cursor(log_id: int) -> str:
    return base64.urlsafe_b64encode(f"log|{log_id}".encode()).decode()


def _after(cursor: str) -> int:
    try:
        kind, log_id = base64.urlsafe_b64decode(cursor.encode()).decode().split("|")
        if kind != "log":
            raise ValueError(kind)
        return int(log_id)
    except ValueError:
        raise InputError("the cursor is not one this server gave out; start again from the first page"
                         ) from None


def _latest(model: type[Analysis] | type[Job], column: str) -> ScalarSelect[Any]:
    """``column`` of the log's latest analysis or job, as a subquery per log that the (log_id, id) index
    answers from its end: the database walks the logs newest first and stops at a page's worth (a join
    on every log's latest row, or an OR of EXISTS, makes it read them all)."""
    row = aliased(model)
    return (select(getattr(row, column)).where(row.log_id == FlightLog.id).order_by(row.id.desc()).limit(1)
            .correlate(FlightLog).scalar_subquery())


def _filtered(f: LogFilter) -> Select[FlightLog]:
    query = select(FlightLog)
    if f.unassigned:
        query = query.where(FlightLog.airframe_id.is_(None))
    elif f.airframe_id is not None:
        query = query.where(FlightLog.airframe_id == f.airframe_id)
    if f.flown_after is not None:
        query = query.where(FlightLog.flown_at >= f.flown_after)
    if f.flown_before is not None:
        query = query.where(FlightLog.flown_at < f.flown_before)
    if f.uploader is not None:
        query = query.where(FlightLog.uploader == f.uploader)
    if f.file:
        escaped = f.file.lower().replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
        query = query.where(func.lower(FlightLog.original_name).like(f"%{escaped}%", escape="\\"))
    if f.verdict is not None:  # a log never analysed is unknown, as FlightEntry says
        query = query.where(func.coalesce(_latest(Analysis, "verdict"), "unknown") == f.verdict)
    if f.status is not None:  # the latest job's; without a job, done once analysed, else queued
        analysed = select(Analysis.id).where(Analysis.log_id == FlightLog.id).correlate(FlightLog).exists()
        fallback = case((analysed, "done"), else_="queued")
        query = query.where(func.coalesce(_latest(Job, "status"), fallback) == f.status)
    return query


def logs_page(*, session: Session, where: LogFilter, after: str | None,
              limit: int) -> tuple[list[FlightEntry], str | None]:
    """``limit`` logs that match, newest upload first (by id: ids are given out in upload order, so the
    order never changes), after the cursor ``after``; and the cursor of the next page, if any."""
    if where.verdict is not None and where.verdict not in VERDICTS:
        raise InputError(f"verdict is one of {', '.join(VERDICTS)}")
    if where.status is not None and where.status not in STATUSES:
        raise InputError(f"status is one of {', '.join(STATUSES)}")
    query = _filtered(where)
    if after is not None:
        query = query.where(FlightLog.id < _after(after))
    logs = session.scalars(query.order_by(FlightLog.id.desc()).limit(limit + 1)).all()
    page = entries(session, logs[:limit])
    return page, _cursor(page[-1].log.id) if len(logs) > limit else None
