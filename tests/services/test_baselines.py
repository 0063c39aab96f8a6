"""Setting a baseline on SQLite and PostgreSQL while other requests and workers change the database."""

from __future__ import annotations

import os
import threading

import pytest
from sqlalchemy import func, select
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.models import Baseline
from app.errors import NotFoundError
from app.services import baselines, removal
from app.store import features_key
from tests.services.conftest import GOOD, analysed_flights, block_blob, restore_blob

GOOD_2 = "propcut/good_prop_hover_1.BIN"


@pytest.mark.realdata
def test_the_logs_are_read_outside_a_transaction_and_the_flights_checked_again_before_the_write(
        factory: sessionmaker[Session], settings: Settings) -> None:
    (first, second), airframe_id = analysed_flights(factory, settings, GOOD, GOOD_2)
    for log_id in (first, second):  # without their kept features, the logs themselves are read
        (settings.data_dir / features_key(log_id)).unlink()
    saved = block_blob(settings, factory, second)  # the flights are read in id order: this one last
    outcome: list[BaseException] = []
    request = factory()

    def build() -> None:
        try:
            baselines.set_baseline(session=request, settings=settings, airframe_id=airframe_id,
                                   log_ids=[first, second], note="", actor="tests")
        except BaseException as err:  # looked at by the test's thread
            outcome.append(err)

    thread = threading.Thread(target=build)
    thread.start()
    pipe = os.open(saved.with_name(saved.name.removesuffix(".saved")), os.O_WRONLY)  # it reads `second`
    try:
        # the baseline is built from logs that take seconds to read: no transaction is held meanwhile
        assert not request.in_transaction()
        with factory() as other:  # meanwhile a maintainer deletes the flight that was read first
            removal.delete_log(session=other, settings=settings, log_id=first, actor="tests")
    finally:
        restore_blob(saved)
        os.write(pipe, saved.with_name(saved.name.removesuffix(".saved")).read_bytes()[:64 * 1024])
        os.close(pipe)
        thread.join(60)
        request.close()
    assert not thread.is_alive()
    assert len(outcome) == 1 and isinstance(outcome[0], NotFoundError), outcome
    assert str(outcome[0]) == f"no log {first}"
    with factory() as session:
        assert session.scalar(select(func.count()).select_from(Baseline)) == 0
