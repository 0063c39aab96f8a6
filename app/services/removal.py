"""Deleting a log: its rows, its file and its pictures go; a log a baseline was made from stays."""

from __future__ import annotations

import shutil

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import BaselineLog, FlightLog
from app.errors import ConflictError, NotFoundError
from app.services import audit
from app.storage import blob_path


def delete_log(*, session: Session, settings: Settings, log_id: int, actor: str | None) -> str:
    """Remove a log, its jobs, analyses and PNGs; ConflictError when a baseline was built from it
    (that baseline's record of its flights would change). Returns the deleted file's name."""
    log = session.get(FlightLog, log_id)
    if log is None:
        raise NotFoundError(f"no log {log_id}")
    used = session.scalar(select(BaselineLog.baseline_id).where(BaselineLog.log_id == log_id))
    if used is not None:
        raise ConflictError(f"baseline {used} was made from this log; set a new baseline first")
    name, sha = log.original_name, log.sha256
    audit.record(session=session, actor=actor, action="delete", target=f"log {log_id}",
                 detail={"file": name, "sha256": sha, "airframe": log.airframe_id})
    session.delete(log)
    session.commit()
    # files after the commit: a failed commit must not leave a row without its blob
    blob_path(settings, sha).unlink(missing_ok=True)
    shutil.rmtree(settings.images_dir / str(log_id), ignore_errors=True)
    return name
