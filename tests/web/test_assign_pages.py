"""A log that names no board put on an airframe from its page; a log whose board decides its airframe
offers no such form, and the service refuses to move it."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from sqlalchemy import select

from app.db.models import FlightLog, Job
from app.errors import ConflictError
from app.services import airframes
from tests.logs.test_imu_csv import imu_file, seconds
from tests.web.api_support import run_jobs, upload
from tests.web.conftest import Server
from tests.web.pages_support import Browsers, csrf_of, logged_in, one, soup, text


def test_a_log_without_a_board_is_put_on_an_airframe_from_its_page(
        server: Server, browsers: Browsers, sim_log: Callable[..., Path], tmp_path: Path) -> None:
    crew = logged_in(server, browsers, "maintainer")
    csv = imu_file(tmp_path / "rig.csv", "timestamp", ["accel_x", "accel_y", "accel_z"], seconds(2000))
    with server.client(server.token("maintainer")) as client:
        boardless = upload(client, csv, "rig.csv").json()["id"]  # an IMU CSV names no board
        boarded = upload(client, sim_log(), "whole.bin").json()["id"]
    run_jobs(server)
    page = soup(crew.get(f"/flights/{boardless}"))
    form = one(page, "#assign-form")
    assert "This log names no board" in text(form, "label")
    answer = crew.post(str(form["action"]), data={"name": "Quad 7", "csrf_token": csrf_of(form)})
    assert answer.status_code == 303
    moved = soup(crew.get(answer.headers["location"]))
    assert text(moved, ".flash-ok") == "the log is now on airframe Quad 7; it is queued to be scored there"
    assert text(moved, ".summary a.airframe-link") == "Quad 7"
    with server.factory() as session:
        assert session.scalars(select(Job.status).where(Job.log_id == boardless)).all()[-1] == "queued"
    assert run_jobs(server) == 1
    with server.factory() as session:
        row = session.get_one(FlightLog, boardless)
        assert row.airframe is not None and row.airframe.name == "Quad 7"  # the worker leaves it there

    assert not soup(crew.get(f"/flights/{boarded}")).select("#assign-form")
    with server.factory() as session, pytest.raises(ConflictError, match="merge the two airframes"):
        airframes.assign_log(session=session, log_id=boarded, name="Quad 7", actor="tests")
    bad = crew.post(f"/flights/{boardless}/airframe", data={"name": "<b>x</b>", "csrf_token": csrf_of(form)})
    assert "the airframe name may hold" in text(soup(crew.get(bad.headers["location"])), ".flash-error")
