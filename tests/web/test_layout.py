"""Every page in a real browser (Debian's Chromium) at a phone's 390 px and a desktop's 1366 px: nothing
wider than the window, no console errors, no request leaving 127.0.0.1. Screenshots of each page go to
``tests/artifacts/layout/`` (not committed) for a person to look at.

The data: an airframe with a one-flight baseline and a damaged flight scored against it (real propcut
logs), a truncated log that cannot be read, the octocopter's hand-flown flight, and logs of an older
ArduCopter, a telemetry log and a PX4 log."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from playwright.sync_api import Browser, Page, sync_playwright
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from app.db.engine import session_scope
from app.db.models import FlightLog
from app.services import ingest, webhooks
from tests.conftest import realdata_path
from tests.web.conftest import PASSWORD, Server
from tests.web.pages_support import run_jobs
from tests.web.test_browser import GOOD, baseline_from, chromium

ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts" / "layout"
WIDTHS = (390, 1366)
# a flight page's plots load after the page: judged once they are drawn or said to be missing
PLOTS_SETTLED = """() => { const s = document.getElementById('plots-status');
                           return !s || s.hidden || !s.textContent.startsWith('Loading'); }"""
CUT = "propcut/25_mm_cut_hover_1.BIN"
OCTO = "octo/octo_healthy_02.BIN"
OTHER_FORMATS = {"parser": "parser/log171.bin", "tlog": "tlog/mission1_2018-09-17_16-44-06.tlog",
                 "ulog": "ulog/13.ulg"}


def _ingest(server: Server, data: bytes, name: str) -> int:
    with session_scope(server.factory) as session:
        return ingest.ingest_upload(session=session, settings=server.settings, chunks=[data], filename=name,
                                    airframe_name=None, uploader="tests").log.id


@contextmanager
def _browser() -> Iterator[Browser]:
    """Debian's Chromium, closed afterwards."""
    executable = chromium()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable)
        try:
            yield browser
        finally:
            browser.close()


def _log_in(page: Page, server: Server, name: str) -> None:
    page.goto(f"{server.url}/login")
    page.fill("#login-form input[name=name]", name)
    page.fill("#login-form input[name=password]", PASSWORD)
    page.click("#login-form button[type=submit]")
    page.wait_for_url(f"{server.url}/")


@pytest.mark.realdata
def test_every_page_fits_a_phone_and_a_desktop_without_errors_or_outside_requests(server: Server) -> None:
    baseline_from(server, realdata_path(GOOD))
    cut = _ingest(server, realdata_path(CUT).read_bytes(), Path(CUT).name)
    truncated = _ingest(server, realdata_path(CUT).read_bytes()[:30_000], "cut_off.BIN")
    octo = _ingest(server, realdata_path(OCTO).read_bytes(), Path(OCTO).name)
    others = {name: _ingest(server, realdata_path(path).read_bytes(), Path(path).name)
              for name, path in OTHER_FORMATS.items()}
    run_jobs(server)
    with server.factory() as session:
        airframe = session.get_one(FlightLog, cut).airframe_id
    server.user("ada", "admin")
    with server.factory() as session:  # a webhook with a delivery, for its page's table
        hook = webhooks.create(session=session, name="ci", url="http://127.0.0.1:9/hook", secret="s" * 16,
                               airframe_id=airframe, actor="tests")
        cut_log = session.get_one(FlightLog, cut)
        webhooks.queue(session=session, settings=server.settings, log=cut_log, event="verdict",
                       detail={"verdict": "suspect"})
        session.commit()
        assert hook.id
    pages = {"fleet": "/", "airframe": f"/airframes/{airframe}", "flight": f"/flights/{cut}",
             "flight-truncated": f"/flights/{truncated}", "flight-octo": f"/flights/{octo}",
             "upload": "/upload", "uploads": "/uploads", "account": "/account", "users": "/admin/users",
             "tokens": "/admin/tokens", "webhooks": "/admin/webhooks", "not-found": "/flights/999999",
             **{f"flight-{name}": f"/flights/{log_id}" for name, log_id in others.items()}}
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    problems: list[str] = []
    with _browser() as browser:
        for width in WIDTHS:
            context = browser.new_context(viewport={"width": width, "height": 900})
            page = context.new_page()
            errors: list[str] = []
            outside: list[str] = []
            # a failed load is logged to the console as well: it is judged by its response below
            page.on("console", lambda m, e=errors: e.append(m.text)
                    if m.type == "error" and not m.text.startswith("Failed to load resource") else None)
            # a page's own status is its answer (the 404 page); anything it loads must be found
            page.on("response", lambda r, e=errors: e.append(f"{r.status} {r.url}")
                    if r.status >= 400 and r.request.resource_type != "document" else None)
            page.on("pageerror", lambda err, e=errors: e.append(str(err)))
            page.on("request", lambda r, o=outside: o.append(r.url)
                    if urlsplit(r.url).hostname not in ("127.0.0.1", None) else None)
            page.goto(f"{server.url}/login")
            problems += _check(page, f"login@{width}", width, errors, outside)
            _log_in(page, server, "ada")
            for name, path in pages.items():
                page.goto(f"{server.url}{path}")
                page.wait_for_load_state("load")
                page.wait_for_function(PLOTS_SETTLED)
                problems += _check(page, f"{name}@{width}", width, errors, outside)
                if name == "flight":
                    problems += _flight_plots(page, f"{name}@{width}")
                if name == "flight-ulog":
                    problems += _spectrogram(page, f"{name}@{width}")
                if name == "airframe":
                    problems += _history_chart(page, server, f"{name}@{width}")
            context.close()
    assert problems == [], "\n".join(problems)


def _flight_plots(page: Page, label: str) -> list[str]:
    """The damaged flight's plots: drawn, zoomable charts, its spectrum beside the baseline's."""
    drawn = page.eval_on_selector_all("#plots figure.plot:not([hidden]) canvas", "c => c.length")
    legend = page.inner_text("#plot-spectrum .u-legend")
    found = [] if drawn >= 5 else [f"{label}: {drawn} plots drawn"]
    if "z baseline" not in legend:
        found.append(f"{label}: the spectrum has no baseline ({legend!r})")
    if not page.is_visible("#mode-strip .mode"):
        found.append(f"{label}: no flight-mode strip")
    if page.is_visible("#plot-spectrogram"):
        found.append(f"{label}: a spectrogram of a 25 Hz stream")
    for folded in ("params", "messages"):  # filled when opened, and still within the page's width
        page.click(f"#{folded} summary")
        try:  # filled by the toggle event, which fires after the click
            page.wait_for_selector(f"#{folded} tbody tr", timeout=5000)
        except PlaywrightTimeout:
            found.append(f"{label}: the {folded} table stays empty when opened")
    first = page.inner_text("#messages tbody tr:first-child td:last-child")
    if not first.startswith("ArduCopter V4.1.3"):
        found.append(f"{label}: the first message is {first!r}, not the firmware banner")
    width = int(page.evaluate("window.innerWidth"))
    if int(page.evaluate("document.documentElement.scrollWidth")) > width:
        found.append(f"{label}: wider than {width} px with the parameters and messages open")
    return found


def _spectrogram(page: Page, label: str) -> list[str]:
    """A 222 Hz log's spectrogram: painted over the plot area (not blank), and a 25 Hz one has none."""
    if not page.is_visible("#plot-spectrogram canvas"):
        return [f"{label}: no spectrogram"]
    painted = page.evaluate("""() => {
        const c = document.querySelector('#plot-spectrogram canvas'), ctx = c.getContext('2d');
        const d = ctx.getImageData(Math.floor(c.width / 2), Math.floor(c.height / 3), 1, 1).data;
        return d[3] > 0 && !(d[0] > 240 && d[1] > 240 && d[2] > 240); }""")
    return [] if painted else [f"{label}: the spectrogram's middle is blank"]


def _history_chart(page: Page, server: Server, label: str) -> list[str]:
    """The airframe's chart: drawn, and a click on a flight's point opens that flight."""
    page.wait_for_selector("#history-chart[data-drawn=true] canvas")
    flights = json.loads(page.get_attribute("#history-chart", "data-chart") or "{}")["flights"]
    box = page.locator("#history-chart .u-over").bounding_box()
    assert box is not None
    # the newest flight is the rightmost point: its x is at the last of the evenly spaced flights
    x = box["x"] + box["width"] * (len(flights) - 0.5) / len(flights)
    page.mouse.move(x, box["y"] + box["height"] / 2)
    page.mouse.click(x, box["y"] + box["height"] / 2)
    page.wait_for_url(f"{server.url}/flights/*")
    opened = page.url.removeprefix(server.url)
    return [] if opened == flights[-1]["href"] else [f"{label}: the chart's newest point opened {opened}"]


def _check(page: Page, label: str, width: int, errors: list[str], outside: list[str]) -> list[str]:
    """What is wrong with the page just loaded; its screenshot is kept. Empties the error lists."""
    page.screenshot(path=str(ARTIFACTS / f"{label}.png"), full_page=True)
    found = []
    scroll = int(page.evaluate("document.documentElement.scrollWidth"))
    if scroll > width:
        wide = page.evaluate("""w => [...document.querySelectorAll('body *')]
            .filter(e => e.getBoundingClientRect().right > w + 1).slice(0, 3)
            .map(e => e.tagName + '.' + e.className + ' ' + Math.round(e.getBoundingClientRect().right))""",
                             width)
        found.append(f"{label}: {scroll} px wide ({'; '.join(wide)})")
    found += [f"{label}: {text}" for text in errors]
    found += [f"{label}: request to {url}" for url in outside]
    errors.clear()
    outside.clear()
    return found


@pytest.mark.realdata
def test_deleting_a_log_asks_first_and_every_page_names_its_icon(server: Server) -> None:
    log_id = _ingest(server, realdata_path(CUT).read_bytes()[:30_000], "cut_off.BIN")
    run_jobs(server)
    server.user("mo", "maintainer")
    with _browser() as browser:
        page = browser.new_page(viewport={"width": 390, "height": 800})
        _log_in(page, server, "mo")
        icon = page.get_attribute("link[rel=icon]", "href")
        assert icon is not None and page.request.get(f"{server.url}{icon}").status == 200
        page.goto(f"{server.url}/flights/{log_id}")
        asked: list[str] = []
        page.once("dialog", lambda d: (asked.append(d.message), d.dismiss()))
        page.click("#delete-log button[type=submit]")
        assert asked == ["Delete cut_off.BIN with its analyses and pictures? This cannot be undone."]
        assert page.url == f"{server.url}/flights/{log_id}"
        with server.factory() as session:
            assert session.get(FlightLog, log_id) is not None  # dismissed: nothing happened
        page.once("dialog", lambda d: d.accept())
        page.click("#delete-log button[type=submit]")
        page.wait_for_url(f"{server.url}/")
        with server.factory() as session:
            assert session.get(FlightLog, log_id) is None


# what each report shows in print, what it leaves out, and how large its PDF is at least
REPORTS = {
    "flight": (("#advice", "#plot-spectrum canvas"), ("header.top nav", "#delete-log", "button[data-print]"),
               50_000),
    "airframe": (("#history-chart canvas", "table.history", "#baselines table"),
                 ("header.top nav", "#manage", "#maintenance-form", "#baseline-form", "button[data-print]"),
                 20_000),
}


@pytest.mark.realdata
@pytest.mark.parametrize("report", list(REPORTS))
def test_a_flight_and_an_airframe_print_as_reports_without_the_controls(server: Server, report: str) -> None:
    shown, hidden, least_bytes = REPORTS[report]
    baseline_from(server, realdata_path(GOOD))
    cut = _ingest(server, realdata_path(CUT).read_bytes(), Path(CUT).name)
    run_jobs(server)
    with server.factory() as session:
        airframe = session.get_one(FlightLog, cut).airframe_id
    server.user("ada", "admin")
    with _browser() as browser:
        page = browser.new_page(viewport={"width": 1366, "height": 900})
        page.add_init_script("window.print = () => { window.printed = (window.printed || 0) + 1; };")
        _log_in(page, server, "ada")
        if report == "flight":
            page.goto(f"{server.url}/flights/{cut}")
            page.wait_for_function(PLOTS_SETTLED)
        else:
            page.goto(f"{server.url}/airframes/{airframe}")
            page.wait_for_selector("#history-chart[data-drawn=true] canvas")
        page.click("button[data-print]")
        assert page.evaluate("window.printed") == 1
        page.emulate_media(media="print")
        for selector in shown:
            assert page.is_visible(selector), selector
        for control in hidden:
            assert not page.is_visible(control), control
        pdf = page.pdf(format="A4")
        assert pdf.startswith(b"%PDF") and len(pdf) > least_bytes
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        (ARTIFACTS / f"{report}-report.pdf").write_bytes(pdf)
