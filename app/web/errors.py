"""The one place where propwatch's errors become HTTP answers: ``{"detail": str}`` for the API, a
page for browsers (and a redirect to the login page when they are not logged in)."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, RedirectResponse, Response

from app.errors import (
    AnalysisError,
    AuthError,
    ConflictError,
    ForbiddenError,
    InputError,
    LogFormatError,
    NotFoundError,
    PropwatchError,
    UploadTooLargeError,
)

STATUS: dict[type[PropwatchError], int] = {
    LogFormatError: 400,
    InputError: 400,
    AuthError: 401,
    ForbiddenError: 403,
    NotFoundError: 404,
    ConflictError: 409,
    UploadTooLargeError: 413,
    AnalysisError: 422,
}


def status_of(err: PropwatchError) -> int:
    for kind in type(err).__mro__:
        if kind in STATUS:
            return STATUS[kind]
    return 500


def wants_html(request: Request) -> bool:
    return not request.url.path.startswith("/api/") and "text/html" in request.headers.get("accept", "")


def install(app: FastAPI) -> None:
    @app.exception_handler(PropwatchError)
    async def _propwatch_error(request: Request, err: PropwatchError) -> Response:
        status = status_of(err)
        if wants_html(request):
            if status == 401:
                return RedirectResponse(f"/login?next={request.url.path}", status_code=303)
            templates = request.app.state.templates
            page: Response = templates.TemplateResponse(
                request, "error.html", {"status": status, "detail": str(err)}, status_code=status)
            return page
        headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
        return JSONResponse({"detail": str(err)}, status_code=status, headers=headers)
