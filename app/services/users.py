"""Users with roles, passwords hashed with argon2, and API tokens stored only as their sha256."""

from __future__ import annotations

import hashlib
import logging
import re
import secrets
from dataclasses import dataclass
from datetime import timedelta

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError
from sqlalchemy import select, update
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session

from app.db.models import ROLES, ApiToken, User, utcnow
from app.errors import AuthError, ConflictError, InputError, NotFoundError
from app.services import audit

TOKEN_PREFIX = "pw_"
STAMP_EVERY = timedelta(minutes=1)  # how fresh a token's last_used_at is kept
MIN_PASSWORD_CHARS = 10
_NAME = re.compile(r"[A-Za-z0-9._-]{1,64}")
_hasher = PasswordHasher()
log = logging.getLogger(__name__)
RANK: dict[str, int] = {role: rank for rank, role in enumerate(ROLES)}


@dataclass(frozen=True)
class Principal:
    """Who is asking: a user (browser or CLI) or an API token, with the role it acts with."""

    name: str
    role: str
    user_id: int | None
    via_token: bool

    def can(self, role: str) -> bool:
        return RANK[self.role] >= RANK[role]


def role_name(role: str) -> str:
    if role not in RANK:
        raise InputError(f"the role must be one of {', '.join(ROLES)}")
    return role


def _name(name: str) -> str:
    if not _NAME.fullmatch(name):
        raise InputError("a name is 1-64 letters, digits, '.', '_' or '-'")
    return name


def check_password(password: str) -> str:
    if len(password) < MIN_PASSWORD_CHARS:
        raise InputError(f"the password needs at least {MIN_PASSWORD_CHARS} characters")
    return password


def hash_password(password: str) -> str:
    return _hasher.hash(password)


def verify_password(user: User, password: str) -> bool:
    """Whether ``password`` is the user's; a user without one (API tokens only) has none to match."""
    if not user.password_hash:
        _hasher.hash(password)  # the same work either way: the reply time does not tell the cases apart
        return False
    try:
        return bool(_hasher.verify(user.password_hash, password))
    except (VerificationError, InvalidHashError):
        return False


def create_user(*, session: Session, name: str, role: str, password: str | None,
                actor: str | None) -> User:
    """A new user; a password of at least MIN_PASSWORD_CHARS, or none (API tokens only)."""
    _name(name)
    role_name(role)
    if password is not None:
        check_password(password)
    if session.scalar(select(User.id).where(User.name == name)) is not None:
        raise ConflictError(f"there is already a user {name!r}")
    user = User(name=name, role=role, password_hash=hash_password(password) if password else None)
    session.add(user)
    session.flush()
    audit.record(session=session, actor=actor, action="create_user", target=f"user {name}",
                 detail={"role": role})
    return user


def authenticate(*, session: Session, name: str, password: str) -> Principal:
    """The user with this name and password; AuthError otherwise (the same one whatever was wrong)."""
    user = session.scalar(select(User).where(User.name == name))
    if user is None or user.disabled:
        _hasher.hash(password)  # the same work either way: the reply time does not tell names apart
        raise AuthError("wrong name or password")
    if not verify_password(user, password) or user.password_hash is None:
        raise AuthError("wrong name or password")
    if _hasher.check_needs_rehash(user.password_hash):
        user.password_hash = _hasher.hash(password)
    return Principal(user.name, user.role, user.id, via_token=False)


def _digest(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def create_token(*, session: Session, name: str, role: str, created_by: int | None,
                 actor: str | None) -> tuple[ApiToken, str]:
    """A new API token; the plain token is returned this once and never stored."""
    _name(name)
    role_name(role)
    plain = TOKEN_PREFIX + secrets.token_urlsafe(32)
    token = ApiToken(name=name, token_hash=_digest(plain), prefix=plain[:10], role=role,
                     created_by_id=created_by)
    session.add(token)
    session.flush()
    audit.record(session=session, actor=actor, action="create_token", target=f"token {name}",
                 detail={"role": role, "prefix": token.prefix})
    return token, plain


def principal_for_token(*, session: Session, token: str) -> Principal:
    """The principal of a bearer token; AuthError for an unknown or revoked one.

    The token's ``last_used_at`` is stamped when it is older than STAMP_EVERY, in a transaction of its
    own and best-effort: a script's every request does not take the database's write lock (one writer
    at a time on SQLite), and when the database refuses the write (a full disk, a lock held past the
    busy timeout) the token still works, with a warning in the log, so reads go on while writes cannot."""
    digest = _digest(token)
    row = session.execute(select(ApiToken.id, ApiToken.name, ApiToken.role, ApiToken.last_used_at)
                          .where(ApiToken.token_hash == digest, ApiToken.revoked_at.is_(None))).first()
    session.commit()  # the read ends: the stamp below must not write on its snapshot (stale on SQLite)
    if row is None:
        raise AuthError("the API token is not valid")
    now = utcnow()
    if row.last_used_at is None or now - row.last_used_at >= STAMP_EVERY:
        try:
            session.execute(update(ApiToken).where(ApiToken.id == row.id).values(last_used_at=now)
                            .execution_options(synchronize_session=False))
            session.commit()
        except OperationalError as err:
            session.rollback()
            log.warning("token %s: last_used_at not recorded, the database refused the write (%s)",
                        row.name, str(err.orig).strip().splitlines()[0] if err.orig else type(err).__name__)
    return Principal(f"token:{row.name}", row.role, None, via_token=True)


def revoke_token(*, session: Session, token_id: int, actor: str | None) -> ApiToken:
    row = session.get(ApiToken, token_id)
    if row is None:
        raise NotFoundError(f"no token {token_id}")
    if row.revoked_at is None:
        row.revoked_at = utcnow()
        audit.record(session=session, actor=actor, action="revoke_token", target=f"token {row.name}")
    return row
