"""Deleting a log: everything of it goes, nothing else; a baseline's flights are kept."""

from __future__ import annotations

from sqlalchemy import func, select

from app.db.models import Analysis, AuditEvent, FlightLog, Job
from tests.conftest import realdata_path
from tests.web.api_support import problem, run_jobs, upload
from tests.web.conftest import Server
from tests.web.pages_support import Browsers, logged_in, one, page_csrf, soup

HEALTHY = "propcut/good_prop_hover_2.BIN"
CUT = "propcut/25_mm_cut_hover_1.BIN"


def _two_flights_with_a_baseline(server: Server, token: str) -> tuple[int, int]:
    with server.client(token) as client:
        healthy = upload(client, realdata_path(HEALTHY), "good.BIN").json()["id"]
        cut = upload(client, realdata_path(CUT), "cut.BIN").json()["id"]
        run_jobs(server)
        airframe = client.get(f"/api/v1/logs/{healthy}").json()["airframe_id"]
        made = client.post(f"/api/v1/airframes/{airframe}/baselines", json={"log_ids": [healthy], "note": ""})
        assert made.status_code == 201, made.text
        run_jobs(server)
    return healthy, cut


def _count(server: Server, model: type, **where: int) -> int:
    with server.factory() as session:
        query = select(func.count()).select_from(model)
        for column, value in where.items():
            query = query.where(getattr(model, column) == value)
        return int(session.scalar(query) or 0)


def test_delete_removes_the_log_its_file_and_pictures_and_keeps_baseline_flights(server: Server) -> None:
    token = server.token("maintainer")
    healthy, cut = _two_flights_with_a_baseline(server, token)
    images = server.settings.images_dir / str(cut)
    features = server.settings.features_dir / f"{cut}.npz"
    assert any(images.iterdir()) and features.is_file()
    with server.client(token) as client:
        sha = client.get(f"/api/v1/logs/{cut}").json()
        blobs_before = sorted(p.name for p in server.settings.blobs_dir.iterdir())
        assert len(blobs_before) == 2
        kept = problem(client.delete(f"/api/v1/logs/{healthy}"), 409)
        assert "baseline" in kept
        assert client.get(f"/api/v1/logs/{healthy}").status_code == 200
        with server.client(server.token("viewer")) as viewer:
            assert problem(viewer.delete(f"/api/v1/logs/{cut}"), 403)

        assert client.delete(f"/api/v1/logs/{cut}").status_code == 204
        problem(client.get(f"/api/v1/logs/{cut}"), 404)
        problem(client.delete(f"/api/v1/logs/{cut}"), 404)
    assert sha["status"] == "done"
    assert len(list(server.settings.blobs_dir.iterdir())) == 1 and not images.exists()
    assert not features.exists() and (server.settings.features_dir / f"{healthy}.npz").is_file()
    assert _count(server, FlightLog) == 1
    assert _count(server, Job, log_id=cut) == 0 and _count(server, Analysis, log_id=cut) == 0
    assert _count(server, Analysis, log_id=healthy) >= 1
    with server.factory() as session:
        actions = session.scalars(select(AuditEvent.action).order_by(AuditEvent.id)).all()
    assert actions[-1] == "delete"


def test_the_flight_page_deletes_with_its_form(server: Server, browsers: Browsers) -> None:
    token = server.token("maintainer")
    healthy, cut = _two_flights_with_a_baseline(server, token)
    client = logged_in(server, browsers, "maintainer")
    form = one(soup(client.get(f"/flights/{cut}")), "#delete-log")
    assert form["action"] == f"/flights/{cut}/delete"
    refused = client.post(f"/flights/{cut}/delete", data={})
    assert refused.status_code == 403  # no CSRF token
    gone = client.post(f"/flights/{cut}/delete", data={"csrf_token": page_csrf(client, f"/flights/{cut}")})
    assert gone.status_code == 303 and gone.headers["location"].startswith("/airframes/")
    assert "cut.BIN deleted" in client.get(gone.headers["location"]).text
    stays = client.post(f"/flights/{healthy}/delete",
                        data={"csrf_token": page_csrf(client, f"/flights/{healthy}")})
    assert stays.headers["location"] == f"/flights/{healthy}"
    assert "was made from this log" in client.get(stays.headers["location"]).text
    viewer = logged_in(server, browsers, "viewer")
    assert soup(viewer.get(f"/flights/{healthy}")).select_one("#delete-log") is None
