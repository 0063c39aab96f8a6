"""What every HTML page route shares: rendering a template with the nav's context, flash messages
that survive one redirect, redirects after a form POST, and the CSRF check of the login form."""

from __future__ import annotations

import hashlib
import re
import secrets
from base64 import b64encode
from collections.abc import Callable
from typing import Any
from urllib.parse import urlsplit

from fastapi import Request
from fastapi.responses import RedirectResponse, Response
from sqlalchemy.orm import Session

from app.errors import AnalysisError, ConflictError, ForbiddenError, InputError
from app.services.users import Principal
from app.web.deps import CSRF_FIELD, csrf_token

FLASH_KEY = "flashes"
FLASH_KINDS = ("ok", "error")
# pages load nothing from elsewhere and run no inline script: stored text that slipped past escaping
# still could not run, and no other site may frame a page to trick a click on its forms
SECURITY_HEADERS = {
    "Content-Security-Policy": "default-src 'self'; base-uri 'none'; form-action 'self'; "
                               "frame-ancestors 'none'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "same-origin",
}
_INLINE_SCRIPT = re.compile(r"<script>(.*?)</script>", re.DOTALL)


def docs_headers(html: str) -> dict[str, str]:
    """The security headers of /docs (Swagger UI): its files come from this site as every page's do; the
    one inline script that starts it runs by its hash, and its stylesheet draws icons from data: URLs."""
    hashes = " ".join(f"'sha256-{b64encode(hashlib.sha256(s.encode()).digest()).decode()}'"
                      for s in _INLINE_SCRIPT.findall(html))
    return {**SECURITY_HEADERS,
            "Content-Security-Policy": f"default-src 'self'; script-src 'self' {hashes}; "
                                       "img-src 'self' data:; base-uri 'none'; form-action 'self'; "
                                       "frame-ancestors 'none'"}


ACTIVE = ("queued", "running")  # job statuses of a flight whose result is still to come
REFRESH_S = 5  # how often a page showing such a flight reloads itself
# what a form's user can put right: shown on the form's page; anything else gets the error page
FORM_ERRORS = (InputError, ConflictError, AnalysisError)


def page(request: Request, template: str, principal: Principal | None, /, *, status_code: int = 200,
         headers: dict[str, str] | None = None, **context: Any) -> Response:
    """``template`` rendered for ``principal``, with the CSRF token for its forms and pending flashes."""
    templates = request.app.state.templates
    context.update(principal=principal, csrf=csrf_token(request),
                   flashes=request.session.pop(FLASH_KEY, []))
    response: Response = templates.TemplateResponse(request, template, context, status_code=status_code,
                                                    headers={**SECURITY_HEADERS, **(headers or {})})
    return response


def flash(request: Request, text: str, kind: str = "ok") -> None:
    """A message for the next page this browser renders (after the redirect that follows a POST)."""
    if kind not in FLASH_KINDS:
        raise ValueError(f"unknown flash kind {kind!r}")
    pending = list(request.session.get(FLASH_KEY, []))
    pending.append({"kind": kind, "text": text})
    request.session[FLASH_KEY] = pending[-10:]


def see_other(url: str) -> RedirectResponse:
    """The answer to a form POST: the browser GETs ``url`` (so a reload does not post again)."""
    return RedirectResponse(url, status_code=303)


def local_path(target: str | None) -> str:
    """``target`` when it is a path on this site, else ``/``: a login link cannot send anyone elsewhere.

    Browsers read ``\\`` as ``/`` and drop tabs and newlines, so ``/\\evil`` or ``/\\t/evil`` would
    become ``//evil`` (another host): any of those is refused too.
    """
    if not target or not target.startswith("/") or target.startswith("//"):
        return "/"
    if "\\" in target or any(ord(c) < 0x20 or ord(c) == 0x7F for c in target):
        return "/"
    parts = urlsplit(target)
    return "/" if parts.scheme or parts.netloc else target


def check_form_csrf(request: Request, sent: str | None) -> None:
    """For forms posted before anyone is logged in (the login form): the session's token must match."""
    expected = request.session.get(CSRF_FIELD)
    if not isinstance(expected, str) or not sent or not secrets.compare_digest(expected, sent):
        raise ForbiddenError("the form has expired or did not come from this site; reload the page")


def attempt(request: Request, session: Session, back: str, action: Callable[[], str]) -> Response:
    """Run a form's action and commit; flash its message, or the reason it was refused, then go back."""
    try:
        message = action()
        session.commit()
    except FORM_ERRORS as err:
        session.rollback()
        flash(request, str(err), "error")
    else:
        flash(request, message)
    return see_other(back)
