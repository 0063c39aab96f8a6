"""``create_app(settings)``: the FastAPI application on one database and one data dir."""

from __future__ import annotations

import hashlib
from functools import cache
from pathlib import Path

import fastapi_offline
from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from fastapi.templating import Jinja2Templates
from sqlalchemy import Engine, text
from starlette.middleware.sessions import SessionMiddleware
from starlette.types import Message, Receive, Scope, Send

from app.config import Settings
from app.db.engine import make_engine, session_factory
from app.storage import ensure_dirs
from app.web import api, api_admin, errors, pages
from app.web.deps import ViewerDep
from app.web.gate import upload_gate
from app.web.limits import BodyLimit
from app.web.login_limits import LoginLimits
from app.web.render import docs_headers
from app.web.trend import trend_markup

ROOT = Path(__file__).resolve().parents[2]
TEMPLATES_DIR = ROOT / "templates"
STATIC_DIR = ROOT / "static"
SESSION_COOKIE = "propwatch_session"
# Swagger UI's script and stylesheet, from a package: /docs works offline and loads nothing from elsewhere
DOCS_ASSETS_DIR = Path(fastapi_offline.__file__).resolve().parent / "static"
DOCS_ASSETS = "/docs/assets"


@cache
def _static_version(path: str) -> str:
    return hashlib.sha256((STATIC_DIR / path).read_bytes()).hexdigest()[:12]


def static_url(path: str) -> str:
    """A static file's URL with its content hash, so browsers may cache it for good."""
    return f"/static/{path}?v={_static_version(path)}"


class Sessions(SessionMiddleware):
    """Starlette's signed-cookie sessions (the CSRF token lives in them too), whose cookie is also
    ``Secure`` when the request came over HTTPS: uvicorn sets the scheme from ``X-Forwarded-Proto`` when
    the proxy is trusted (PROPWATCH_FORWARDED_ALLOW_IPS). PROPWATCH_SECURE_COOKIES makes it always so."""

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope.get("scheme") != "https" or "secure" in self.security_flags:
            await super().__call__(scope, receive, send)
            return
        name = self.session_cookie.encode() + b"="

        async def secured(message: Message) -> None:
            if message["type"] == "http.response.start":
                message["headers"] = [
                    (key, value + b"; secure" if key == b"set-cookie" and value.startswith(name) else value)
                    for key, value in message.get("headers", [])]
            await send(message)

        await super().__call__(scope, receive, secured)


def create_app(settings: Settings, engine: Engine | None = None) -> FastAPI:
    """The application; the schema must already be at head (``propwatch migrate`` or ``serve``)."""
    ensure_dirs(settings)
    engine = engine or make_engine(settings.db_url)
    # /docs and /openapi.json are routes below, behind a login like everything but /healthz and /login
    # operation ids are the routes' function names (upload_log, get_log): what generated clients call
    app = FastAPI(title="propwatch", version="0.1.0", docs_url=None, redoc_url=None, openapi_url=None,
                  description="Propeller damage from flight logs: uploads, analyses, baselines, history.",
                  generate_unique_id_function=lambda route: route.name)
    app.state.settings = settings
    app.state.engine = engine
    app.state.session_factory = session_factory(engine)
    templates = Jinja2Templates(directory=str(TEMPLATES_DIR))
    # the templates ship with the release: no stat of every file on every render to see whether it changed
    templates.env.auto_reload = False
    templates.env.globals["static_url"] = static_url
    templates.env.globals["trend_markup"] = trend_markup
    app.state.templates = templates
    # each of several web processes counts the failures it sees: its share of the limits keeps the sum
    share = settings.web_processes
    app.state.login_limits = LoginLimits(per_account=-(-settings.login_failures_per_account // share),
                                         per_address=-(-settings.login_failures_per_address // share),
                                         window_s=settings.login_window_s)
    # a body over its limit, or an upload from a caller who may not upload, is refused before routing
    # or form parsing read it; the sessions around it read no body, and give the gate the session
    app.add_middleware(BodyLimit, max_upload_bytes=settings.max_upload_bytes,
                       upload_gate=upload_gate(app.state.session_factory, settings.session_max_age_s),
                       body_idle_s=settings.body_idle_timeout_s)
    app.add_middleware(Sessions, secret_key=settings.signing_key, session_cookie=SESSION_COOKIE,
                       max_age=settings.session_max_age_s, same_site="lax",
                       https_only=settings.secure_cookies)
    app.mount("/static", StaticFiles(directory=str(STATIC_DIR)), name="static")
    app.mount(DOCS_ASSETS, StaticFiles(directory=str(DOCS_ASSETS_DIR)), name="docs-assets")
    errors.install(app)
    app.include_router(api.router)
    app.include_router(api_admin.router)
    app.include_router(pages.router)

    @app.get("/openapi.json", include_in_schema=False)
    def openapi(_: ViewerDep) -> JSONResponse:
        return JSONResponse(app.openapi())

    docs_page = bytes(get_swagger_ui_html(
        openapi_url="/openapi.json", title="propwatch API",
        swagger_js_url=f"{DOCS_ASSETS}/swagger-ui-bundle.js", swagger_css_url=f"{DOCS_ASSETS}/swagger-ui.css",
        swagger_favicon_url="/favicon.ico").body).decode()
    docs_security = docs_headers(docs_page)

    @app.get("/docs", include_in_schema=False)
    def docs(_: ViewerDep) -> HTMLResponse:
        return HTMLResponse(docs_page, headers=docs_security)

    @app.get("/healthz", include_in_schema=False)
    def healthz(request: Request) -> JSONResponse:
        try:
            with request.app.state.engine.connect() as conn:
                conn.execute(text("SELECT 1"))
        except Exception as err:  # any database failure means: not ready
            return JSONResponse({"status": "unavailable", "detail": type(err).__name__}, status_code=503)
        return JSONResponse({"status": "ok"})

    return app
