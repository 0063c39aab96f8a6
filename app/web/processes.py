"""Several web processes on one port (``serve --web-processes N``), under uvicorn's supervisor.

One Python process runs one request's Python at a time, so on a machine with several cores a single web
process is the limit under load while the cores idle. Here the supervisor binds the port once and starts
N processes (each imports the app itself, with its own database engine), restarts one that dies and
stops them all on SIGTERM. Each builds its app from the environment ``serve`` set up: the same settings.
Login failures are counted per process (app.web.login_limits), so each allows its share of the limits.
"""

from __future__ import annotations

import os
import secrets

from fastapi import FastAPI

from app.config import Settings
from app.runtime import freeze_heap
from app.web.protocol import bounded_headers

APP = "app.web.processes:create"


def create() -> FastAPI:
    """The app of one web process (uvicorn calls this in each; the supervisor hands its children only
    what pickles, so the protocol goes by import path and gets its timeout here)."""
    from app.web.app import create_app

    settings = Settings()
    bounded_headers(settings.header_timeout_s)
    app = create_app(settings)
    freeze_heap()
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
                            http="app.web.protocol:BoundedHeaders",
                            limit_concurrency=max(1, settings.max_connections // count))
    socket = config.bind_socket()
    try:
        Multiprocess(config, sockets=[socket]).run()
    finally:
        socket.close()
