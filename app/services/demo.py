"""The demo: a simulated fleet put through the real ingest path and analysed, baselines from each
airframe's first healthy flights, and an admin to log in with. Only for an empty database."""

from __future__ import annotations

import logging
import secrets
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.models import FlightLog, User
from app.errors import PropwatchError
from app.services import baselines, users
from app.services.ingest import ingest_upload
from app.sim.fleet import simulate_fleet
from app.storage import CHUNK_BYTES, ensure_dirs
from app.worker import run_worker

log = logging.getLogger(__name__)
DEMO_USER = "demo"
ACTOR = "demo"
# 3 airframes x 6 flights of ~75 s: one stays healthy, one chips a prop at flight 4 and it gets worse,
# one gets new props at flight 4. Seeding takes 3-6 s on 2 cores (tests/services/test_demo.py times it).
AIRFRAMES, FLIGHTS, FLIGHT_S, SEED = 3, 6, 75.0, 0
BASELINE_FLIGHTS = 2  # the first healthy flights of an airframe; together they hold > 32 s of hover


@dataclass(frozen=True)
class DemoLogin:
    name: str
    password: str | None  # None: the user existed already; its password was printed when it was made


def _chunks(path: Path) -> Iterator[bytes]:
    with path.open("rb") as fh:
        while chunk := fh.read(CHUNK_BYTES):
            yield chunk


def _ingest(folder: Path, truth: dict[str, Any], settings: Settings,
            factory: sessionmaker[Session]) -> dict[str, int]:
    """Every simulated log through ``ingest_upload``, as an upload would; file name -> log id."""
    ids = {}
    for flight in sorted(truth["flights"], key=lambda f: f["start_utc"]):
        with factory() as session:
            done = ingest_upload(session=session, settings=settings, chunks=_chunks(folder / flight["file"]),
                                 filename=flight["file"], airframe_name=flight["airframe"], uploader=ACTOR)
            ids[flight["file"]] = done.log.id
    return ids


def _set_baselines(truth: dict[str, Any], ids: dict[str, int], settings: Settings,
                   factory: sessionmaker[Session]) -> None:
    """Each airframe's first healthy flights, before anything happened to its props, as its baseline."""
    for frame in truth["airframes"]:
        first = [ids[f["file"]] for f in truth["flights"]
                 if f["airframe"] == frame["name"] and f["label"] == "healthy" and not f["notes"]]
        chosen = first[:BASELINE_FLIGHTS]
        with factory() as session:
            found = set(session.scalars(select(FlightLog.airframe_id).where(FlightLog.id.in_(chosen))))
            airframe_id = found.pop() if len(found) == 1 else None
            if airframe_id is None:
                log.warning("demo: the flights of %s were not identified; no baseline", frame["name"])
                continue
            try:
                baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                       log_ids=chosen, note="demo: first flights", actor=ACTOR)
            except PropwatchError as err:
                log.warning("demo: no baseline for %s: %s", frame["name"], err)


def _login(factory: sessionmaker[Session]) -> DemoLogin:
    """The demo admin, with a random password shown once; there is no default password."""
    with factory() as session:
        if session.scalar(select(User.id).where(User.name == DEMO_USER)) is not None:
            return DemoLogin(DEMO_USER, None)
        password = secrets.token_urlsafe(12)
        users.create_user(session=session, name=DEMO_USER, role="admin", password=password, actor=ACTOR)
        session.commit()
    return DemoLogin(DEMO_USER, password)


def seed_demo(*, settings: Settings, factory: sessionmaker[Session]) -> DemoLogin | None:
    """Seed the simulated demo fleet when the database holds no flight log; None when it holds some.

    The first analyses run here, in-process; the re-scores queued by the baselines are left to the
    served workers. The schema must be at head.
    """
    with factory() as session:
        if session.scalar(select(FlightLog.id).limit(1)) is not None:
            return None
    ensure_dirs(settings)
    with tempfile.TemporaryDirectory(prefix="demo-", dir=settings.tmp_dir) as tmp:
        folder = Path(tmp)
        truth = simulate_fleet(folder, AIRFRAMES, FLIGHTS, SEED, duration_s=FLIGHT_S).truth
        ids = _ingest(folder, truth, settings, factory)
    run_worker(settings, name="demo-seed", idle_exit=True, factory=factory)
    _set_baselines(truth, ids, settings, factory)
    return _login(factory)
