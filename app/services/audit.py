"""The audit trail: who uploaded, deleted, renamed, merged or set a baseline, and when."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.db.models import AuditEvent


def record(*, session: Session, actor: str | None, action: str, target: str,
           detail: dict[str, Any] | None = None) -> AuditEvent:
    """Add one event to the caller's transaction."""
    event = AuditEvent(actor=actor, action=action, target=target, detail=detail or {})
    session.add(event)
    return event
