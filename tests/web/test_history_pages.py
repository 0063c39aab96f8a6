"""An airframe's history comes in pages, newest first: following `next` (API) or "Older flights" (page)
visits every flight once, in order, at a fixed cost per page. On SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from app.db.models import Airframe, Analysis, FlightLog
from tests.web.api_support import problem
from tests.web.conftest import Server
from tests.web.pages_support import Browsers, logged_in, one, soup

START = datetime(2026, 6, 1, tzinfo=UTC)


def _seed(server: Server, flights: int) -> tuple[int, list[int]]:
    """An airframe with ``flights`` analysed logs, two of them at the same moment; its id and the log
    ids newest first."""
    with server.factory() as session:
        frame = Airframe(name="Quad")
        session.add(frame)
        session.flush()
        order = []
        for n in range(flights):
            when = START + timedelta(hours=(n * 13) % flights) if n != 1 else START  # n=0 and n=1 tie
            log = FlightLog(sha256=f"{n:064d}", original_name=f"{n}.bin", size_bytes=1,
                            format="dataflash-bin", airframe_id=frame.id, flight_start_utc=when,
                            flown_at=when)
            session.add(log)
            session.flush()
            session.add(Analysis(log_id=log.id, engine_version="0.4", params={}, status="ok",
                                 verdict="healthy", reason="", hover_windows=[]))
            order.append((when, log.id))
        session.commit()
        return frame.id, [log_id for _, log_id in sorted(order, reverse=True)]


def test_following_next_visits_every_flight_once_in_order(any_server: Server) -> None:
    frame_id, newest_first = _seed(any_server, 23)
    seen: list[int] = []
    with any_server.client(any_server.token("viewer")) as client:
        cursor = None
        while True:
            params = {"limit": 5} | ({"before": cursor} if cursor else {})
            page = client.get(f"/api/v1/airframes/{frame_id}/history", params=params).json()
            assert len(page["flights"]) <= 5 and page["airframe"]["flights"] == 23
            seen += [f["id"] for f in page["flights"]]
            cursor = page["next"]
            if cursor is None:
                break
        assert "not one this server gave out" in problem(
            client.get(f"/api/v1/airframes/{frame_id}/history", params={"before": "nonsense"}), 400)
        assert client.get(f"/api/v1/airframes/{frame_id}/history", params={"limit": 0}).status_code == 422
    assert seen == newest_first


def test_the_airframe_page_links_to_older_flights(server: Server, browsers: Browsers) -> None:
    frame_id, newest_first = _seed(server, 130)
    browser = logged_in(server, browsers, "viewer")
    first = soup(browser.get(f"/airframes/{frame_id}"))
    rows = [int(str(r["data-log-id"])) for r in first.select("tr[data-log-id]")]
    assert rows == newest_first[:100]
    older = soup(browser.get(str(one(first, "#older-flights")["href"])))
    assert [int(str(r["data-log-id"])) for r in older.select("tr[data-log-id]")] == newest_first[100:]
    assert not older.select("#older-flights")
    assert one(older, "#newest-flights")["href"] == f"/airframes/{frame_id}"
