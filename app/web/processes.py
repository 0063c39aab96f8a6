"""Several web processes on one port (``serve --web-processes N``), under uvicorn's supervisor.

One Python process runs one request's Python at a time, so on a machine with several cores a single web
process is the limit under load while the cores idle. Here the supervisor binds the port once and starts
N processes (each imports the app itself, with its own database engine), restarts one that dies and
stops them all on SIGTERM. Each builds its app from the environment ``serve`` set up: the same settings.
Login failures are counted per process (app.web.login_limits), so each allows its share of the limits.
"""

from __future__ import annotations

import gc
import os
import secrets

from fastapi import FastAPI

from app.config import Settings
from app.web.protocol import BoundedHeaders

APP = "app.web.processes:create"


class Headers(BoundedHeaders):
    """The protocol each process runs, by import path (the supervisor hands its children only what
    pickles); ``create`` sets its header timeout from the settings."""


def create() -> FastAPI:
    """The app of one web process (uvicorn calls this in each)."""
    from app.web.app import create_app

    settings = Settings()
    Headers.header_timeout_s = settings.header_timeout_s
    app = create_app(settings)
    gc.collect()
    gc.freeze()  # as serve does: what start-up built stays out of later collections
    return app


def run(settings: Settings, *, host: str, port: int, count: int) -> None:
    """Serve the app from ``count`` processes until SIGTERM or SIGINT."""
    import uvicorn
    from uvicorn.supervisors import Multiprocess

    os.environ |= {"PROPWATCH_DATA_DIR": str(settings.data_dir.resolve()),
                   "PROPWATCH_DATABASE_URL": settings.db_url, "PROPWATCH_WEB_PROCESSES": str(count),
                   "PROPWATCH_DEMO": "1" if settings.demo else "0",
                   # demo mode signs cookies with a key of its own: one for all the processes
                   "PROPWATCH_SECRET_KEY": settings.secret_key or secrets.token_urlsafe(32)}
    config = uvicorn.Config(APP, factory=True, workers=count, host=host, port=port, log_level="info",
                            proxy_headers=True, forwarded_allow_ips=settings.forwarded_allow_ips,
                            http=f"{__name__}:Headers",
                            limit_concurrency=max(1, settings.max_connections // count))
    socket = config.bind_socket()
    try:
        Multiprocess(config, sockets=[socket]).run()
    finally:
        socket.close()
