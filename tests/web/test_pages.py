"""The fleet, airframe, flight and upload pages over real HTTP, on data made through the real ingest path
and the real worker: structure, not whole HTML strings."""

from __future__ import annotations

import hashlib
import json
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import pytest
from bs4 import BeautifulSoup
from sqlalchemy import func, select

from app.db.engine import session_scope
from app.db.models import Airframe, ApiToken, Baseline, FlightLog, Job, User
from app.services import audit, baselines
from app.store import features_key
from tests.conftest import realdata_path
from tests.web.conftest import PASSWORD, Server
from tests.web.pages_support import (
    PNG_MAGIC,
    Browsers,
    csrf_of,
    foreign_scripts,
    logged_in,
    one,
    page_csrf,
    run_jobs,
    soup,
    text,
    upload_form,
)

GOOD, CUT = "propcut/good_prop_hover_2.BIN", "propcut/25_mm_cut_hover_1.BIN"
NOTE = '<script>alert("note")</script> new props & balanced'
HOSTILE = '<img src=x onerror="alert(1)">"\'<b>'
NOT_A_LOG = b"flight notes: props changed on Tuesday\n"


def verdicts(page: BeautifulSoup, selector: str) -> list[str]:
    return [str(b["data-verdict"]) for b in page.select(f"{selector} .badge")]


@pytest.mark.realdata
def test_a_baseline_set_on_the_page_flags_a_cut_prop(any_server: Server,
                                                                  browsers: Browsers) -> None:
    good, cut = realdata_path(GOOD), realdata_path(CUT)
    crew = logged_in(any_server, browsers, "maintainer", "mo")
    sent = upload_form(crew, (good.name, good), (cut.name, cut))
    assert sent.status_code == 303 and sent.headers["location"] == "/uploads?ids=1,2"
    uploaded = soup(crew.get("/uploads?ids=1,2"))
    assert [r["data-log-id"] for r in uploaded.select("table.flights tbody tr")] == ["1", "2"]
    assert {s["data-status"] for s in uploaded.select(".status")} == {"queued"}
    assert one(uploaded, "meta[name=reload-after-s]")
    assert run_jobs(any_server) == 2

    fleet = soup(crew.get("/"))
    row = one(fleet, "#fleet tbody tr")  # one board id in both logs: one airframe
    airframe = f"/airframes/{row['data-airframe-id']}"
    assert one(row, "th a")["href"] == airframe
    assert verdicts(row, ".verdict") == ["unknown"] and text(row, ".count") == "2"
    assert text(row, ".baseline") == "no"
    assert [m["data-verdict"] for m in row.select(".trend .mini")] == ["unknown", "unknown"]

    before = soup(crew.get(airframe))
    assert one(before, "#no-baseline")
    assert "No scored flights" in text(before, "#chart")
    form = one(before, "#baseline-form")
    choices = {text(c.parent, ".file"): c["value"] for c in form.select("input[name=log_ids]")}
    assert set(choices) == {good.name, cut.name}
    answer = crew.post(str(form["action"]), data={"log_ids": [choices[good.name]], "note": NOTE,
                                                  "csrf_token": csrf_of(form)})
    assert answer.status_code == 303 and answer.headers["location"] == airframe
    flashed = soup(crew.get(airframe))
    assert "baseline 1 set from 1 flight(s)" in text(flashed, ".flash-ok")
    assert {s["data-status"] for s in flashed.select("table.history .status")} == {"queued"}
    assert run_jobs(any_server) == 2

    after = soup(crew.get(airframe))
    assert not after.select("#no-baseline") and not foreign_scripts(after)
    baseline = one(after, "table.baselines tr.active")
    assert text(baseline, ".active-mark") == "active" and text(baseline, ".note") == NOTE
    assert [a.get_text() for a in baseline.select(".sources a")] == [good.name]
    assert "mo" in baseline.get_text()
    rows = {text(r, ".file"): r for r in after.select("table.history tbody tr")}
    # a baseline of one flight is thin: it raises a suspicion, never a fault
    assert verdicts(rows[cut.name], "td") == ["suspect"] and verdicts(rows[good.name], "td") == ["healthy"]
    for r in rows.values():
        cells = r.select("td.axis")
        assert [c["data-axis"] for c in cells] == ["x", "y", "z"]
        assert all(c.select_one(".sim") and c.select_one(".vs") for c in cells)
    chart = json.loads(str(one(after, "#history-chart")["data-chart"]))
    assert [f["file"] for f in chart["flights"]] == [good.name, cut.name]  # oldest first
    assert all(f[a] is not None and f[f"{a}_threshold"] is not None for f in chart["flights"] for a in "xyz")
    assert [b["label"] for b in chart["baselines"]] == ["baseline 1 (active)"]

    cut_id = str(rows[cut.name]["data-log-id"])
    flight = soup(crew.get(f"/flights/{cut_id}"))
    assert not flight.select("meta[name=reload-after-s]")
    assert verdicts(flight, "#verdict h2") == ["suspect"] and text(flight, "#verdict .reason")
    figures = flight.select(".snowflakes figure")
    assert [f["data-axis"] for f in figures] == ["x", "y", "z"]
    for figure in figures:
        src = str(one(figure, "img")["src"])
        assert src.startswith(f"/api/v1/logs/{cut_id}/snowflakes/{figure['data-axis']}.png")
        png = crew.get(src)
        assert png.status_code == 200 and png.content.startswith(PNG_MAGIC)
        assert "threshold" in text(figure, "figcaption") and figure.select(".badge")
    assert flight.select("table.windows tbody tr") and not flight.select("table.windows th:nth-child(4)")
    assert text(flight, "#windows-why").startswith("Steady by the same rules: altitude-holding mode;")
    meta = {dt.get_text(strip=True): dd for dt, dd in zip(flight.select("#metadata dt"),
                                                          flight.select("#metadata dd"), strict=True)}
    assert meta["File"].get_text() == cut.name and meta["Uploaded by"].get_text() == "mo"
    assert meta["SHA-256"].get_text() == hashlib.sha256(cut.read_bytes()).hexdigest()
    assert meta["Format"].get_text() == "dataflash-bin" and meta["Engine"].get_text(strip=True) != "—"
    assert meta["Flight start"].select_one("time") and "min" in meta["Duration"].get_text()
    assert str(one(flight, "#metadata a.download")["href"]) == f"/api/v1/logs/{cut_id}/file"
    assert crew.get(f"/api/v1/logs/{cut_id}/file").content == cut.read_bytes()

    fleet = soup(crew.get("/"))
    row = one(fleet, "#fleet tbody tr")
    assert verdicts(row, ".verdict") == ["suspect"] and text(row, ".baseline") == "yes"
    assert sorted(str(m["data-verdict"]) for m in row.select(".trend .mini")) == ["healthy", "suspect"]


def test_the_upload_form_works_without_javascript(server: Server, browsers: Browsers,
                                                 sim_log: Callable[..., Path]) -> None:
    crew = logged_in(server, browsers, "maintainer")
    answer = crew.get("/upload")
    assert "script-src" not in answer.headers["content-security-policy"]  # default-src 'self' covers it
    assert "frame-ancestors 'none'" in answer.headers["content-security-policy"]
    page = soup(answer)
    form = one(page, "#upload-form")
    assert form["method"] == "post" and form["action"] == "/upload"
    assert form["enctype"] == "multipart/form-data" and one(form, "input[type=file]").has_attr("multiple")
    assert one(page, "script[src^=\"/static/upload.js?v=\"]")

    log = sim_log()
    sent = upload_form(crew, ("hover.bin", log), airframe="Hexa 7")
    assert sent.status_code == 303 and sent.headers["location"] == "/flights/1"
    flight = soup(crew.get("/flights/1"))
    assert one(flight, ".summary .status")["data-status"] == "queued" and one(flight, "#pending")
    assert one(flight, "meta[name=reload-after-s]")["content"] == "5"
    assert one(flight, "noscript meta[http-equiv=refresh]")["content"] == "5"  # without scripts
    assert text(flight, "#metadata dd.file") == "hover.bin"

    again = upload_form(crew, ("same.bin", log), ("notes.txt", NOT_A_LOG))
    assert again.status_code == 303 and again.headers["location"] == "/flights/1"
    flashes = soup(crew.get("/flights/1"))
    assert text(flashes, ".flash-ok") == "same.bin: the same file was uploaded before, as log 1"
    assert text(flashes, ".flash-error").startswith("notes.txt: ")

    refused = upload_form(crew, ("notes.txt", NOT_A_LOG))
    assert refused.status_code == 303 and refused.headers["location"] == "/upload"
    assert text(soup(crew.get("/upload")), ".flash-error").startswith("notes.txt: ")
    empty = crew.post("/upload", data={"csrf_token": page_csrf(crew, "/upload")})
    assert empty.status_code == 303
    assert text(soup(crew.get("/upload")), ".flash-error") == "choose one or more log files"
    bad_name = upload_form(crew, ("hover.bin", log), airframe="<b>x</b>")
    assert bad_name.status_code == 303 and bad_name.headers["location"] == "/upload"
    assert "airframe name" in text(soup(crew.get("/upload")), ".flash-error")
    no_token = crew.post("/upload", files=[("files", ("x.bin", log.read_bytes()))])
    assert no_token.status_code == 403


def test_uploads_from_several_browsers_at_once_all_arrive(server: Server, browsers: Browsers,
                                                         sim_log: Callable[..., Path]) -> None:
    # SQLite refuses a transaction that read and then writes after another one wrote in between
    crews = [logged_in(server, browsers, "maintainer", f"crew{i}") for i in range(4)]
    data = sim_log().read_bytes()

    def send(i: int) -> str:
        return upload_form(crews[i], (f"flight{i}.bin", data + bytes([i]))).headers["location"]

    with ThreadPoolExecutor(len(crews)) as pool:
        targets = sorted(pool.map(send, range(len(crews))))
    assert targets == [f"/flights/{i}" for i in range(1, len(crews) + 1)]


def test_one_token_serves_scripts_uploading_in_parallel(server: Server, sim_log: Callable[..., Path]) -> None:
    token = server.token("maintainer")  # each request stamps the token's last use while others write
    data = sim_log().read_bytes()

    def send(i: int) -> tuple[int, int]:
        with server.client(token) as script:
            sent = script.post("/upload", files=[("files", (f"flight{i}.bin", data + bytes([i])))])
            return sent.status_code, script.get("/", headers={"Accept": "text/html"}).status_code

    with ThreadPoolExecutor(4) as pool:
        assert set(pool.map(send, range(12))) == {(303, 200)}


def test_a_failed_analysis_shows_its_error(server: Server, browsers: Browsers) -> None:
    crew = logged_in(server, browsers, "maintainer")
    only_formats = (b"\xa3\x95\x80" + bytes(86)) * 2 + b"\x01" * 64  # looks like DataFlash, holds no data
    assert upload_form(crew, ("broken.bin", only_formats)).headers["location"] == "/flights/1"
    run_jobs(server)
    flight = soup(crew.get("/flights/1"))
    assert one(flight, ".summary .status")["data-status"] == "failed"
    assert "no DataFlash data messages" in text(flight, "#failure pre")
    assert not flight.select("meta[name=reload-after-s]") and not flight.select("#verdict")


def test_names_from_the_database_render_as_text(server: Server, browsers: Browsers) -> None:
    # the services refuse markup in airframe names and strip it from file names; the pages must not rely
    # on that, so these rows are written past the services
    with server.factory() as session:
        airframe = Airframe(name=HOSTILE)
        session.add(airframe)
        session.flush()
        session.add(FlightLog(sha256="0" * 64, original_name=HOSTILE + ".bin", size_bytes=1,
                              format="dataflash-bin", uploader=HOSTILE, airframe_id=airframe.id))
        session.add(FlightLog(sha256="1" * 64, original_name="<script>alert(2)</script>.bin", size_bytes=1,
                              format="dataflash-bin", airframe_id=None))
        session.commit()
        airframe_id = airframe.id
    crew = logged_in(server, browsers, "maintainer")
    for path in ("/", f"/airframes/{airframe_id}", "/flights/1", "/flights/2", "/uploads?ids=1,2"):
        answer = crew.get(path)
        assert answer.status_code == 200, path
        page = soup(answer)
        assert not foreign_scripts(page) and not page.select("b") and not page.select("img"), path
        assert not [t for t in page.find_all(True) if t.has_attr("onerror")], path
        assert HOSTILE in page.get_text() or "<script>alert(2)</script>.bin" in page.get_text(), path
    assert text(soup(crew.get(f"/airframes/{airframe_id}")), "h1.airframe-name") == " ".join(HOSTILE.split())
    assert text(soup(crew.get("/")), "#unassigned td.file") == "<script>alert(2)</script>.bin"


def test_a_hostile_file_name_arrives_sanitized_and_escaped(server: Server, browsers: Browsers,
                                                          sim_log: Callable[..., Path]) -> None:
    crew = logged_in(server, browsers, "maintainer")
    assert upload_form(crew, ('"><img src=x onerror=alert(1)>.bin', sim_log())).status_code == 303
    page = soup(crew.get("/flights/1"))
    assert not page.select("img") and not foreign_scripts(page)
    assert "<" not in text(page, "#metadata dd.file")


def test_a_maintainer_renames_and_merges_airframes(any_server: Server, browsers: Browsers) -> None:
    with any_server.factory() as session:
        session.add_all([Airframe(name="Quad A"), Airframe(name="Quad B")])
        session.commit()
    crew = logged_in(any_server, browsers, "maintainer")
    page = soup(crew.get("/airframes/1"))
    rename = one(page, "#rename-form")
    assert crew.post(str(rename["action"]), data={"name": "Quad Alpha", "csrf_token": csrf_of(rename)}
                     ).headers["location"] == "/airframes/1"
    page = soup(crew.get("/airframes/1"))
    assert text(page, ".flash-ok") == "renamed to Quad Alpha" and text(page, "h1") == "Quad Alpha"
    crew.post(str(rename["action"]), data={"name": "Quad B", "csrf_token": csrf_of(rename)})
    assert "already called" in text(soup(crew.get("/airframes/1")), ".flash-error")

    merge = one(page, "#merge-form")
    assert [o.get_text() for o in merge.select("option")] == ["Quad B"]
    crew.post(str(merge["action"]), data={"other": "2", "csrf_token": csrf_of(merge)})
    assert text(soup(crew.get("/airframes/1")), ".flash-ok") == "Quad B merged into this airframe"
    assert crew.get("/airframes/2").status_code == 404
    assert not soup(crew.get("/airframes/1")).select("#merge-form")  # nothing left to merge


def test_a_viewer_sees_no_forms_on_an_airframe(server: Server, browsers: Browsers) -> None:
    with server.factory() as session:
        session.add(Airframe(name="Quad A"))
        session.commit()
    viewer = logged_in(server, browsers, "viewer")
    page = soup(viewer.get("/airframes/1"))
    assert one(page, "#no-baseline")
    assert [f["action"] for f in page.select("main form")] == []


@contextmanager
def busy_worker(server: Server) -> Iterator[None]:
    """Another connection committing all the time, as workers storing results do."""
    stop = threading.Event()

    def commit() -> None:
        while not stop.is_set():
            with session_scope(server.factory) as session:
                audit.record(session=session, actor="worker", action="analyze", target="log 0")

    thread = threading.Thread(target=commit)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def test_the_forms_of_maintainers_and_admins_work_while_a_worker_commits(server: Server,
                                                                        browsers: Browsers) -> None:
    # each form's request reads (who is logged in, is the name free?), then writes: on SQLite that fails
    # at once when another connection committed in between, unless the request took the write lock first
    with server.factory() as session:
        session.add_all([Airframe(name=f"Quad {i}") for i in range(6)])
        session.commit()
    crew, admin = logged_in(server, browsers, "maintainer"), logged_in(server, browsers, "admin")
    csrf, admin_csrf = page_csrf(crew), page_csrf(admin)
    answers = []
    with busy_worker(server):
        for i in range(8):
            answers.append(crew.post("/airframes/1/rename", data={"name": f"Quad A{i}", "csrf_token": csrf}))
            answers.append(admin.post("/admin/users", data={"name": f"crew{i}", "role": "viewer",
                                                            "password": PASSWORD, "csrf_token": admin_csrf}))
            answers.append(admin.post("/admin/tokens", data={"name": f"ci{i}", "role": "viewer",
                                                             "csrf_token": admin_csrf}))
            answers.append(admin.post(f"/admin/tokens/{i + 1}/revoke", data={"csrf_token": admin_csrf}))
        for other in range(2, 7):
            answers.append(crew.post("/airframes/1/merge", data={"other": str(other), "csrf_token": csrf}))
    assert [a.status_code for a in answers] == [303, 303, 200, 303] * 8 + [303] * 5
    with server.factory() as session:
        assert [a.name for a in session.scalars(select(Airframe))] == ["Quad A7"]
        assert len(session.scalars(select(ApiToken).where(ApiToken.revoked_at.is_not(None))).all()) == 8
        assert session.scalar(select(func.count()).select_from(User)) == 10


def test_a_flight_page_tells_what_the_verdict_rests_on(server: Server, browsers: Browsers,
                                                      sim_log: Callable[..., Path]) -> None:
    # simulated logs of one airframe: a healthy flight made the baseline (one flight: a thin one), a flight
    # with an imbalanced rotor, one flown over two stretches, and one too short to judge
    crew = logged_in(server, browsers, "maintainer")
    logs = {"healthy.bin": sim_log(), "imbalanced.bin": sim_log(seed=3, imbalance_gmm=80.0, rotor=3),
            "two_hovers.bin": sim_log(seed=5, translate=True), "short.bin": sim_log(seed=4, duration_s=49.0)}
    assert upload_form(crew, *logs.items()).status_code == 303
    assert run_jobs(server) == 4

    unscored = soup(crew.get("/flights/1"))
    assert "no baseline yet" in text(unscored, "#why-unknown .reason")
    # before a baseline, the steady flight a maintainer judges a baseline flight by
    assert text(unscored, "#evidence").startswith("Usable steady flight: ")
    assert not unscored.select("#second-opinion")
    assert not unscored.select("#suspect-rotor") and not unscored.select("#thin-baseline")

    airframe = str(one(unscored, ".summary a.airframe-link")["href"])
    form = one(soup(crew.get(airframe)), "#baseline-form")
    choices = {text(c.parent, ".file"): c["value"] for c in form.select("input[name=log_ids]")}
    answer = crew.post(str(form["action"]), data={"log_ids": [choices["healthy.bin"]],
                                                  "csrf_token": csrf_of(form)})
    assert answer.status_code == 303
    assert run_jobs(server) == 4
    page = soup(crew.get(airframe))
    rows = {text(r, ".file"): str(r["data-log-id"]) for r in page.select("table.history tbody tr")}
    advice = ("The baseline is 1 flight: it can raise a suspicion but not confirm a fault; "
              "add two more healthy flights of this airframe to it.")
    assert text(page, "#baselines #thin-baseline") == "Thin baseline. " + advice

    flight = soup(crew.get(f"/flights/{rows['imbalanced.bin']}"))
    assert verdicts(flight, "#verdict h2") == ["suspect"]  # a thin baseline cannot confirm a fault
    evidence = text(flight, "#verdict #evidence")
    assert evidence.startswith("Based on ") and "s of steady flight in 1 stretch;" in evidence
    assert "a verdict needs at least 16 s" in evidence
    assert text(flight, "#verdict #thin-baseline") == "Thin baseline. " + advice
    # the verdict as an action, with how sure it is and why not surer; the engine's words folded away
    assert text(flight, "#advice .headline") == "Possible propeller damage."
    assert text(flight, "#advice #action").startswith("Inspect the propellers before the next flight. If")
    said = [c["data-caveat"] for c in flight.select("#advice .caveats li")]
    assert said[0] == "thin-baseline" and "slow-log" not in said  # a 400 Hz log
    assert one(flight, "#advice")["data-sureness"] == {1: "moderate"}.get(len(said), "low")
    assert "weighted severity" in text(flight, "details#engine-reason .reason")
    signals = flight.select("#second-opinion ul.signals li")
    assert [s["data-signal"] for s in signals] == ["motor_outputs", "rotor_line", "vibe", "accel_level"]
    for signal in signals:
        said = one(signal, ".opinion")
        words = {"damage": "agrees", "healthy": "disagrees"}  # with a suspect verdict
        assert said.get_text(strip=True) == words[str(signal["data-says"])] == said["data-opinion"]
        assert text(signal, ".signal-name") and text(signal, ".signal-text")
    assert text(signals[1], ".signal-text").startswith("The vibration at ")  # the simulated line
    assert text(signals[2], ".signal-text").startswith("VIBE ")
    # the simulator drives its motors evenly: none stands out, and the page says why none is named
    rotor = text(flight, "#verdict #suspect-rotor")
    assert rotor.startswith("Which motor to inspect: No motor stands out")
    assert not flight.select("[data-rotor]")

    two = soup(crew.get(f"/flights/{rows['two_hovers.bin']}"))
    assert verdicts(two, "#verdict h2") == ["healthy"] and not two.select("#suspect-rotor")
    assert text(two, "#advice .headline") == "No sign of propeller damage."
    assert text(two, "#advice #action") == "No action needed."
    assert "s of steady flight in 2 stretches;" in text(two, "#evidence")
    assert {s.get_text(strip=True) for s in two.select("#second-opinion .opinion")} == {"agrees"}

    short = soup(crew.get(f"/flights/{rows['short.bin']}"))
    assert verdicts(short, "#verdict h2") == ["unknown"]
    why = text(short, "#verdict #why-unknown")
    assert why.startswith("No verdict for this flight. Only 12 s of steady flight")
    assert "fly a 20 s hover in POSHOLD or LOITER" in why
    assert text(short, "#evidence").startswith("Usable steady flight: 12 s in 1 stretch;")
    assert not short.select("#second-opinion") and not short.select("#suspect-rotor")
    assert not short.select("#thin-baseline")  # nothing was judged against it
    assert not short.select("#advice")  # no verdict: its reason says what to fly


def test_a_baseline_of_an_older_engine_fails_the_flight_once_and_says_what_to_do(
        server: Server, browsers: Browsers, sim_log: Callable[..., Path]) -> None:
    crew = logged_in(server, browsers, "maintainer")
    assert upload_form(crew, ("healthy.bin", sim_log()), ("later.bin", sim_log(seed=2))).status_code == 303
    assert run_jobs(server) == 2
    with server.factory() as session:
        airframe_id = session.get_one(FlightLog, 1).airframe_id
        assert airframe_id is not None
        baselines.set_baseline(session=session, settings=server.settings, airframe_id=airframe_id,
                               log_ids=[1], note="", actor="tests")
        stored = session.scalars(select(Baseline)).one()
        stored.reference = {**stored.reference, "engine": "0.2"}  # as an engine 0.2 release stored it
        stored.engine_version = "0.2"
        session.commit()
    assert run_jobs(server) == 2  # each job once: retrying cannot help
    with server.factory() as session:
        jobs = session.scalars(select(Job).where(Job.log_id == 2).order_by(Job.id)).all()
        assert (jobs[-1].status, jobs[-1].attempts) == ("failed", 1)

    flight = soup(crew.get("/flights/2"))
    assert one(flight, ".summary .status")["data-status"] == "failed" and not flight.select("#verdict")
    error = text(flight, "#failure pre")
    assert "the baseline was built by engine 0.2, this is engine 0.5" in error
    assert "set it again on the airframe's page" in error
    assert one(flight, ".summary a.airframe-link")["href"] == f"/airframes/{airframe_id}"
    api = crew.get("/api/v1/logs/2", headers={"Accept": "application/json"}).json()
    assert api["status"] == "failed" and api["error"] == error and api["analysis"] is None
    page = soup(crew.get(f"/airframes/{airframe_id}"))
    assert "built by engine 0.2" in text(page, "#stale-baseline") and not page.select("#thin-baseline")


def test_a_baseline_built_from_the_logs_is_shown_being_built_then_active(
        any_server: Server, browsers: Browsers, sim_log: Callable[..., Path]) -> None:
    crew = logged_in(any_server, browsers, "maintainer")
    assert upload_form(crew, ("healthy.bin", sim_log())).status_code == 303
    assert run_jobs(any_server) == 1
    with any_server.factory() as session:
        log = session.scalars(select(FlightLog)).one()
    (any_server.settings.data_dir / features_key(log.id)).unlink()  # its log must be read again
    airframe = f"/airframes/{log.airframe_id}"
    form = one(soup(crew.get(airframe)), "#baseline-form")
    answer = crew.post(str(form["action"]), data={"log_ids": [str(log.id)], "csrf_token": csrf_of(form)})
    assert answer.status_code == 303
    page = soup(crew.get(airframe))
    assert "is being built from the logs of 1 flight(s)" in text(page, ".flash-ok")
    assert "is being built" in text(page, "#building-baseline") and one(page, "meta[name=reload-after-s]")
    assert text(one(page, "table.baselines tr[data-state=building]"), ".pending") == "being built"
    assert run_jobs(any_server) == 2  # the build, then the flight scored against it
    after = soup(crew.get(airframe))
    assert not after.select("#building-baseline") and not after.select("meta[name=reload-after-s]")
    assert text(one(after, "table.baselines tr[data-state=ready]"), ".active-mark") == "active"
