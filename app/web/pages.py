"""Server-rendered HTML pages (Jinja2). They read stored results only; nothing is recomputed on view.

This module holds logging in and out and the pages that only read; the forms of maintainers and
admins are in ``pages_maintain`` and ``pages_admin``, included below.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Form, Query, Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from app.analysis import ENGINE_VERSION
from app.analysis.render import PAGE_HEIGHT_PX, WIDTH_PX
from app.db.engine import begin_write
from app.errors import AuthError, ForbiddenError
from app.services import accounts, baselines, history, logins, maintenance, users
from app.web import pages_admin, pages_maintain
from app.web.advice import advise
from app.web.chart import chart_data
from app.web.deps import (
    CSRF_FIELD,
    LOGIN_KEY,
    Id,
    PrincipalDep,
    SessionDep,
    UserDep,
    ViewerDep,
    csrf_token,
)
from app.web.login_limits import LoginLimits, TooManyLogins
from app.web.render import ACTIVE, REFRESH_S, attempt, check_form_csrf, flash, local_path, page, see_other
from app.web.schemas import Text

router = APIRouter(include_in_schema=False)


@router.get("/login")
def login_form(request: Request, next_: Annotated[str, Query(alias="next")] = "/") -> Response:
    return page(request, "login.html", None, next=local_path(next_), name="")


@router.post("/login")
async def login(request: Request, session: SessionDep, name: Annotated[Text, Form()],
                password: Annotated[str, Form()], sent: Annotated[str, Form(alias=CSRF_FIELD)] = "",
                next_: Annotated[str, Form(alias="next")] = "/") -> Response:
    """Async, so that logins waiting for a password-check slot hold no thread (app.web.login_limits);
    the database and the hashing run in worker threads."""
    check_form_csrf(request, sent)
    target = local_path(next_)
    limits: LoginLimits = request.app.state.login_limits
    address = request.client.host if request.client else "unknown"

    def start() -> str:
        principal = users.authenticate(session=session, name=name, password=password)
        key = logins.start(session=session, principal=principal)
        session.commit()  # the login, and a password hash upgraded on the way
        return key

    try:
        limits.check(name, address)
        key = await limits.password_check(start)
    except TooManyLogins as err:
        return page(request, "login.html", None, status_code=429, next=target, name=name, error=str(err),
                    headers={"Retry-After": str(err.retry_after_s)})
    except AuthError as err:
        await run_in_threadpool(session.rollback)
        limits.failed(name, address)
        return page(request, "login.html", None, status_code=401, next=target, name=name, error=str(err))
    limits.succeeded(name)
    request.session.clear()  # a new session on login: nothing set before it carries over
    request.session[LOGIN_KEY] = key
    csrf_token(request)
    return see_other(target)


@router.post("/logout")
def logout(request: Request, session: SessionDep, principal: PrincipalDep) -> Response:
    key = request.session.get(LOGIN_KEY)
    if isinstance(key, str):
        begin_write(session)
        logins.end(session=session, key=key)
        session.commit()
    request.session.clear()
    flash(request, f"{principal.name} logged out")
    return see_other("/login")


@router.get("/account")
def account(request: Request, principal: PrincipalDep) -> Response:
    return page(request, "account.html", principal)


@router.post("/account/password")
def change_password(request: Request, session: SessionDep, principal: UserDep,
                    current: Annotated[str, Form()], new: Annotated[str, Form()]) -> Response:
    key = request.session.get(LOGIN_KEY)
    if principal.user_id is None or not isinstance(key, str):  # UserDep has made sure of both
        raise ForbiddenError("this is for a user logged in with a password")
    user_id = principal.user_id

    def action() -> str:
        accounts.change_password(session=session, user_id=user_id, current=current, new=new, keep_key=key)
        return "password changed: your other logins ended"

    begin_write(session)
    return attempt(request, session, "/account", action)


@router.get("/")
def fleet(request: Request, session: SessionDep, principal: ViewerDep) -> Response:
    return page(request, "fleet.html", principal, rows=history.fleet(session=session),
                unassigned=history.unassigned(session=session), counts=history.counts(session=session))


@router.get("/airframes/{airframe_id}")
def airframe(request: Request, session: SessionDep, principal: ViewerDep, airframe_id: Id,
             before: Annotated[str | None, Query(max_length=200)] = None) -> Response:
    record = history.history(session=session, airframe_id=airframe_id, before=before)
    others = [(i, n) for i, n in history.airframe_names(session=session) if i != airframe_id]
    events = maintenance.events(session=session, airframe_id=airframe_id)
    has_active = any(b.active for b in record.baselines)
    retired_by = None if has_active else maintenance.retired_by(session=session, airframe_id=airframe_id)
    chart = chart_data(record, events, newest=before is None)
    building = any(b.state == baselines.BUILDING for b in record.baselines)
    return page(request, "airframe.html", principal, history=record, chart=chart,
                refresh_s=REFRESH_S if building else None,
                events=events, describe=maintenance.describe, kinds=maintenance.KINDS, retired_by=retired_by,
                has_active=has_active, engine_version=ENGINE_VERSION,
                candidates=[f for f in record.flights if f.status == "done"], others=others)


@router.get("/flights/{log_id}")
def flight(request: Request, session: SessionDep, principal: ViewerDep, log_id: Id) -> Response:
    entry = history.flight(session=session, log_id=log_id)
    baseline_id = entry.analysis.baseline_id if entry.analysis is not None else None
    refresh_s = REFRESH_S if entry.status in ACTIVE else None
    baseline = history.baseline(session=session, baseline_id=baseline_id)
    windows = [[w["start_s"], w["end_s"]] for w in entry.analysis.hover_windows] if entry.analysis else []
    movable = entry.log.airframe is None or entry.log.airframe.board_id is None
    names = [n for _, n in history.airframe_names(session=session)] if movable else []
    return page(request, "flight.html", principal, entry=entry, refresh_s=refresh_s, baseline=baseline,
                movable=movable, airframe_names=names,
                windows=windows,
                advice=advise(entry.analysis, baseline) if entry.status == "done" else None,
                png_width=WIDTH_PX, png_height=PAGE_HEIGHT_PX)


router.include_router(pages_maintain.router)
router.include_router(pages_admin.router)
