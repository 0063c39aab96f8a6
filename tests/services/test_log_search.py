"""Every log in keyset pages with filters (app.services.log_search), on SQLite and PostgreSQL: 5,000 logs
walked page by page come back complete and once each, every filter keeps exactly the logs it names, a
page costs the same statements at any size, and logs uploaded between pages do not shift the walk."""

from __future__ import annotations

from datetime import timedelta
from typing import Any

import pytest
from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from app.errors import InputError
from app.services.log_search import LogFilter, logs_page
from tests.log_seed import START, seed_logs
from tests.statements import counted

LOGS = 5_000


def _walk(factory: sessionmaker[Session], where: LogFilter, limit: int) -> list[list[int]]:
    pages, after = [], None
    while True:
        with factory() as session:
            page, after = logs_page(session=session, where=where, after=after, limit=limit)
        pages.append([e.log.id for e in page])
        if after is None:
            return pages


def test_five_thousand_logs_come_back_complete_once_each_under_every_filter(
        engine: Engine, factory: sessionmaker[Session]) -> None:
    truth = seed_logs(factory, LOGS)
    pages = _walk(factory, LogFilter(), 500)
    walked = [i for p in pages for i in p]
    assert walked == [t["id"] for t in truth] and len(pages) == LOGS // 500
    assert all(len(p) == 500 for p in pages)
    odd = [i for p in _walk(factory, LogFilter(), 137) for i in p]
    assert odd == walked  # any page size: the same order, nothing twice, nothing left out

    frame = truth[0]["airframe_id"] or truth[1]["airframe_id"]
    cases: list[tuple[LogFilter, Any]] = [
        (LogFilter(airframe_id=frame), lambda t: t["airframe_id"] == frame),
        (LogFilter(unassigned=True), lambda t: t["airframe_id"] is None),
        (LogFilter(uploader="ana"), lambda t: t["uploader"] == "ana"),
        (LogFilter(file="HOVER_"), lambda t: "hover_" in t["file"]),
        (LogFilter(file="_0004"), lambda t: "_0004" in t["file"]),
        (LogFilter(flown_after=START + timedelta(hours=100), flown_before=START + timedelta(hours=120)),
         lambda t: START + timedelta(hours=100) <= t["flown_at"] < START + timedelta(hours=120)),
        (LogFilter(verdict="fault", airframe_id=frame), lambda t: t["verdict"] == "fault"
         and t["airframe_id"] == frame),
    ]
    cases += [(LogFilter(verdict=v), lambda t, v=v: t["verdict"] == v)
              for v in ("healthy", "suspect", "unknown")]
    cases += [(LogFilter(status=s), lambda t, s=s: t["status"] == s)
              for s in ("queued", "running", "done", "failed")]
    for where, keep in cases:
        expected = [t["id"] for t in truth if keep(t)]
        got = [i for p in _walk(factory, where, 250) for i in p]
        assert got == expected and expected, where


def test_a_page_costs_the_same_statements_at_any_size(engine: Engine, factory: sessionmaker[Session]) -> None:
    seed_logs(factory, 600)
    for where in (LogFilter(), LogFilter(verdict="unknown", status="queued")):
        counts = []
        for limit in (5, 500):
            with counted(engine) as seen, factory() as session:
                page, _ = logs_page(session=session, where=where, after=None, limit=limit)
                assert page and all(e.analysis is None or e.analysis.axes == [] for e in page)
            counts.append(len(seen))
        # the page, the analyses (and their axes, when there are analyses) and the jobs
        assert counts[0] == counts[1] <= 5, (where, counts)


def test_logs_uploaded_between_pages_do_not_shift_the_walk(factory: sessionmaker[Session]) -> None:
    truth = seed_logs(factory, 300)
    with factory() as session:
        first, after = logs_page(session=session, where=LogFilter(), after=None, limit=100)
    seed_logs(factory, 50, first=300)  # newer uploads: they belong before the first page, not in the walk
    rest, cursor = [], after
    while cursor is not None:
        with factory() as session:
            page, cursor = logs_page(session=session, where=LogFilter(), after=cursor, limit=100)
        rest += [e.log.id for e in page]
    assert [e.log.id for e in first] + rest == [t["id"] for t in truth]


@pytest.mark.parametrize("cursor", ["nonsense", "bG9nfGFiYw==", "Zm9vfDEy"])
def test_a_cursor_this_server_did_not_give_is_refused(factory: sessionmaker[Session], cursor: str) -> None:
    with factory() as session, pytest.raises(InputError, match="start again from the first page"):
        logs_page(session=session, where=LogFilter(), after=cursor, limit=10)
    with factory() as session, pytest.raises(InputError, match="verdict is one of"):
        logs_page(session=session, where=LogFilter(verdict="broken"), after=None, limit=10)
