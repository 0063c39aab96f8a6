"""A real uvicorn server on a free port, on a fresh database and data dir, and clients to talk to it."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn
from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.engine import make_engine, session_factory, session_scope
from app.db.migrate import upgrade
from app.services import users
from app.web.app import create_app
from app.worker import run_worker
from tests.pg import fresh_postgres_url

SECRET = "test-secret-" + "x" * 40
PASSWORD = "correct horse battery"


@dataclass
class Server:
    url: str
    settings: Settings
    engine: Engine
    factory: sessionmaker[Session]

    def token(self, role: str, name: str | None = None) -> str:
        """A fresh API token of ``role``."""
        with session_scope(self.factory) as session:
            _, plain = users.create_token(session=session, name=name or f"{role}-token", role=role,
                                          created_by=None, actor="tests")
        return plain

    def user(self, name: str, role: str, password: str = PASSWORD) -> None:
        with session_scope(self.factory) as session:
            users.create_user(session=session, name=name, role=role, password=password, actor="tests")

    def client(self, token: str | None = None) -> httpx.Client:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=30.0, follow_redirects=False)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _serve(settings: Settings, engine: Engine) -> Iterator[Server]:
    upgrade(engine)
    app = create_app(settings, engine)
    port = _free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning",
                                           lifespan="off"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 15
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("the test server did not start")
        time.sleep(0.02)
    try:
        yield Server(f"http://127.0.0.1:{port}", settings, engine, session_factory(engine))
    finally:
        server.should_exit = True
        thread.join(timeout=15)
        engine.dispose()


def _settings(data_dir: Path, url: str, **extra: object) -> Settings:
    return Settings(data_dir=data_dir, database_url=url, secret_key=SECRET, **extra)  # type: ignore[arg-type]


@pytest.fixture
def server(tmp_path: Path) -> Iterator[Server]:
    """A server on SQLite in a fresh data dir."""
    url = f"sqlite:///{tmp_path / 'propwatch.db'}"
    yield from _serve(_settings(tmp_path / "data", url), make_engine(url))


@pytest.fixture(params=["sqlite", "postgresql"])
def any_server(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Server]:
    """A server on each database the service supports, each fresh."""
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path / 'propwatch.db'}"
        yield from _serve(_settings(tmp_path / "data", url), make_engine(url))
        return
    with fresh_postgres_url() as url:
        yield from _serve(_settings(tmp_path / "data", url), make_engine(url))


SMALL_UPLOAD_BYTES = 100_000


@pytest.fixture
def small_server(tmp_path: Path) -> Iterator[Server]:
    """A server on SQLite that takes uploads of at most SMALL_UPLOAD_BYTES."""
    url = f"sqlite:///{tmp_path / 'propwatch.db'}"
    yield from _serve(_settings(tmp_path / "data", url, max_upload_bytes=SMALL_UPLOAD_BYTES),
                      make_engine(url))


@pytest.fixture(scope="session")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., Path]:
    """A simulated DataFlash log (written once per distinct options): no real data needed."""
    from app.sim.simulator import FlightOptions, simulate_flight

    folder = tmp_path_factory.mktemp("sim_logs")
    cache: dict[FlightOptions, Path] = {}

    def make(**options: Any) -> Path:
        key = FlightOptions(**options)
        if key not in cache:
            cache[key] = folder / f"sim{len(cache)}.bin"
            simulate_flight(cache[key], key)
        return cache[key]

    return make


@pytest.fixture
def browsers(request: pytest.FixtureRequest) -> Iterator[Callable[[], httpx.Client]]:
    """New browser-like clients of the test's server (``any_server`` when the test uses it, else
    ``server``); they accept HTML, so errors come back as pages; each has its own cookie jar; all are
    closed when the test ends."""
    server: Server = request.getfixturevalue("any_server" if "any_server" in request.fixturenames
                                             else "server")
    opened: list[httpx.Client] = []

    def new() -> httpx.Client:
        client = server.client()
        client.headers["Accept"] = "text/html,application/xhtml+xml"
        opened.append(client)
        return client

    yield new
    for client in opened:
        client.close()


@pytest.fixture
def worked(server: Server) -> Iterator[Server]:
    """The server with a worker thread that polls for jobs, as `propwatch serve` runs one."""
    stop = threading.Event()
    thread = threading.Thread(target=run_worker, args=(server.settings,),
                              kwargs={"name": "client-tests", "stop": stop, "factory": server.factory},
                              daemon=True)
    thread.start()
    yield server
    stop.set()
    thread.join(timeout=30)
