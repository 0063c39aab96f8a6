"""Admins' pages: users (their role, disabled, a new password, their logins ended), API tokens (a
new token is shown once, then only its prefix) and webhooks with their latest deliveries. Each form's
request read who is logged in: its writes start with ``begin_write``."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Form, Request
from fastapi.responses import Response

from app.db.engine import begin_write
from app.db.models import ROLES
from app.services import accounts, history, logins, users, webhooks
from app.web.deps import AdminDep, Id, SessionDep, SettingsDep
from app.web.render import FORM_ERRORS, attempt, flash, page, see_other
from app.web.schemas import Text

router = APIRouter(prefix="/admin")


@router.get("/users")
def users_page(request: Request, session: SessionDep, settings: SettingsDep, principal: AdminDep) -> Response:
    return page(request, "admin_users.html", principal, users=history.all_users(session=session), roles=ROLES,
                open_logins=logins.open_counts(session=session, max_age_s=settings.session_max_age_s))


@router.post("/users")
def create_user(request: Request, session: SessionDep, principal: AdminDep, name: Annotated[Text, Form()],
                role: Annotated[str, Form()], password: Annotated[str, Form()]) -> Response:
    def action() -> str:
        user = users.create_user(session=session, name=name, role=role, password=password,
                                 actor=principal.name)
        return f"user {user.name} created as {user.role}"

    begin_write(session)
    return attempt(request, session, "/admin/users", action)


@router.post("/users/{user_id}/role")
def set_role(request: Request, session: SessionDep, principal: AdminDep, user_id: Id,
             role: Annotated[str, Form()]) -> Response:
    def action() -> str:
        user = accounts.set_role(session=session, user_id=user_id, role=role, actor=principal.name)
        return f"{user.name} is now a {user.role}"

    begin_write(session)
    return attempt(request, session, "/admin/users", action)


@router.post("/users/{user_id}/disabled")
def set_disabled(request: Request, session: SessionDep, principal: AdminDep, user_id: Id,
                 disabled: Annotated[bool, Form()]) -> Response:
    def action() -> str:
        user = accounts.set_disabled(session=session, user_id=user_id, disabled=disabled,
                                     actor=principal.name)
        return f"{user.name} disabled: their logins ended" if user.disabled else f"{user.name} enabled"

    begin_write(session)
    return attempt(request, session, "/admin/users", action)


@router.post("/users/{user_id}/password")
def reset_password(request: Request, session: SessionDep, principal: AdminDep, user_id: Id,
                   password: Annotated[str, Form()]) -> Response:
    def action() -> str:
        user = accounts.reset_password(session=session, user_id=user_id, password=password,
                                       actor=principal.name)
        return f"{user.name} has a new password: their logins ended"

    begin_write(session)
    return attempt(request, session, "/admin/users", action)


@router.post("/users/{user_id}/sessions/end")
def end_sessions(request: Request, session: SessionDep, principal: AdminDep, user_id: Id) -> Response:
    def action() -> str:
        user = history.user(session=session, user_id=user_id)
        ended = logins.end_all(session=session, user=user, actor=principal.name)
        return f"{ended} login{'' if ended == 1 else 's'} of {user.name} ended"

    begin_write(session)
    return attempt(request, session, "/admin/users", action)


@router.get("/tokens")
def tokens_page(request: Request, session: SessionDep, principal: AdminDep) -> Response:
    names = {u.id: u.name for u in history.all_users(session=session)}
    return page(request, "admin_tokens.html", principal, tokens=history.all_tokens(session=session),
                creators=names, roles=ROLES)


@router.post("/tokens")
def create_token(request: Request, session: SessionDep, principal: AdminDep, name: Annotated[Text, Form()],
                 role: Annotated[str, Form()]) -> Response:
    """Answered with a page, not a redirect: the plain token exists only in this one response."""
    begin_write(session)
    try:
        token, plain = users.create_token(session=session, name=name, role=role,
                                          created_by=principal.user_id, actor=principal.name)
        session.commit()
    except FORM_ERRORS as err:
        session.rollback()
        flash(request, str(err), "error")
        return see_other("/admin/tokens")
    return page(request, "admin_token_created.html", principal, token=token, plain=plain,
                headers={"Cache-Control": "no-store"})


@router.post("/tokens/{token_id}/revoke")
def revoke_token(request: Request, session: SessionDep, principal: AdminDep, token_id: Id) -> Response:
    def action() -> str:
        row = users.revoke_token(session=session, token_id=token_id, actor=principal.name)
        return f"token {row.name} ({row.prefix}…) revoked"

    begin_write(session)
    return attempt(request, session, "/admin/tokens", action)


WEBHOOK_DELIVERIES_SHOWN = 20  # per webhook; the API pages through all of them


@router.get("/webhooks")
def webhooks_page(request: Request, session: SessionDep, principal: AdminDep) -> Response:
    hooks = webhooks.hooks(session=session)
    recent = {h.id: webhooks.deliveries(session=session, webhook_id=h.id, before=None,
                                        limit=WEBHOOK_DELIVERIES_SHOWN)[0] for h in hooks}
    return page(request, "admin_webhooks.html", principal, hooks=hooks, recent=recent,
                airframes=dict(history.airframe_names(session=session)))


@router.post("/webhooks")
def create_webhook(request: Request, session: SessionDep, principal: AdminDep, url: Annotated[Text, Form()],
                   secret: Annotated[str, Form()], name: Annotated[Text, Form()] = "",
                   airframe_id: Annotated[str, Form()] = "") -> Response:
    def action() -> str:
        frame = int(airframe_id) if airframe_id.strip().isdigit() else None
        hook = webhooks.create(session=session, name=name, url=url, secret=secret, airframe_id=frame,
                               actor=principal.name)
        return f"webhook {hook.name} added: suspect and fault verdicts and failed analyses are sent to it"

    begin_write(session)
    return attempt(request, session, "/admin/webhooks", action)


@router.post("/webhooks/{webhook_id}/delete")
def delete_webhook(request: Request, session: SessionDep, principal: AdminDep, webhook_id: Id) -> Response:
    def action() -> str:
        webhooks.delete(session=session, webhook_id=webhook_id, actor=principal.name)
        return "webhook deleted with its delivery log"

    begin_write(session)
    return attempt(request, session, "/admin/webhooks", action)
