"""Request dependencies: settings, a database session per request, and who is asking.

A request is authenticated by ``Authorization: Bearer <token>`` or by the signed session cookie of a
logged-in browser. Unsafe requests that rely on the cookie must carry the session's CSRF token (form
field ``csrf_token`` or header ``X-CSRF-Token``): a bearer token cannot be sent by another site.
"""

from __future__ import annotations

import secrets
from collections.abc import Callable, Iterator
from typing import Annotated

from fastapi import Depends, Path, Request
from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool

from app.config import Settings
from app.errors import AuthError, ForbiddenError, InputError
from app.services import logins, users
from app.services.users import Principal
from app.web.schemas import MAX_ID

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
NO_CREDENTIALS = "log in, or send an API token as 'Authorization: Bearer <token>'"
LOGIN_KEY = "login"  # the session cookie's entry naming the browser's login (app.services.logins)
CSRF_FIELD = "csrf_token"
CSRF_HEADER = "x-csrf-token"


def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


def get_session(request: Request) -> Iterator[Session]:
    factory: sessionmaker[Session] = request.app.state.session_factory
    with factory() as session:
        yield session


SettingsDep = Annotated[Settings, Depends(get_settings)]
SessionDep = Annotated[Session, Depends(get_session)]
# an id in a route's path; one no row can have is answered 404 "no <thing> N" (app.web.errors), as a
# free one is, without asking the database (which cannot take it: PostgreSQL's integer ends at 2^31 - 1)
Id = Annotated[int, Path(ge=1, le=MAX_ID)]


async def one_file(request: Request) -> None:
    """An upload to the API carries one ``file`` part: of two, FastAPI would keep the last alone. The form
    is the one FastAPI parsed already; this runs before the route stores anything."""
    if len((await request.form()).getlist("file")) > 1:
        raise InputError("one file per request: send each log in a request of its own")


def csrf_token(request: Request) -> str:
    """The session's CSRF token, made on first use."""
    token = request.session.get(CSRF_FIELD)
    if not isinstance(token, str):
        token = secrets.token_urlsafe(32)
        request.session[CSRF_FIELD] = token
    return token


async def _check_csrf(request: Request) -> None:
    expected = request.session.get(CSRF_FIELD)
    sent = request.headers.get(CSRF_HEADER)
    if sent is None and request.headers.get("content-type", "").startswith(
            ("application/x-www-form-urlencoded", "multipart/form-data")):
        form = await request.form()
        value = form.get(CSRF_FIELD)
        sent = value if isinstance(value, str) else None
    if not isinstance(expected, str) or sent is None or not secrets.compare_digest(expected, sent):
        raise ForbiddenError("the form has expired or did not come from this site; reload the page")


def identify(session: Session, authorization: str, login_key: object, max_age_s: float) -> Principal:
    """The caller of a request with this Authorization header and this session's LOGIN_KEY, or
    AuthError: a bearer token first, then the logged-in browser's login."""
    if authorization.lower().startswith("bearer "):
        return users.principal_for_token(session=session, token=authorization[7:].strip())
    if not isinstance(login_key, str):
        raise AuthError(NO_CREDENTIALS)
    return logins.principal_for(session=session, key=login_key, max_age_s=max_age_s)


def role_refusal(principal: Principal, role: str) -> str | None:
    """Why ``principal`` may not do what needs ``role``; None when it may."""
    if principal.can(role):
        return None
    return f"this needs the {role} role; {principal.name} is a {principal.role}"


async def current_principal(request: Request, session: SessionDep) -> Principal:
    """The caller, or AuthError (401). The database is asked from the thread pool: a query waiting for
    a lock (the token's UPDATE on a busy SQLite file) must not stall the event loop, and every request
    with it."""
    principal = await run_in_threadpool(identify, session, request.headers.get("authorization", ""),
                                        request.session.get(LOGIN_KEY),
                                        get_settings(request).session_max_age_s)
    if request.method not in SAFE_METHODS and not principal.via_token:
        await _check_csrf(request)
    return principal


PrincipalDep = Annotated[Principal, Depends(current_principal)]


def logged_in_user(principal: PrincipalDep) -> Principal:
    """A user logged in with a password, not an API token (which has no password or account page)."""
    if principal.via_token or principal.user_id is None:
        raise ForbiddenError("this is for a user logged in with a password; an API token has none")
    return principal


UserDep = Annotated[Principal, Depends(logged_in_user)]


def require(role: str) -> Callable[[Principal], Principal]:
    """A dependency that lets through callers of ``role`` or above."""

    def check(principal: PrincipalDep) -> Principal:
        refusal = role_refusal(principal, role)
        if refusal is not None:
            raise ForbiddenError(refusal)
        return principal

    return check


ViewerDep = Annotated[Principal, Depends(require("viewer"))]
MaintainerDep = Annotated[Principal, Depends(require("maintainer"))]
AdminDep = Annotated[Principal, Depends(require("admin"))]
