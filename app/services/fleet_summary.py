"""The fleet page's rows in a fixed number of statements, however many flights the fleet holds.

Each airframe's TREND_FLIGHTS newest flights come back with their latest analysis (kept on the log by
the database), its count of flights (kept on the airframe) beside, and the newest one's latest job:
the latest flight and the trend. The latest flights' rows are then loaded in one query each.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from sqlalchemy import func, select, true
from sqlalchemy.orm import Session, aliased, load_only

from app.db.models import Airframe, Analysis, Baseline, FlightLog, Job


@dataclass(frozen=True)
class Ranked:
    airframe_id: int
    log_id: int
    rank: int  # 1: the newest flight of the airframe
    flights: int
    analysis_id: int | None
    verdict: str | None
    job_status: str | None  # of the newest flight only; None for the others


def _ranked(session: Session, limit: int, airframe_id: int | None) -> dict[int, list[Ranked]]:
    """Per airframe (every one, or the one asked for), its ``limit`` newest flights, newest first.

    The cost follows the number of airframes, not of flights: each airframe's newest flights come from
    (airframe_id, flown_at, id) with the latest analysis the database keeps on each log, its count of
    flights from the airframe's row, and the newest flights' jobs from (log_id, id).
    """
    frames = select(Airframe.id, Airframe.flights)
    frame = (frames if airframe_id is None else frames.where(Airframe.id == airframe_id)).subquery()
    log = aliased(FlightLog)
    newest = (select(log.id, log.flown_at, log.latest_analysis_id, log.latest_verdict)
              .where(log.airframe_id == frame.c.id)
              .order_by(log.flown_at.desc(), log.id.desc()).limit(limit))
    if session.get_bind().dialect.name == "postgresql":  # its planner needs the lateral join spelled out
        top = newest.lateral()
        statement = select(frame.c.id, frame.c.flights, top.c.id, top.c.latest_analysis_id,
                           top.c.latest_verdict).join(top, true()).order_by(frame.c.id, top.c.flown_at.desc(),
                                                                            top.c.id.desc())
    else:  # SQLite has no LATERAL, and walks the index per airframe for the correlated IN
        ids = newest.with_only_columns(log.id).correlate(frame).scalar_subquery()
        statement = (select(frame.c.id, frame.c.flights, FlightLog.id, FlightLog.latest_analysis_id,
                            FlightLog.latest_verdict)
                     .join(FlightLog, FlightLog.id.in_(ids))
                     .order_by(frame.c.id, FlightLog.flown_at.desc(), FlightLog.id.desc()))
    out: dict[int, list[Ranked]] = {}
    for frame_id, flights, log_id, analysis_id, verdict in session.execute(statement):
        rows = out.setdefault(frame_id, [])
        rows.append(Ranked(frame_id, log_id, len(rows) + 1, flights, analysis_id, verdict, None))
    newest_ids = [rows[0].log_id for rows in out.values()]
    if newest_ids:
        latest_jobs = select(func.max(Job.id)).where(Job.log_id.in_(newest_ids)).group_by(Job.log_id)
        jobs = session.execute(select(Job.log_id, Job.status).where(Job.id.in_(latest_jobs)))
        status = dict(jobs.all())
        for rows in out.values():
            rows[0] = replace(rows[0], job_status=status.get(rows[0].log_id))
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
    # the rows show a verdict only: a stored analysis' JSON (evidence, second opinion) stays unread
    shown = load_only(Analysis.id, Analysis.log_id, Analysis.status, Analysis.verdict, raiseload=True)
    analyses = {a.id: a for a in session.scalars(
        select(Analysis).where(Analysis.id.in_(analysis_ids)).options(shown))}
    with_baseline = set(session.scalars(select(Baseline.airframe_id).where(Baseline.active)))
    frames = select(Airframe) if airframe_id is None else select(Airframe).where(Airframe.id == airframe_id)
    return FleetRows(list(session.scalars(frames)), ranked, logs, analyses, with_baseline)
