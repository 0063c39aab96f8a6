"""The admin part of the REST API: users (their role, disabled, a password reset, their logins ended),
API tokens, and webhooks with their delivery log."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Response

from app.db.engine import begin_write
from app.services import accounts, history, logins, users, webhooks
from app.web.deps import AdminDep, Id, SessionDep
from app.web.schemas import (
    API_ERRORS,
    MAX_ID,
    DeliveryOut,
    DeliveryPage,
    SessionsEnded,
    TokenCreated,
    TokenIn,
    TokenOut,
    UserChange,
    UserIn,
    UserOut,
    WebhookIn,
    WebhookOut,
    problem,
)

router = APIRouter(prefix="/api/v1", tags=["admin"], responses=API_ERRORS)
NO_USER: dict[int | str, dict[str, Any]] = {404: problem("no such user")}


@router.get("/tokens")
def list_tokens(session: SessionDep, _: AdminDep) -> list[TokenOut]:
    return [TokenOut.model_validate(t) for t in history.all_tokens(session=session)]


@router.post("/tokens", status_code=201, responses={400: problem("not a valid name")})
def create_token(body: TokenIn, session: SessionDep, principal: AdminDep) -> TokenCreated:
    """A new API token; the plain token is in this answer only."""
    begin_write(session)
    row, plain = users.create_token(session=session, name=body.name, role=body.role,
                                    created_by=principal.user_id, actor=principal.name)
    session.commit()
    return TokenCreated(**TokenOut.model_validate(row).model_dump(), token=plain)


@router.delete("/tokens/{token_id}", status_code=204, responses={404: problem("no such token")})
def revoke_token(token_id: Id, session: SessionDep, principal: AdminDep) -> Response:
    begin_write(session)
    users.revoke_token(session=session, token_id=token_id, actor=principal.name)
    session.commit()
    return Response(status_code=204)


@router.get("/users")
def list_users(session: SessionDep, _: AdminDep) -> list[UserOut]:
    return [UserOut.model_validate(u) for u in history.all_users(session=session)]


@router.post("/users", status_code=201, responses={
    400: problem("not a valid name or password"), 409: problem("the name is taken")})
def create_user(body: UserIn, session: SessionDep, principal: AdminDep) -> UserOut:
    begin_write(session)
    user = users.create_user(session=session, name=body.name, role=body.role, password=body.password,
                             actor=principal.name)
    session.commit()
    return UserOut.model_validate(user)


@router.patch("/users/{user_id}", responses={
    **NO_USER, 400: problem("not a valid password"), 409: problem("the last active admin would go")})
def change_user(user_id: Id, body: UserChange, session: SessionDep, principal: AdminDep) -> UserOut:
    """Change a user's role, disable or enable them, or set a new password; disabling and a new
    password end every login of the user."""
    begin_write(session)
    user = history.user(session=session, user_id=user_id)
    if body.role is not None:
        accounts.set_role(session=session, user_id=user_id, role=body.role, actor=principal.name)
    if body.disabled is not None:
        accounts.set_disabled(session=session, user_id=user_id, disabled=body.disabled, actor=principal.name)
    if body.password is not None:
        accounts.reset_password(session=session, user_id=user_id, password=body.password,
                                actor=principal.name)
    session.commit()
    return UserOut.model_validate(user)


@router.delete("/users/{user_id}/sessions", responses=NO_USER)
def end_sessions(user_id: Id, session: SessionDep, principal: AdminDep) -> SessionsEnded:
    """End every login of the user: their browsers are asked to log in again."""
    begin_write(session)
    ended = logins.end_all(session=session, user=history.user(session=session, user_id=user_id),
                           actor=principal.name)
    session.commit()
    return SessionsEnded(ended=ended)


NO_WEBHOOK: dict[int | str, dict[str, Any]] = {404: problem("no such webhook")}


@router.get("/webhooks")
def list_webhooks(session: SessionDep, _: AdminDep) -> list[WebhookOut]:
    return [WebhookOut.model_validate(h) for h in webhooks.hooks(session=session)]


@router.post("/webhooks", status_code=201, responses={
    400: problem("not an http(s) URL, or a secret too short"), 404: problem("no such airframe")})
def create_webhook(body: WebhookIn, session: SessionDep, principal: AdminDep) -> WebhookOut:
    """A webhook for a fleet's tooling: each flight judged suspect or fault, and each analysis that fails
    for good, is POSTed to it as JSON, signed with the secret, and sent again with a growing pause until
    the receiver answers 2xx (its delivery log says how it went)."""
    begin_write(session)
    hook = webhooks.create(session=session, name=body.name, url=body.url, secret=body.secret,
                           airframe_id=body.airframe_id, actor=principal.name)
    session.commit()
    return WebhookOut.model_validate(hook)


@router.delete("/webhooks/{webhook_id}", status_code=204, responses=NO_WEBHOOK)
def delete_webhook(webhook_id: Id, session: SessionDep, principal: AdminDep) -> Response:
    """Delete a webhook with its delivery log; deliveries not sent yet are dropped."""
    begin_write(session)
    webhooks.delete(session=session, webhook_id=webhook_id, actor=principal.name)
    session.commit()
    return Response(status_code=204)


BeforeQ = Annotated[int | None, Query(ge=1, le=MAX_ID, description="the `next` of the page before")]


@router.get("/webhooks/{webhook_id}/deliveries", responses=NO_WEBHOOK)
def webhook_deliveries(webhook_id: Id, session: SessionDep, _: AdminDep, before: BeforeQ = None,
                       limit: Annotated[int, Query(ge=1, le=500)] = 100) -> DeliveryPage:
    """The webhook's delivery log, newest first."""
    rows, after = webhooks.deliveries(session=session, webhook_id=webhook_id, before=before, limit=limit)
    return DeliveryPage(deliveries=[DeliveryOut.model_validate(r) for r in rows], next=after)
