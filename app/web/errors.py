"""The one place where propwatch's errors become HTTP answers: ``{"detail": str}`` for the API, a
page for browsers (and a redirect to the login page when they are not logged in). A database that
cannot be reached, or stays locked past its busy timeout, is a 503; one that refuses a write because
its disk is full is a 507."""

from __future__ import annotations

import errno
import logging
from urllib.parse import quote

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, RedirectResponse, Response
from sqlalchemy.exc import OperationalError, SQLAlchemyError
from sqlalchemy.exc import TimeoutError as PoolTimeoutError
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.errors import (
    AnalysisError,
    AuthError,
    ConflictError,
    DiskFullError,
    ForbiddenError,
    InputError,
    LogFormatError,
    NotFoundError,
    PropwatchError,
    StoreUnavailableError,
    UploadTooLargeError,
)
from app.services.users import Principal
from app.web.deps import LOGIN_KEY, identify
from app.web.render import SECURITY_HEADERS

log = logging.getLogger(__name__)
UNAVAILABLE = "the database is unavailable or busy; try again shortly"
DISK_FULL = DiskFullError.MESSAGE
SQLITE_FULL = 13  # sqlite3.SQLITE_FULL, "database or disk is full"
PG_DISK_FULL = "53100"  # PostgreSQL's SQLSTATE disk_full


def disk_full(err: Exception) -> bool:
    """Whether the database refused a write because its disk is full (SQLite or PostgreSQL)."""
    orig = getattr(err, "orig", None)
    if orig is None:
        return False
    text = str(orig)
    return (getattr(orig, "sqlite_errorcode", None) == SQLITE_FULL
            or getattr(orig, "sqlstate", None) == PG_DISK_FULL
            or "database or disk is full" in text or "No space left on device" in text)

STATUS: dict[type[PropwatchError], int] = {
    LogFormatError: 400,
    InputError: 400,
    AuthError: 401,
    ForbiddenError: 403,
    NotFoundError: 404,
    ConflictError: 409,
    UploadTooLargeError: 413,
    AnalysisError: 422,
    DiskFullError: 507,
    StoreUnavailableError: 503,
}


def status_of(err: PropwatchError) -> int:
    for kind in type(err).__mro__:
        if kind in STATUS:
            return STATUS[kind]
    return 500


def wants_html(request: Request) -> bool:
    return not request.url.path.startswith("/api/") and "text/html" in request.headers.get("accept", "")


def _page_principal(request: Request, status: int) -> Principal | None:
    """Who the error page is for, so that it keeps their navigation; None when the session has no
    login, or the database cannot say (a 503 or 507 does not ask it again)."""
    key = (request.scope.get("session") or {}).get(LOGIN_KEY)
    if not isinstance(key, str) or status in (503, 507):
        return None
    try:
        with request.app.state.session_factory() as session:
            return identify(session, "", key, request.app.state.settings.session_max_age_s)
    except (PropwatchError, SQLAlchemyError) as err:
        if not isinstance(err, PropwatchError):
            log.warning("an error page's user could not be looked up: %s", type(err).__name__)
        return None


async def answer(request: Request, status: int, detail: str) -> Response:
    if wants_html(request):
        if status == 401:
            target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
            return RedirectResponse(f"/login?next={quote(target, safe='/')}", status_code=303)
        principal = await run_in_threadpool(_page_principal, request, status)
        templates = request.app.state.templates
        page: Response = templates.TemplateResponse(
            request, "error.html", {"status": status, "detail": detail, "principal": principal},
            status_code=status, headers=SECURITY_HEADERS)
        return page
    headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
    return JSONResponse({"detail": detail}, status_code=status, headers=headers)


def validation_detail(err: RequestValidationError) -> str:
    """FastAPI's list of field errors as one line, e.g. ``log_ids: Field required``."""
    parts = []
    for item in err.errors():
        loc = [str(part) for part in item.get("loc", ())]
        if len(loc) > 1 and loc[0] in ("body", "query", "path", "header", "cookie"):
            loc = loc[1:]
        parts.append(f"{'.'.join(loc)}: {item.get('msg', 'invalid')}" if loc else str(item.get("msg")))
    return "; ".join(parts) or "the request is not valid"


OUT_OF_RANGE = frozenset({"greater_than_equal", "less_than_equal", "int_parsing_size"})


def missing_thing(err: RequestValidationError) -> str | None:
    """``no log N`` for a path id no row can have (``Id`` in app.web.deps): it names nothing, as a
    free id does. Not a number at all stays a 422."""
    for item in err.errors():
        loc = item.get("loc", ())
        if (len(loc) == 2 and loc[0] == "path" and str(loc[1]).endswith("_id")
                and item.get("type") in OUT_OF_RANGE):
            return f"no {str(loc[1]).removesuffix('_id')} {item.get('input')}"
    return None


def install(app: FastAPI) -> None:
    @app.exception_handler(PropwatchError)
    async def _propwatch_error(request: Request, err: PropwatchError) -> Response:
        return await answer(request, status_of(err), str(err))

    # unknown paths and wrong methods: a page for browsers, {"detail"} for scripts
    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, err: StarletteHTTPException) -> Response:
        detail = err.detail if isinstance(err.detail, str) else "the request cannot be served"
        if err.status_code == 404 and detail == "Not Found":
            detail = f"there is nothing at {request.url.path}"
        response = await answer(request, err.status_code, detail)
        for name, value in (err.headers or {}).items():
            response.headers.setdefault(name, value)
        return response

    # the reason goes to the server's log only: the statement and its parameters are no one else's
    @app.exception_handler(OperationalError)
    @app.exception_handler(PoolTimeoutError)
    async def _database_error(request: Request, err: Exception) -> Response:
        if disk_full(err):
            log.error("%s %s: the database's disk is full", request.method, request.url.path, exc_info=err)
            return await answer(request, 507, DISK_FULL)
        log.error("%s %s: the database cannot be used", request.method, request.url.path, exc_info=err)
        return await answer(request, 503, UNAVAILABLE)

    # a file the server writes on the way (a form's spooled upload) finds the data dir's disk full
    @app.exception_handler(OSError)
    async def _os_error(request: Request, err: OSError) -> Response:
        if err.errno != errno.ENOSPC:
            raise err
        log.error("%s %s: the data dir's disk is full", request.method, request.url.path)
        return await answer(request, 507, DISK_FULL)

    # the contract's errors are {"detail": str}; FastAPI's own would be a list of objects
    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, err: RequestValidationError) -> Response:
        missing = missing_thing(err)
        if missing is not None:
            return await answer(request, 404, missing)
        # text that holds control characters (app.web.schemas.Text) is bad input, as a bad name is
        bad_text = all(item.get("type") == "control_characters" for item in err.errors())
        return await answer(request, 400 if bad_text else 422, validation_detail(err))
