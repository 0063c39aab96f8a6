"""The demo seed: a simulated fleet through the real ingest path, analysed, with baselines and a login."""

from __future__ import annotations

import time

import pytest
from sqlalchemy import func, select
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.models import Airframe, Analysis, Baseline, FlightLog, Job
from app.services import demo, users
from app.worker import run_worker


@pytest.mark.parametrize("empty_engine", ["sqlite"], indirect=True)
def test_the_demo_fleet_is_seeded_once_and_shows_verdicts(factory: sessionmaker[Session],
                                                          settings: Settings) -> None:
    started = time.monotonic()
    login = demo.seed_demo(settings=settings, factory=factory)
    seeded_s = time.monotonic() - started
    assert login is not None and login.name == "demo" and login.password
    assert seeded_s < 30, seeded_s  # about 3 s on 2 cores
    with factory() as session:
        principal = users.authenticate(session=session, name="demo", password=login.password)
        assert principal.role == "admin"
        assert session.scalar(select(func.count()).select_from(FlightLog)) == demo.AIRFRAMES * demo.FLIGHTS
        assert session.scalar(select(func.count()).select_from(Airframe)) == demo.AIRFRAMES
        actives = session.scalars(select(Baseline).where(Baseline.active)).all()
        assert len(actives) == demo.AIRFRAMES and {b.note for b in actives} == {"demo: first flights"}
        assert session.scalar(select(Job.id).where(Job.status == "queued")) is not None  # for the workers

    run_worker(settings, idle_exit=True, factory=factory)  # what `serve`'s workers do next
    with factory() as session:
        latest = select(func.max(Analysis.id)).group_by(Analysis.log_id)
        rows = session.execute(select(FlightLog.original_name, Analysis.status, Analysis.verdict)
                               .join(Analysis, Analysis.log_id == FlightLog.id)
                               .where(Analysis.id.in_(latest))).all()
    assert len(rows) == demo.AIRFRAMES * demo.FLIGHTS and {r.status for r in rows} == {"ok"}
    flagged = {r.original_name for r in rows if r.verdict != "healthy"}
    # the chipped airframe's damaged flights (4-6 of quad-02), and nothing else
    assert flagged and flagged <= {"quad-02_004.bin", "quad-02_005.bin", "quad-02_006.bin"}

    assert demo.seed_demo(settings=settings, factory=factory) is None  # the database holds logs now
