"""Run one analysis job: read the kept log (or the features kept from it), find its airframe, score it
against the active baseline, write the PNGs (and, when it read the log, the data of the flight page's
plots), and store the result with the job's completion in one short transaction."""

from __future__ import annotations

import errno
import logging
import re
import secrets
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.analysis import ENGINE_VERSION
from app.analysis.document import second_opinion_dict, suspect_rotor
from app.analysis.pipeline import Baseline as EngineBaseline
from app.analysis.pipeline import FlightResult, cut_of, features_for, preview, score_features
from app.analysis.plot_data import plot_data
from app.analysis.render import render_axis_png
from app.analysis.stored import baseline_from_dict
from app.config import Settings
from app.db.engine import begin_write
from app.db.models import Airframe, Analysis, AxisResult, Baseline, FlightLog, Job
from app.errors import AnalysisError, LogFormatError
from app.logs import FlightLog as ParsedLog
from app.logs import read_log
from app.services import airframes, flight_plots, jobs, kept_features, maintenance, webhooks
from app.store import blob_key, images_prefix, open_store

log = logging.getLogger(__name__)
_HINT = re.compile(r"[^\w .-]+")


class PermanentJobError(Exception):
    """A job that can never succeed (an unreadable log): failed at once, not retried."""


def _identify(session: Session, row: FlightLog, flight: ParsedLog) -> None:
    """Attach the log to its airframe: the board it was flown with decides; a board seen for the
    first time joins the airframe named at upload, or gets an airframe of its own."""
    identity = flight.identity
    row.duration_s = flight.duration_s
    row.flight_start_utc = flight.utc_start
    row.flown_at = flight.utc_start or row.uploaded_at
    if not identity.board_id:
        return  # only the name given at upload, if any, can tell
    known = session.scalar(select(Airframe).where(Airframe.board_id == identity.board_id))
    named = row.airframe
    if known is None and named is not None and named.board_id is None:
        named.board_id = identity.board_id
        known = named
    if known is None:
        hint = _HINT.sub("_", f"{identity.board_type or 'airframe'} {identity.board_id[-6:]}")
        known = airframes.for_board(session=session, board_id=identity.board_id, name_hint=hint[:48],
                                    frame=identity.frame, firmware=identity.firmware)
    known.frame = identity.frame or known.frame
    known.firmware = identity.firmware or known.firmware
    row.airframe_id = known.id
    session.flush()


def _active_baseline(session: Session, airframe_id: int | None) -> Baseline | None:
    if airframe_id is None:
        return None
    return session.scalar(select(Baseline).where(Baseline.airframe_id == airframe_id, Baseline.active))


def _engine_baseline(stored: Baseline | None) -> EngineBaseline | None:
    """The stored baseline as the engine scores with it; PermanentJobError for one this engine refuses
    (built by another engine version): retrying cannot help, setting the baseline again does."""
    if stored is None:
        return None
    try:
        return baseline_from_dict(stored.reference)
    except AnalysisError as err:
        raise PermanentJobError(f"baseline {stored.id} of this airframe cannot be used: {err}; set it "
                                "again on the airframe's page (the same healthy flights will do), and "
                                "every flight of the airframe is scored again") from None


def _images(settings: Settings, log_id: int, result: FlightResult,
            baseline: EngineBaseline) -> dict[str, str]:
    store = open_store(settings)
    tag = secrets.token_hex(6)  # every analysis its own files: old results keep their pictures
    keys = {}
    for axis in result.axes:
        keys[axis] = f"{images_prefix(log_id)}{tag}_{axis}.png"
        store.put_bytes(keys[axis], render_axis_png(result, baseline, axis, caption=False))  # the page has it
    return keys


def read_stored(settings: Settings, sha256: str) -> ParsedLog:
    """The log, read from a local copy; FileNotFoundError (worth a retry: e.g. the data dir is not
    mounted on this worker's machine) when the store has no such file."""
    store = open_store(settings)
    try:
        with store.local_copy(blob_key(sha256)) as path:
            return read_log(path)
    except FileNotFoundError:
        raise FileNotFoundError(errno.ENOENT, f"the log's file is missing from {store.where}") from None
    except LogFormatError as err:
        raise PermanentJobError(str(err)) from None


def _airframe(factory: sessionmaker[Session], log_id: int,
              flight: ParsedLog | None) -> tuple[int | None, Baseline | None, str | None] | None:
    """The log's airframe (found from the flight when it is read for the first time), its active
    baseline, and without one the propeller or motor change that retired the last (in words); None
    when the log was deleted meanwhile."""
    with factory() as session:
        begin_write(session)  # reads the log and its airframe, then writes them
        row = session.get(FlightLog, log_id)
        if row is None:
            return None
        if flight is not None:
            _identify(session, row, flight)
        stored = _active_baseline(session, row.airframe_id)
        airframe_id = row.airframe_id
        retired_by = (maintenance.retired_by(session=session, airframe_id=airframe_id)
                      if stored is None and airframe_id is not None else None)
        session.commit()  # the airframe is kept even when its baseline is refused below
    return airframe_id, stored, retired_by


def run_job(*, factory: sessionmaker[Session], settings: Settings, job_id: int, worker: str) -> bool:
    """Analyse the log of a claimed job; False when the job was taken over meanwhile (nothing stored).

    A log analysed before is scored from the features kept then, without reading it, unless the
    baseline needs another cut of it. PermanentJobError for a log that cannot be read, or an active
    baseline this engine refuses (built by another engine version); other errors are worth a retry.
    """
    with factory() as session:
        job = session.get(Job, job_id)
        if job is None or job.log is None:
            return False
        log_id, sha256 = job.log.id, job.log.sha256
    features = kept_features.load(settings, log_id)
    # the log is read only when something kept from it is missing: its features, or its page's plots
    missing = features is None or not flight_plots.exists(settings, log_id)
    flight = read_stored(settings, sha256) if missing else None
    found = _airframe(factory, log_id, flight)
    if found is None:
        return False  # deleted meanwhile
    airframe_id, stored, retired_by = found
    baseline = _engine_baseline(stored)
    if features is None or (baseline is not None and not features.fits(
            baseline.source, baseline.segment_samples, cut_of(baseline.config))):
        flight = flight or read_stored(settings, sha256)
        features = features_for(flight, baseline)
        kept_features.keep(settings, log_id, features)
    if flight is not None:
        flight_plots.keep(settings, log_id, plot_data(flight, features))
    result = score_features(features, baseline) if baseline is not None else preview(features)
    images = _images(settings, log_id, result, baseline) if baseline and result.axes else {}
    try:
        analysis = _analysis_row(log_id, stored, baseline, result, airframe_id, images, retired_by)
    except Exception:
        _remove(settings, images)
        raise
    with factory() as session:
        if not jobs.finish(session=session, job_id=job_id, worker=worker):
            session.rollback()
            _remove(settings, images)
            return False
        session.add(analysis)
        row = session.get(FlightLog, log_id)
        if row is not None:  # told in the same transaction: no event for a verdict that was not stored
            rotor = (analysis.details or {}).get("suspect_rotor")
            webhooks.for_analysis(session=session, settings=settings, log=row, verdict=analysis.verdict,
                                  reason=analysis.reason, suspect_rotor=rotor)
        session.commit()
    return True


def _remove(settings: Settings, images: dict[str, str]) -> None:
    for key in images.values():
        open_store(settings).delete(key)


def _unscored_reason(result: FlightResult, airframe_id: int | None, retired_by: str | None) -> str:
    """Why a flight with no baseline to score against has no verdict: what the flight itself lacks comes
    first (no baseline would help), then what the airframe lacks."""
    if result.reason:
        return result.reason
    if airframe_id is None:
        return "the log names no flight controller board and no airframe was given at upload"
    used = result.evidence.used_s if result.evidence is not None else 0.0
    fit = (f"this flight holds {used:.0f} s of steady flight, enough to be one of them if its propellers "
           "are healthy")
    if retired_by is not None:
        return (f"{retired_by}: the old baseline no longer applies; mark healthy flights flown since as the "
                f"new baseline ({fit})")
    return f"the airframe has no baseline yet: mark healthy flights as its baseline ({fit})"


def _details(result: FlightResult) -> dict[str, Any]:
    """What ``analyze --json`` adds to a flight beyond its scores: the steady flight the score rests on
    (also for a flight too short to score: it tells what was missing), the second opinion of motor
    outputs, VIBE and accel level, and the rotor to inspect first (only for a suspect or fault)."""
    try:
        second = second_opinion_dict(result.second)
    except AnalysisError:  # a non-finite signal: the opinion is left out, the snowflake verdict stands
        log.warning("%s: the second opinion held a non-finite value; not stored", result.file)
        second = None
    return {"evidence": result.evidence.as_dict() if result.evidence is not None else None,
            "second_opinion": second,
            "suspect_rotor": suspect_rotor(result) if second is not None else None}


def _analysis_row(log_id: int, stored: Baseline | None, baseline: EngineBaseline | None,
                  result: FlightResult, airframe_id: int | None, images: dict[str, str],
                  retired_by: str | None = None) -> Analysis:
    windows = [{"start_s": w.start_s, "end_s": w.end_s, "reason": w.reason} for w in result.windows]
    if baseline is None:
        return Analysis(log_id=log_id, baseline_id=None, engine_version=ENGINE_VERSION, params={},
                        status="no_baseline", verdict="unknown",
                        reason=_unscored_reason(result, airframe_id, retired_by),
                        stream=None, hover_windows=windows, details=_details(result))
    row = Analysis(log_id=log_id, baseline_id=stored.id if stored else None, engine_version=ENGINE_VERSION,
                   params=baseline.config.as_dict(),
                   status="ok" if result.axes else "no_hover", verdict=result.verdict, reason=result.reason,
                   stream=result.stream, hover_windows=windows, details=_details(result))
    row.axes = [AxisResult(axis=axis, similarity=score.similarity, threshold=score.threshold,
                           suspect_below=score.suspect_below, verdict=score.verdict,
                           image_path=images.get(axis))
                for axis, score in sorted(result.axes.items())]
    return row

