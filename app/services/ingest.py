"""Ingest one upload: streamed to disk while hashed, checked, kept once, queued for analysis."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.engine import begin_write, lock_blob
from app.db.models import FlightLog, utcnow
from app.logs.sniff import sniff
from app.services import airframes, audit, jobs
from app.storage import StagedUpload, safe_filename, stage_upload
from app.store import blob_key, open_store


@dataclass(frozen=True)
class Ingested:
    log: FlightLog
    created: bool  # False: the same bytes were uploaded before


def ingest_upload(*, session: Session, settings: Settings, chunks: Iterable[bytes], filename: str | None,
                  airframe_name: str | None, uploader: str | None) -> Ingested:
    """Keep an uploaded log and queue its analysis; the same bytes again return the stored log.

    Nothing is stored unless the bytes are a flight log of a known format (magic bytes, not the
    name), within the size limit, with a valid airframe name if one is given.
    """
    name = given_airframe(airframe_name)  # refused before the body is read
    return ingest_staged(session=session, settings=settings, staged=stage_upload(chunks, settings),
                         filename=filename, airframe_name=name, uploader=uploader)


def given_airframe(airframe_name: str | None) -> str | None:
    """The airframe name given with an upload, cleaned; None when blank; InputError when refused."""
    name = airframe_name.strip() if airframe_name and airframe_name.strip() else None
    return airframes.clean_name(name) if name is not None else None


def ingest_staged(*, session: Session, settings: Settings, staged: StagedUpload, filename: str | None,
                  airframe_name: str | None, uploader: str | None) -> Ingested:
    """``ingest_upload`` of bytes already staged in ``tmp/`` (removed unless kept) with an airframe name
    from ``given_airframe``."""
    name = airframe_name
    try:
        begin_write(session)  # it reads (is it known?) and then writes: concurrent uploads must queue
        lock_blob(session, staged.sha256)  # and a deletion of the same bytes' log waits, or is waited for
        existing = session.scalar(select(FlightLog).where(FlightLog.sha256 == staged.sha256))
        if existing is not None:
            if not open_store(settings).exists(blob_key(staged.sha256)):
                _restore(session, settings, staged, existing, uploader)
            session.commit()  # ends the write transaction: the caller may go on to stage more bytes
            staged.path.unlink(missing_ok=True)
            return Ingested(existing, created=False)
        fmt = sniff(str(staged.path))
        airframe = airframes.by_name(session=session, name=name, create=True) if name else None
        now = utcnow()
        log = FlightLog(sha256=staged.sha256, original_name=safe_filename(filename),
                        size_bytes=staged.size_bytes, format=fmt, uploader=uploader, uploaded_at=now,
                        flown_at=now, airframe_name_given=name, airframe_id=airframe.id if airframe else None)
        session.add(log)
        session.flush()
        jobs.enqueue(session=session, log_id=log.id, max_attempts=settings.job_max_attempts,
                     priority=jobs.NEW_FLIGHT)
        audit.record(session=session, actor=uploader, action="upload", target=f"log {log.id}",
                     detail={"file": log.original_name, "sha256": log.sha256, "bytes": log.size_bytes})
        # before the commit: a committed row always has its blob
        open_store(settings).keep(blob_key(staged.sha256), staged.path)
        session.commit()
    except IntegrityError:
        # the same bytes arrived at the same moment in another request, and that one committed first
        session.rollback()
        staged.path.unlink(missing_ok=True)
        winner = session.scalar(select(FlightLog).where(FlightLog.sha256 == staged.sha256))
        if winner is None:
            raise
        return Ingested(winner, created=False)
    except BaseException:
        session.rollback()
        staged.path.unlink(missing_ok=True)
        raise
    return Ingested(log, created=True)


def _restore(session: Session, settings: Settings, staged: StagedUpload, log: FlightLog,
             uploader: str | None) -> None:
    """The stored log's file went missing and here are its bytes: keep them, and analyse it again."""
    open_store(settings).keep(blob_key(staged.sha256), staged.path)
    jobs.enqueue(session=session, log_id=log.id, max_attempts=settings.job_max_attempts,
                 priority=jobs.NEW_FLIGHT)
    audit.record(session=session, actor=uploader, action="restore_file", target=f"log {log.id}",
                 detail={"sha256": log.sha256})
