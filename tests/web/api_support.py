"""What the API tests share: uploading, running the queued jobs, and checking the error shape."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx
from sqlalchemy import func, select

from app.db.models import FlightLog, Job
from app.worker import run_worker
from tests.web.conftest import Server

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def upload(client: httpx.Client, data: bytes | Path, name: str = "flight.bin",
           airframe: str | None = None) -> httpx.Response:
    body = data.read_bytes() if isinstance(data, Path) else data
    form = {"airframe": airframe} if airframe is not None else None
    return client.post("/api/v1/logs", files={"file": (name, body, "application/octet-stream")}, data=form)


def run_jobs(server: Server) -> int:
    """Run every job that is due, in this thread; returns how many ran."""
    return run_worker(server.settings, name="tests", idle_exit=True, factory=server.factory)


def problem(answer: httpx.Response, status: int) -> str:
    """The detail of an error answer, after checking it is ``{"detail": str}`` with ``status``."""
    assert answer.status_code == status, answer.text
    assert answer.headers["content-type"].startswith("application/json")
    body: dict[str, Any] = answer.json()
    assert list(body) == ["detail"] and isinstance(body["detail"], str) and body["detail"], body
    return str(body["detail"])


def stored(server: Server) -> tuple[int, int, list[Path], list[Path]]:
    """Logs and jobs in the database, and the files in blobs/ and tmp/."""
    with server.factory() as session:
        logs = session.scalar(select(func.count()).select_from(FlightLog)) or 0
        jobs = session.scalar(select(func.count()).select_from(Job)) or 0
    settings = server.settings
    return logs, jobs, sorted(settings.blobs_dir.glob("*")), sorted(settings.tmp_dir.glob("*"))


def nothing_stored(server: Server) -> None:
    assert stored(server) == (0, 0, [], [])
