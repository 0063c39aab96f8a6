"""Deleting a log: its rows, its file and its pictures go; a log a baseline was made from stays.

The file leaves its place (to the store's ``tmp/``) before the commit, under the lock of its bytes
(``lock_blob``), and is only removed after it: an upload of the same bytes waiting for that lock then
finds neither the row nor the file and keeps its own, and a commit that fails puts the file back."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.engine import lock_blob
from app.db.models import FlightLog
from app.errors import ConflictError, NotFoundError
from app.services import audit, baselines
from app.store import blob_key, features_key, images_prefix, leaving_key, open_store, plots_key


def delete_log(*, session: Session, settings: Settings, log_id: int, actor: str | None) -> str:
    """Remove a log, its jobs, analyses and PNGs; ConflictError when a baseline was built from it
    (that baseline's record of its flights would change). Returns the deleted file's name."""
    log = session.get(FlightLog, log_id)
    if log is None:
        raise NotFoundError(f"no log {log_id}")
    used = baselines.made_from(session, log_id)
    if used is not None:
        raise ConflictError(used)
    name, sha = log.original_name, log.sha256
    lock_blob(session, sha)
    audit.record(session=session, actor=actor, action="delete", target=f"log {log_id}",
                 detail={"file": name, "sha256": sha, "airframe": log.airframe_id})
    session.delete(log)
    store, blob, leaving = open_store(settings), blob_key(sha), leaving_key(log_id, sha)
    moved = store.move(blob, leaving)  # False: the file was gone already
    try:
        session.commit()
    except BaseException:
        if moved and not store.exists(blob):
            store.move(leaving, blob)
        raise
    store.delete(leaving)
    store.delete_prefix(images_prefix(log_id))
    store.delete(features_key(log_id))
    store.delete(plots_key(log_id))
    return name
