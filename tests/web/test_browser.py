"""The upload page in a real browser (Debian's Chromium driven by Playwright): two files at once, per-file
progress, the refusal of the file that is no log, then the analysed flight's page with its snowflakes.
One test: a browser is slow to start."""

from __future__ import annotations

import os
import re
import threading
from pathlib import Path

import pytest
from playwright.sync_api import expect, sync_playwright

from app.db.engine import session_scope
from app.db.models import FlightLog
from app.services import baselines, ingest
from tests.conftest import realdata_path
from tests.web.conftest import PASSWORD, Server
from tests.web.pages_support import run_jobs

CHROMIUM = Path("/usr/bin/chromium")  # Debian's package; Playwright downloads no browser here
GOOD, CUT = "propcut/good_prop_hover_2.BIN", "propcut/25_mm_cut_hover_1.BIN"
WAIT_MS = 30_000


def chromium() -> str:
    if not CHROMIUM.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{CHROMIUM} is missing under CI (apt-get install chromium)")
        pytest.skip(f"{CHROMIUM} is not installed")
    return str(CHROMIUM)


def baseline_from(server: Server, log: Path) -> None:
    """An airframe with an active baseline, made through the services the pages use."""
    with session_scope(server.factory) as session:
        kept = ingest.ingest_upload(session=session, settings=server.settings, chunks=[log.read_bytes()],
                                    filename=log.name, airframe_name=None, uploader="tests").log
        log_id = kept.id
    run_jobs(server)
    with server.factory() as session:
        stored = session.get(FlightLog, log_id)
        assert stored is not None and stored.airframe_id is not None
        airframe_id = stored.airframe_id
        baselines.set_baseline(session=session, settings=server.settings, airframe_id=airframe_id,
                               log_ids=[log_id], note="new props", actor="tests")
    run_jobs(server)


class Worker(threading.Thread):
    """``run_jobs`` in the background, keeping its exception for the test to raise."""

    def __init__(self, server: Server) -> None:
        super().__init__(daemon=True)
        self.server = server
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            run_jobs(self.server)
        except BaseException as err:  # noqa: BLE001 - handed to the test thread
            self.error = err


@pytest.mark.realdata
def test_upload_two_files_and_open_the_analysed_flight(server: Server, tmp_path: Path) -> None:
    executable = chromium()
    good, cut = realdata_path(GOOD), realdata_path(CUT)
    baseline_from(server, good)
    server.user("mo", "maintainer")
    notes = tmp_path / "notes.txt"
    notes.write_text("props changed on Tuesday\n")

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.goto(f"{server.url}/upload")
            assert page.url == f"{server.url}/login?next=/upload"
            page.fill("#login-form input[name=name]", "mo")
            page.fill("#login-form input[name=password]", PASSWORD)
            page.click("#login-form button[type=submit]")
            page.wait_for_url(f"{server.url}/upload")

            page.set_input_files("#upload-form input[type=file]", [str(cut), str(notes)])
            page.click("#upload-form button[type=submit]")
            log_row = page.locator(f"#upload-list li[data-file='{cut.name}']")
            bad_row = page.locator("#upload-list li[data-file='notes.txt']")
            expect(bad_row).to_have_attribute("data-state", "error", timeout=WAIT_MS)
            expect(bad_row.locator(".state")).to_contain_text("refused: ")
            expect(log_row).to_have_attribute("data-state", "queued", timeout=WAIT_MS)
            for row in (log_row, bad_row):
                expect(row.locator(".pct")).to_have_text("100 %")
                assert row.locator("progress").evaluate("bar => bar.value") == 100

            worker = Worker(server)
            worker.start()
            expect(log_row).to_have_attribute("data-state", "done", timeout=WAIT_MS)
            expect(log_row).to_have_attribute("data-verdict", "suspect")
            expect(log_row.locator(".state")).to_contain_text(
                "analysed: suspect, inspect the propellers before the next flight")
            worker.join(WAIT_MS / 1000)
            if worker.error is not None:
                raise worker.error

            log_row.locator("a.result").click()
            page.wait_for_url(re.compile(r"/flights/\d+$"))
            page.wait_for_load_state("load")
            expect(page.locator("#verdict .badge").first).to_have_attribute("data-verdict", "suspect")
            widths = page.eval_on_selector_all(".snowflakes img", "imgs => imgs.map(i => i.naturalWidth)")
            assert len(widths) == 3 and all(w > 0 for w in widths), widths
            shot = tmp_path / "flight.png"
            page.screenshot(path=str(shot), full_page=True)
            assert shot.stat().st_size > 10_000
        finally:
            browser.close()
