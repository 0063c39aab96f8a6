"""Browser logins the server can end: the session cookie carries a random key, the database its sha256.

A signed cookie alone stays valid until it expires, whatever happens to its user. With a row per login,
logout ends that login, and a password change or reset, a disabled user or an admin's "end all
sessions" end every login of the user; a login also ends ``max_age_s`` after it began, however often
its cookie was renewed. Looking a login up writes nothing, so it works while the database refuses
writes.
"""

from __future__ import annotations

import hashlib
import secrets
from datetime import timedelta

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from app.db.models import User, UserSession, utcnow
from app.errors import AuthError
from app.services import audit
from app.services.users import Principal

ENDED = "the session has ended; log in again"


def _digest(key: str) -> str:
    return hashlib.sha256(key.encode()).hexdigest()


def start(*, session: Session, principal: Principal) -> str:
    """A new login of an authenticated user; the key for its cookie, which is stored nowhere else."""
    if principal.user_id is None:
        raise AuthError("an API token does not log in")
    key = secrets.token_urlsafe(32)
    session.add(UserSession(key_hash=_digest(key), user_id=principal.user_id))
    session.flush()
    return key


def principal_for(*, session: Session, key: str, max_age_s: float) -> Principal:
    """The user of a login that has not ended; AuthError otherwise."""
    row = session.execute(
        select(User.id, User.name, User.role)
        .join(UserSession, UserSession.user_id == User.id)
        .where(UserSession.key_hash == _digest(key), UserSession.ended_at.is_(None),
               UserSession.created_at > utcnow() - timedelta(seconds=max_age_s), User.disabled.is_(False))
    ).first()
    if row is None:
        raise AuthError(ENDED)
    return Principal(row.name, row.role, row.id, via_token=False)


def end(*, session: Session, key: str) -> None:
    """End one login (logout)."""
    session.execute(update(UserSession).where(UserSession.key_hash == _digest(key),
                                              UserSession.ended_at.is_(None)).values(ended_at=utcnow()))


def end_all(*, session: Session, user: User, actor: str | None, keep_key: str | None = None,
            why: str = "end_sessions") -> int:
    """End every login of ``user`` but the one of ``keep_key``; how many were open."""
    open_ = (UserSession.user_id == user.id, UserSession.ended_at.is_(None))
    kept = (UserSession.key_hash != _digest(keep_key),) if keep_key else ()
    count = session.scalar(select(func.count()).select_from(UserSession).where(*open_, *kept)) or 0
    session.execute(update(UserSession).where(*open_, *kept).values(ended_at=utcnow()))
    audit.record(session=session, actor=actor, action=why, target=f"user {user.name}",
                 detail={"sessions_ended": count})
    return count


def open_counts(*, session: Session, max_age_s: float) -> dict[int, int]:
    """Per user id, how many of its logins are open: one query for the whole users page."""
    rows = session.execute(
        select(UserSession.user_id, func.count())
        .where(UserSession.ended_at.is_(None),
               UserSession.created_at > utcnow() - timedelta(seconds=max_age_s))
        .group_by(UserSession.user_id))
    return {int(user_id): int(count) for user_id, count in rows}
