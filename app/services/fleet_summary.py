"""The fleet page's rows in a fixed number of statements, however many flights the fleet holds.

Each airframe's TREND_FLIGHTS newest flights come back with their latest analysis and job, and its
count of flights beside: the latest flight and the trend. The latest flights' rows are then loaded in
one query each.
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy import func, select, true
from sqlalchemy.orm import Session, aliased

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
    """Per airframe (every one, or the one asked for), its ``limit`` newest flights, newest first.

    Every part is read from an index, so the cost follows the number of airframes, not of flights:
    each airframe's newest flights from (airframe_id, flown_at, id), each one's latest analysis and job
    from (log_id, id), the counts from (airframe_id, ...) alone.
    """
    frames = select(Airframe.id)
    frame = (frames if airframe_id is None else frames.where(Airframe.id == airframe_id)).subquery()
    log = aliased(FlightLog)
    newest = (select(log.id, log.flown_at).where(log.airframe_id == frame.c.id)
              .order_by(log.flown_at.desc(), log.id.desc()).limit(limit))
    if session.get_bind().dialect.name == "postgresql":  # its planner needs the lateral join spelled out
        top = newest.lateral()
        pairs = (select(frame.c.id.label("airframe_id"), top.c.id.label("log_id"), top.c.flown_at)
                 .join(top, true()))
    else:  # SQLite has no LATERAL, and walks the index per airframe for the correlated IN
        ids = newest.with_only_columns(log.id).correlate(frame).scalar_subquery()
        pairs = (select(frame.c.id.label("airframe_id"), FlightLog.id.label("log_id"), FlightLog.flown_at)
                 .join(FlightLog, FlightLog.id.in_(ids)))
    flights = pairs.subquery()
    latest_analysis = select(func.max(Analysis.id)).where(Analysis.log_id == flights.c.log_id)
    latest_job = select(func.max(Job.id)).where(Job.log_id == flights.c.log_id)
    picked = select(flights, latest_analysis.scalar_subquery().label("analysis_id"),
                    latest_job.scalar_subquery().label("job_id")).subquery()
    statement = (select(picked.c.airframe_id, picked.c.log_id, picked.c.analysis_id, Analysis.verdict,
                        Job.status)
                 .outerjoin(Analysis, Analysis.id == picked.c.analysis_id)
                 .outerjoin(Job, Job.id == picked.c.job_id)
                 .order_by(picked.c.airframe_id, picked.c.flown_at.desc(), picked.c.log_id.desc()))
    counted = select(FlightLog.airframe_id, func.count()).group_by(FlightLog.airframe_id)
    if airframe_id is not None:
        counted = counted.where(FlightLog.airframe_id == airframe_id)
    counts = {frame_id: int(n) for frame_id, n in session.execute(counted) if frame_id is not None}
    out: dict[int, list[Ranked]] = {}
    for frame_id, log_id, analysis_id, verdict, status in session.execute(statement):
        rows = out.setdefault(frame_id, [])
        rows.append(Ranked(frame_id, log_id, len(rows) + 1, counts.get(frame_id, 0), analysis_id, verdict,
                           status))
    return out


@dataclass(frozen=True)
class FleetRows:
    airframes: list[Airframe]
    ranked: dict[int, list[Ranked]]  # per airframe id, newest first, at most the trend's length
    logs: dict[int, FlightLog]  # the newest flight of each airframe, by id
    analyses: dict[int, Analysis]  # their latest analyses, by id
    with_baseline: set[int]


def fleet_rows(*, session: Session, trend_flights: int, airframe_id: int | None = None) -> FleetRows:
    """Everything the fleet page shows (of one airframe, when asked), in six statements."""
    ranked = _ranked(session, trend_flights, airframe_id)
    newest = [rows[0] for rows in ranked.values()]
    logs = {log.id: log for log in session.scalars(
        select(FlightLog).where(FlightLog.id.in_([r.log_id for r in newest])))}
    analysis_ids = [r.analysis_id for r in newest if r.analysis_id is not None]
    analyses = {a.id: a for a in session.scalars(select(Analysis).where(Analysis.id.in_(analysis_ids)))}
    with_baseline = set(session.scalars(select(Baseline.airframe_id).where(Baseline.active)))
    frames = select(Airframe) if airframe_id is None else select(Airframe).where(Airframe.id == airframe_id)
    return FleetRows(list(session.scalars(frames)), ranked, logs, analyses, with_baseline)
