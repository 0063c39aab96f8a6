"""What pages and the API show, read from stored results only: the fleet, an airframe's history,
one flight. Nothing here reads a log or recomputes a score."""

from __future__ import annotations

import base64
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import and_, func, or_, select
from sqlalchemy.orm import Session, selectinload

from app.db.models import Airframe, Analysis, ApiToken, AxisResult, Baseline, FlightLog, Job, User
from app.errors import InputError, NotFoundError
from app.services import airframes
from app.services.fleet_summary import fleet_rows

SEVERITY = {"fault": 3, "suspect": 2, "unknown": 1, "healthy": 0}
TREND_FLIGHTS = 8
PAGE_FLIGHTS = 100  # an airframe's flights per page of its history
UNASSIGNED_SHOWN = 50  # logs without an airframe listed on the fleet page


@dataclass(frozen=True)
class FlightEntry:
    log: FlightLog
    analysis: Analysis | None  # the latest one
    status: str  # queued | running | done | failed: of the log's latest job
    error: str | None = None  # why the latest job failed, when it did

    @property
    def when(self) -> datetime:
        return self.log.flown_at

    @property
    def verdict(self) -> str:
        return self.analysis.verdict if self.analysis is not None else "unknown"

    def axis(self, axis: str) -> AxisResult | None:
        """The latest analysis' result on ``axis`` (x, y or z), if it has one."""
        if self.analysis is None:
            return None
        return next((a for a in self.analysis.axes if a.axis == axis), None)

    def similarity(self, axis: str) -> float | None:
        found = self.axis(axis)
        return None if found is None else found.similarity


@dataclass(frozen=True)
class AirframeSummary:
    airframe: Airframe
    flights: int
    last: FlightEntry | None
    trend: list[str]  # verdicts of the latest flights, oldest first
    has_baseline: bool

    @property
    def verdict(self) -> str:
        return self.last.verdict if self.last is not None else "unknown"


@dataclass(frozen=True)
class AirframeHistory:
    airframe: Airframe
    flights: list[FlightEntry]  # newest first: one page of them
    baselines: list[Baseline]  # newest first; the active one is marked
    total: int = 0  # flights of the airframe, on every page
    next: str | None = None  # the cursor of the page after this one; None: this is the last


def _latest(model: type[Analysis] | type[Job], log_ids: list[int]) -> Any:
    return select(func.max(model.id)).where(model.log_id.in_(log_ids)).group_by(model.log_id)


def entries(session: Session, logs: Sequence[FlightLog]) -> list[FlightEntry]:
    """The logs with their latest analysis (and its axes) and latest job, in three statements whatever
    the number of logs and of analyses each has had (every re-score adds one)."""
    ids = [log.id for log in logs]
    if not ids:
        return []
    analyses = {a.log_id: a for a in session.scalars(
        select(Analysis).where(Analysis.id.in_(_latest(Analysis, ids))).options(selectinload(Analysis.axes)))}
    latest_jobs = {j.log_id: j for j in session.scalars(select(Job).where(Job.id.in_(_latest(Job, ids))))}
    out = []
    for log in logs:
        analysis, job = analyses.get(log.id), latest_jobs.get(log.id)
        # a log queued again for re-scoring shows as queued until it is done
        status = job.status if job is not None else ("done" if analysis is not None else "queued")
        out.append(FlightEntry(log, analysis, status, job.last_error if status == "failed" and job else None))
    return out


def flight(*, session: Session, log_id: int) -> FlightEntry:
    log = session.get(FlightLog, log_id)
    if log is None:
        raise NotFoundError(f"no log {log_id}")
    return entries(session, [log])[0]


def _summaries(session: Session, airframe_id: int | None = None) -> list[AirframeSummary]:
    found = fleet_rows(session=session, trend_flights=TREND_FLIGHTS, airframe_id=airframe_id)
    rows = []
    for airframe in found.airframes:
        ranked = found.ranked.get(airframe.id, [])
        last = None
        if ranked:
            newest = ranked[0]
            analysis = found.analyses.get(newest.analysis_id) if newest.analysis_id is not None else None
            status = newest.job_status or ("done" if analysis is not None else "queued")
            last = FlightEntry(found.logs[newest.log_id], analysis, status)
        trend = [r.verdict or "unknown" for r in reversed(ranked)]
        rows.append(AirframeSummary(airframe, ranked[0].flights if ranked else 0, last, trend,
                                    airframe.id in found.with_baseline))
    return rows


def fleet(*, session: Session) -> list[AirframeSummary]:
    """One row per airframe, worst latest verdict first, then the most recently flown; in a fixed number
    of statements (app.services.fleet_summary)."""
    return sorted(_summaries(session), key=lambda r: (-SEVERITY[r.verdict],
                                                      -(r.last.when.timestamp() if r.last else 0.0),
                                                      r.airframe.name))


def summary(*, session: Session, airframe_id: int) -> AirframeSummary:
    """One airframe as ``fleet`` shows it; NotFoundError when there is none."""
    found = _summaries(session, airframe_id)
    if not found:
        raise NotFoundError(f"no airframe {airframe_id}")
    return found[0]


@dataclass(frozen=True)
class Unassigned:
    newest: list[FlightEntry]  # at most UNASSIGNED_SHOWN, newest first
    total: int


def unassigned(*, session: Session) -> Unassigned:
    """The newest logs that name no board and got no airframe name at upload, and how many there are."""
    page = history_page(session, None, None, UNASSIGNED_SHOWN)
    return Unassigned(page[0], _count(session, None))


def _cursor(entry: FlightEntry) -> str:
    return base64.urlsafe_b64encode(f"{entry.when.isoformat()}|{entry.log.id}".encode()).decode()


def _position(cursor: str) -> tuple[datetime, int]:
    try:
        when, log_id = base64.urlsafe_b64decode(cursor.encode()).decode().split("|")
        return datetime.fromisoformat(when), int(log_id)
    except ValueError:
        raise InputError("the cursor is not one this server gave out; start again from the first page"
                         ) from None


def history_page(session: Session, airframe_id: int | None, before: str | None,
                 limit: int) -> tuple[list[FlightEntry], str | None]:
    """``limit`` logs of an airframe (None: of none) newest first, below the cursor ``before``, with their
    analyses, axes and jobs, in four statements; and the cursor of the next page, if there is one."""
    when = FlightLog.flown_at
    query = select(FlightLog).where(FlightLog.airframe_id == airframe_id)
    if before is not None:
        at, log_id = _position(before)
        query = query.where(or_(when < at, and_(when == at, FlightLog.id < log_id)))
    logs = session.scalars(query.order_by(when.desc(), FlightLog.id.desc()).limit(limit + 1)).all()
    page = entries(session, logs[:limit])
    return page, _cursor(page[-1]) if len(logs) > limit else None


def _count(session: Session, airframe_id: int | None) -> int:
    return session.scalar(select(func.count()).select_from(FlightLog)
                          .where(FlightLog.airframe_id == airframe_id)) or 0


def history(*, session: Session, airframe_id: int, before: str | None = None,
            limit: int = PAGE_FLIGHTS) -> AirframeHistory:
    """One page of an airframe's flights, newest first, with their latest verdicts (``before``: the
    ``next`` cursor of the page above it), and its baselines; a fixed number of statements."""
    airframe = airframes.get(session=session, airframe_id=airframe_id)
    baselines = sorted(airframe.baselines, key=lambda b: b.id, reverse=True)
    page, cursor = history_page(session, airframe_id, before, limit)
    return AirframeHistory(airframe, page, baselines, _count(session, airframe_id), cursor)


def counts(*, session: Session) -> dict[str, int]:
    """Queued and running jobs, for the fleet page's header: read from the claim index, never counting
    the done ones (every analysis and re-score leaves one)."""
    rows = session.execute(select(Job.status, func.count()).where(Job.status.in_(("queued", "running")))
                           .group_by(Job.status))
    return dict(rows.all())  # rows are tuples; Result.tuples() is deprecated in SQLAlchemy 2.1


def flights(*, session: Session, log_ids: list[int]) -> list[FlightEntry]:
    """The given logs in the order asked; ids of logs that do not exist are left out."""
    rows = {log.id: log for log in session.scalars(select(FlightLog).where(FlightLog.id.in_(log_ids)))}
    return entries(session, [rows[i] for i in dict.fromkeys(log_ids) if i in rows])


def baseline(*, session: Session, baseline_id: int | None) -> Baseline | None:
    """A stored baseline (None when an analysis had none, or it was deleted since)."""
    return session.get(Baseline, baseline_id) if baseline_id is not None else None


def airframe_names(*, session: Session) -> list[tuple[int, str]]:
    """Every airframe's id and name, by name: for choosing one in a form."""
    rows = session.execute(select(Airframe.id, Airframe.name).order_by(Airframe.name))
    return [(i, name) for i, name in rows]


def all_users(*, session: Session) -> list[User]:
    """Every user, by name."""
    return list(session.scalars(select(User).order_by(User.name)))


def user(*, session: Session, user_id: int) -> User:
    """One user; NotFoundError when there is none."""
    row = session.get(User, user_id)
    if row is None:
        raise NotFoundError(f"no user {user_id}")
    return row


def all_tokens(*, session: Session) -> list[ApiToken]:
    """Every API token, revoked ones too, newest first (only their prefix is known)."""
    return list(session.scalars(select(ApiToken).order_by(ApiToken.id.desc())))
