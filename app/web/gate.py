"""Who may send an upload's body, decided from its headers before a byte of the body is read.

A made-up token or cookie must not make the server read and spool gigabytes before it answers 401, so
an upload's caller is looked up (token or signed session) and its role checked first; only a
maintainer's body is read. The route checks again, as every route does.
"""

from __future__ import annotations

import logging
from collections.abc import Awaitable, Callable

from fastapi import Request
from fastapi.responses import RedirectResponse, Response
from sqlalchemy.exc import OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeoutError
from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool
from starlette.types import Scope

from app.errors import AuthError
from app.web.deps import LOGIN_KEY, identify, role_refusal
from app.web.errors import DISK_FULL, UNAVAILABLE, answer, disk_full

log = logging.getLogger(__name__)
UPLOAD_ROLE = "maintainer"
Gate = Callable[[Scope], Awaitable[Response | None]]


def upload_gate(factory: sessionmaker[Session], max_age_s: float) -> Gate:
    """The refusal for an upload's caller (401, 403, or 503/507 when the database cannot say), or None."""

    def refusal(authorization: str, login_key: object) -> tuple[int, str] | None:
        try:
            with factory() as session:
                principal = identify(session, authorization, login_key, max_age_s)
        except AuthError as err:
            return 401, str(err)
        except (OperationalError, PoolTimeoutError) as err:
            log.error("an upload's caller could not be looked up", exc_info=err)
            return (507, DISK_FULL) if disk_full(err) else (503, UNAVAILABLE)
        why = role_refusal(principal, UPLOAD_ROLE)
        return None if why is None else (403, why)

    async def check(scope: Scope) -> Response | None:
        request = Request(scope)
        session = scope.get("session") or {}
        found = await run_in_threadpool(refusal, request.headers.get("authorization", ""),
                                        session.get(LOGIN_KEY))
        if found is None:
            return None
        status, detail = found
        if status == 401 and request.url.path == "/upload":  # the page's form: back to the login
            response: Response = RedirectResponse("/login?next=/upload", status_code=303)
        else:
            response = await answer(request, status, detail)
        response.headers["connection"] = "close"  # the body it came with is not read
        return response

    return check
