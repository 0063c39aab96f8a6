"""Input at the edges, on SQLite and PostgreSQL: ids no column can hold, NUL and other control characters,
a baseline of too many flights, and an upload of too many files. Each is refused with a reason before it
reaches the database; none is a 500."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.web.api_support import nothing_stored, problem, run_jobs, upload
from tests.web.conftest import Server
from tests.web.pages_support import Browsers, logged_in, one, page_csrf, soup, text, upload_form

# past PostgreSQL's integer (2^31 - 1) and SQLite's (2^63 - 1), and the smallest that is never an id
HUGE_IDS = [2**31, 2**63, 10**30, 0]
SHORT = {"duration_s": 49.0, "imu_rate_hz": 25}


def _api_calls(n: int) -> list[tuple[str, str, dict[str, Any] | None]]:
    return [("GET", f"/api/v1/logs/{n}", None), ("GET", f"/api/v1/logs/{n}/file", None),
            ("GET", f"/api/v1/logs/{n}/snowflakes/x.png", None), ("DELETE", f"/api/v1/logs/{n}", None),
            ("GET", f"/api/v1/airframes/{n}", None), ("GET", f"/api/v1/airframes/{n}/history", None),
            ("POST", f"/api/v1/airframes/{n}/baselines", {"log_ids": [1]}),
            ("PATCH", f"/api/v1/airframes/{n}", {"name": "Quad 9"}),
            ("POST", f"/api/v1/airframes/{n}/merge", {"from_id": 1}),
            ("DELETE", f"/api/v1/tokens/{n}", None)]


@pytest.mark.parametrize("n", HUGE_IDS)
def test_an_id_no_row_can_have_is_404_on_every_api_route(any_server: Server, n: int) -> None:
    with any_server.client(any_server.token("admin")) as client:
        for method, path, body in _api_calls(n):
            detail = problem(client.request(method, path, json=body), 404)
            noun = "token" if "/tokens/" in path else "log" if "/logs/" in path else "airframe"
            assert detail == f"no {noun} {n}", (method, path)


@pytest.mark.parametrize("n", [2**31, 2**63])
def test_an_id_no_row_can_have_is_the_404_page_on_every_page(any_server: Server, browsers: Browsers,
                                                             n: int) -> None:
    admin = logged_in(any_server, browsers, "admin")
    csrf = page_csrf(admin)
    for path in (f"/flights/{n}", f"/airframes/{n}"):
        answer = admin.get(path)
        assert answer.status_code == 404, path
        assert one(soup(answer), ".error")["data-status"] == "404" and str(n) in text(soup(answer), ".detail")
    for path, form in ((f"/airframes/{n}/baseline", {"log_ids": ["1"]}), (f"/airframes/{n}/rename",
                       {"name": "Quad 9"}), (f"/airframes/{n}/merge", {"other": "1"}),
                       (f"/flights/{n}/delete", {}), (f"/admin/tokens/{n}/revoke", {})):
        answer = admin.post(path, data={**form, "csrf_token": csrf})
        assert answer.status_code == 404, path
        assert one(soup(answer), ".error")["data-status"] == "404"
    listed = admin.get(f"/uploads?ids=1,{n},99999999999")
    assert listed.status_code == 200 and not soup(listed).select("table.flights tbody tr")


def test_ids_inside_bodies_and_forms_are_checked(any_server: Server, browsers: Browsers,
                                                 sim_log: Callable[..., Path]) -> None:
    with any_server.client(any_server.token("maintainer")) as client:
        log = upload(client, sim_log(**SHORT), airframe="Quad 1").json()
        url = f"/api/v1/airframes/{log['airframe_id']}"
        for n in (2**31, 2**63):
            assert "log_ids" in problem(client.post(f"{url}/baselines", json={"log_ids": [n]}), 422)
            assert "from_id" in problem(client.post(f"{url}/merge", json={"from_id": n}), 422)
    crew = logged_in(any_server, browsers, "maintainer")
    csrf = page_csrf(crew)
    page = f"/airframes/{log['airframe_id']}"
    for n in (2**31, 2**63):
        for path, form in ((f"{page}/baseline", {"log_ids": [str(n)]}), (f"{page}/merge", {"other": str(n)})):
            answer = crew.post(path, data={**form, "csrf_token": csrf})
            assert answer.status_code == 422, path
            assert one(soup(answer), ".error")["data-status"] == "422"


NUL = "quad\x00one"


def _nul_refused(answer: httpx.Response, status: int = 400) -> None:
    assert "control characters" in problem(answer, status)


def test_nul_in_api_input_is_refused_before_the_database(any_server: Server,
                                                         sim_log: Callable[..., Path]) -> None:
    with any_server.client(any_server.token("admin")) as admin:
        _nul_refused(admin.post("/api/v1/users", json={"name": NUL, "role": "viewer"}))
        _nul_refused(admin.post("/api/v1/tokens", json={"name": NUL, "role": "viewer"}))
        assert "airframe name" in problem(upload(admin, sim_log(), airframe=NUL), 400)  # as before
        nothing_stored(any_server)
        log = upload(admin, sim_log(), airframe="Quad 1").json()
        run_jobs(any_server)
        url = f"/api/v1/airframes/{log['airframe_id']}"
        _nul_refused(admin.patch(url, json={"name": NUL}))
        _nul_refused(admin.post(f"{url}/baselines", json={"log_ids": [log["id"]], "note": "new\x00props"}))
        assert admin.get(f"{url}/history").json()["baselines"] == []
        # what a note may hold: several lines
        made = admin.post(f"{url}/baselines", json={"log_ids": [log["id"]], "note": "new props\n\tbalanced"})
        assert made.status_code == 201, made.text


def test_nul_in_a_form_is_refused_before_the_database(any_server: Server, browsers: Browsers,
                                                      sim_log: Callable[..., Path]) -> None:
    visitor = browsers()
    login = one(soup(visitor.get("/login")), "#login-form")
    answer = visitor.post("/login", data={"name": NUL, "password": "whatever it is",
                                          "csrf_token": str(one(login, "input[name=csrf_token]")["value"])})
    assert answer.status_code == 400 and "control characters" in text(soup(answer), ".error .detail")

    admin = logged_in(any_server, browsers, "admin")
    csrf = page_csrf(admin)
    sent = upload_form(admin, ("hover.bin", sim_log()), airframe=NUL)  # refused by the name's own check
    assert sent.status_code == 303 and sent.headers["location"] == "/upload"
    assert "airframe name" in text(soup(admin.get("/upload")), ".flash-error")
    nothing_stored(any_server)
    assert upload_form(admin, ("hover.bin", sim_log()), airframe="Quad 1").status_code == 303
    run_jobs(any_server)
    for path, form in (("/admin/users", {"name": NUL, "role": "viewer", "password": "long enough pw"}),
                       ("/admin/tokens", {"name": NUL, "role": "viewer"}),
                       ("/airframes/1/rename", {"name": NUL}),
                       ("/airframes/1/baseline", {"log_ids": ["1"], "note": "new\x00props"})):
        answer = admin.post(path, data={**form, "csrf_token": csrf})
        assert answer.status_code == 400, (path, answer.text)
        assert "control characters" in text(soup(answer), ".error .detail"), path


def test_a_baseline_of_too_many_flights_is_422(any_server: Server, browsers: Browsers,
                                               sim_log: Callable[..., Path]) -> None:
    many = list(range(1, 70_001))
    with any_server.client(any_server.token("maintainer")) as client:
        log = upload(client, sim_log(**SHORT), airframe="Quad 1").json()
        detail = problem(client.post(f"/api/v1/airframes/{log['airframe_id']}/baselines",
                                     json={"log_ids": many}), 422)
    assert "log_ids" in detail and "1000" in detail
    crew = logged_in(any_server, browsers, "maintainer")
    answer = crew.post(f"/airframes/{log['airframe_id']}/baseline",
                       data={"log_ids": [str(i) for i in many[:5000]], "csrf_token": page_csrf(crew)})
    # the form parser stops at 1000 fields (400) before the handler's own cap of 1000 ids (422)
    assert answer.status_code in (400, 422) and "1000" in text(soup(answer), ".error .detail")


def test_the_upload_page_takes_at_most_its_number_of_files(server: Server, browsers: Browsers) -> None:
    crew = logged_in(server, browsers, "maintainer")
    assert "Up to 20 files at once" in " ".join(soup(crew.get("/upload")).get_text(" ").split())
    files = [(f"f{i}.csv", f"t,ax,ay,az\n{i},0,0,9.8\n".encode()) for i in range(21)]
    sent = upload_form(crew, *files)
    assert sent.status_code == 303 and sent.headers["location"] == "/upload"
    assert "at most 20 files" in text(soup(crew.get("/upload")), ".flash-error")
    nothing_stored(server)


def test_the_api_takes_one_file_per_request(server: Server, sim_log: Callable[..., Path]) -> None:
    one_log, other = sim_log(**SHORT).read_bytes(), sim_log(airframe=2, **SHORT).read_bytes()
    with server.client(server.token("maintainer")) as client:
        answer = client.post("/api/v1/logs", files=[("file", ("a.bin", one_log)), ("file", ("b.bin", other))])
        assert "one file per request" in problem(answer, 400)
    nothing_stored(server)
