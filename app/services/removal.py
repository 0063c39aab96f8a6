"""Deleting a log: its rows, its file and its pictures go; a log a baseline was made from stays.

The file leaves its place before the commit, under the lock of its bytes (``lock_blob``), and is only
removed after it: an upload of the same bytes waiting for that lock then finds neither the row nor the
file and keeps its own, and a commit that fails puts the file back."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.engine import lock_blob
from app.db.models import BaselineLog, FlightLog
from app.errors import ConflictError, NotFoundError
from app.services import audit
from app.storage import blob_path, ensure_dirs, features_path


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
    lock_blob(session, sha)
    audit.record(session=session, actor=actor, action="delete", target=f"log {log_id}",
                 detail={"file": name, "sha256": sha, "airframe": log.airframe_id})
    session.delete(log)
    blob = blob_path(settings, sha)
    ensure_dirs(settings)
    leaving = settings.tmp_dir / f"deleted-{log_id}-{sha}"
    moved = _move(blob, leaving)
    try:
        session.commit()
    except BaseException:
        if moved and not blob.exists():
            os.replace(leaving, blob)
        raise
    leaving.unlink(missing_ok=True)
    shutil.rmtree(settings.images_dir / str(log_id), ignore_errors=True)
    features_path(settings, log_id).unlink(missing_ok=True)
    return name


def _move(source: Path, target: Path) -> bool:
    try:
        os.replace(source, target)
    except FileNotFoundError:
        return False  # the file was gone already
    return True
