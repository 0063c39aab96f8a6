"""Pages showing work in progress reload themselves in a real browser (Debian's Chromium), but not
while a form on them is being filled in: an airframe whose baseline a worker is building."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from app.db.models import FlightLog
from app.services import baselines
from app.store import features_key
from tests.web.conftest import Server
from tests.web.pages_support import run_jobs
from tests.web.test_layout import _browser, _ingest, _log_in

BUSY_WAIT_MS = 7_000  # more than the 5 s between reloads


def test_a_page_reloads_itself_unless_a_form_on_it_is_being_filled(server: Server,
                                                                   sim_log: Callable[..., Path]) -> None:
    log_id = _ingest(server, sim_log().read_bytes(), "healthy.bin")
    run_jobs(server)
    with server.factory() as session:
        airframe_id = session.get_one(FlightLog, log_id).airframe_id
        assert airframe_id is not None
        (server.settings.data_dir / features_key(log_id)).unlink()  # a worker must read the log
        building = baselines.set_baseline(session=session, settings=server.settings, airframe_id=airframe_id,
                                          log_ids=[log_id], note="", actor="tests")
    assert building.state == "building"
    server.user("mo", "maintainer")
    with _browser() as browser:
        page = browser.new_page(viewport={"width": 390, "height": 844})
        _log_in(page, server, "mo")
        page.goto(f"{server.url}/airframes/{airframe_id}")
        assert page.locator("#building-baseline").is_visible()
        page.evaluate("() => { window.loadedBefore = true; }")
        page.wait_for_function("() => window.loadedBefore === undefined", timeout=BUSY_WAIT_MS)  # reloaded

        page.fill("#maintenance-form input[name=note]", "new props on motor 2")
        page.evaluate("() => { window.loadedBefore = true; }")
        page.locator("body").click(position={"x": 5, "y": 5})  # the field left, its text kept
        page.wait_for_timeout(BUSY_WAIT_MS)
        assert page.evaluate("() => window.loadedBefore") is True
        assert page.input_value("#maintenance-form input[name=note]") == "new props on motor 2"
