"""What admins change of a user (role, disabled, a new password) and users of themselves (their
password); each change that should end a user's logins ends them (app.services.logins). The last
active admin can be neither demoted nor disabled: nobody could manage users after it."""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db.models import User
from app.errors import ConflictError, InputError
from app.services import audit, history, logins
from app.services.users import check_password, hash_password, role_name, verify_password


def _keeps_an_admin(session: Session, user: User) -> None:
    others = session.scalar(select(func.count()).select_from(User).where(
        User.role == "admin", User.disabled.is_(False), User.id != user.id)) or 0
    if user.role == "admin" and not user.disabled and others == 0:
        raise ConflictError(f"{user.name} is the last active admin: make another admin first")


def set_role(*, session: Session, user_id: int, role: str, actor: str | None) -> User:
    """A new role; it applies to the user's next request, in every open login."""
    user = history.user(session=session, user_id=user_id)
    role_name(role)
    if role != user.role:
        if role != "admin":
            _keeps_an_admin(session, user)
        audit.record(session=session, actor=actor, action="set_role", target=f"user {user.name}",
                     detail={"from": user.role, "to": role})
        user.role = role
    return user


def set_disabled(*, session: Session, user_id: int, disabled: bool, actor: str | None) -> User:
    """Disable (every login ends, no new one) or enable a user."""
    user = history.user(session=session, user_id=user_id)
    if disabled and not user.disabled:
        _keeps_an_admin(session, user)
        user.disabled = True
        logins.end_all(session=session, user=user, actor=actor, why="disable_user")
    elif not disabled and user.disabled:
        user.disabled = False
        audit.record(session=session, actor=actor, action="enable_user", target=f"user {user.name}")
    return user


def reset_password(*, session: Session, user_id: int, password: str, actor: str | None) -> User:
    """An admin sets a new password: every login of the user ends."""
    user = history.user(session=session, user_id=user_id)
    user.password_hash = hash_password(check_password(password))
    logins.end_all(session=session, user=user, actor=actor, why="reset_password")
    return user


def change_password(*, session: Session, user_id: int, current: str, new: str, keep_key: str) -> User:
    """A user changes their own password: their other logins end, the one asking stays."""
    user = history.user(session=session, user_id=user_id)
    if not verify_password(user, current):
        raise InputError("the current password is wrong")
    user.password_hash = hash_password(check_password(new))
    logins.end_all(session=session, user=user, actor=user.name, keep_key=keep_key, why="change_password")
    return user
