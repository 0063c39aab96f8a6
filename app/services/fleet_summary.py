"""The fleet page's rows in a fixed number of statements, however many flights the fleet holds.

Each airframe's flights are ranked newest first in the database (a window over flight_logs, joined to
each log's latest analysis and latest job), and only the top TREND_FLIGHTS of each come back: the
count, the latest flight and the trend. The latest flights' rows are then loaded in one query each.
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db.models import Airframe, Analysis, Baseline, FlightLog, Job


@dataclass(frozen=True)
class Ranked:
    airframe_id: int
    log_id: int
    rank: int  # 1: the newest flight of the airframe
    flights: int
    analysis_id: int | None
    verdict: str | None
    job_status: str | None


def _ranked(session: Session, limit: int, airframe_id: int | None) -> dict[int, list[Ranked]]:
    """Per airframe (every one, or the one asked for), its ``limit`` newest flights, newest first."""
    latest_analysis = (select(Analysis.log_id, func.max(Analysis.id).label("id"))
                       .group_by(Analysis.log_id).subquery())
    latest_job = select(Job.log_id, func.max(Job.id).label("id")).group_by(Job.log_id).subquery()
    when = FlightLog.flown_at
    ranked = (
        select(FlightLog.airframe_id, FlightLog.id.label("log_id"),
               func.row_number().over(partition_by=FlightLog.airframe_id,
                                      order_by=(when.desc(), FlightLog.id.desc())).label("rank"),
               func.count().over(partition_by=FlightLog.airframe_id).label("flights"),
               latest_analysis.c.id.label("analysis_id"), latest_job.c.id.label("job_id"))
        .outerjoin(latest_analysis, latest_analysis.c.log_id == FlightLog.id)
        .outerjoin(latest_job, latest_job.c.log_id == FlightLog.id)
        .where(FlightLog.airframe_id.is_not(None) if airframe_id is None
               else FlightLog.airframe_id == airframe_id)
        .subquery())
    statement = (select(ranked.c.airframe_id, ranked.c.log_id, ranked.c.rank, ranked.c.flights,
                        ranked.c.analysis_id, Analysis.verdict, Job.status)
                 .outerjoin(Analysis, Analysis.id == ranked.c.analysis_id)
                 .outerjoin(Job, Job.id == ranked.c.job_id)
                 .where(ranked.c.rank <= limit)
                 .order_by(ranked.c.airframe_id, ranked.c.rank))
    out: dict[int, list[Ranked]] = {}
    for airframe_id, log_id, rank, flights, analysis_id, verdict, status in session.execute(statement):
        out.setdefault(airframe_id, []).append(
            Ranked(airframe_id, log_id, rank, flights, analysis_id, verdict, status))
    return out


@dataclass(frozen=True)
class FleetRows:
    airframes: list[Airframe]
    ranked: dict[int, list[Ranked]]  # per airframe id, newest first, at most the trend's length
    logs: dict[int, FlightLog]  # the newest flight of each airframe, by id
    analyses: dict[int, Analysis]  # their latest analyses, by id
    with_baseline: set[int]


def fleet_rows(*, session: Session, trend_flights: int, airframe_id: int | None = None) -> FleetRows:
    """Everything the fleet page shows (of one airframe, when asked), in five statements."""
    ranked = _ranked(session, trend_flights, airframe_id)
    newest = [rows[0] for rows in ranked.values()]
    logs = {log.id: log for log in session.scalars(
        select(FlightLog).where(FlightLog.id.in_([r.log_id for r in newest])))}
    analysis_ids = [r.analysis_id for r in newest if r.analysis_id is not None]
    analyses = {a.id: a for a in session.scalars(select(Analysis).where(Analysis.id.in_(analysis_ids)))}
    with_baseline = set(session.scalars(select(Baseline.airframe_id).where(Baseline.active)))
    frames = select(Airframe) if airframe_id is None else select(Airframe).where(Airframe.id == airframe_id)
    return FleetRows(list(session.scalars(frames)), ranked, logs, analyses, with_baseline)
