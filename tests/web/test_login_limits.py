"""Failed logins are limited per account and per client address (429 with Retry-After, before any
password is hashed), and at most CHECKS_AT_ONCE passwords are hashed at a time."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import anyio
import pytest

from app.db.engine import make_engine
from app.web.login_limits import CHECKS_AT_ONCE, LoginLimits, TooManyLogins
from tests.web.conftest import Server, _serve, _settings
from tests.web.pages_support import Browsers, log_in, soup, text


@pytest.fixture
def quick_server(tmp_path: Path) -> Iterator[Server]:
    """A server whose failed logins are forgotten after 2 s."""
    url = f"sqlite:///{tmp_path / 'propwatch.db'}"
    yield from _serve(_settings(tmp_path / "data", url, login_window_s=2.0), make_engine(url))


def test_an_account_is_locked_after_five_failures_and_others_are_not(server: Server,
                                                                     browsers: Browsers) -> None:
    server.user("crew", "viewer")
    server.user("chief", "viewer")
    guesser = browsers()
    for _ in range(5):
        assert log_in(guesser, "crew", "wrong guess!").status_code == 401
    answer = log_in(guesser, "crew")  # the right password, too late
    assert answer.status_code == 429 and 1 <= int(answer.headers["retry-after"]) <= 300
    assert "too many failed logins for this account; try again in" in text(soup(answer), ".flash-error")
    assert log_in(browsers(), "CREW").status_code == 429  # names are counted whatever their case
    assert log_in(browsers(), "chief").status_code == 303  # another account from the same address


def test_a_right_password_clears_the_account_count(server: Server, browsers: Browsers) -> None:
    server.user("crew", "viewer")
    client = browsers()
    for _ in range(4):
        assert log_in(client, "crew", "wrong guess!").status_code == 401
    assert log_in(client, "crew").status_code == 303
    for _ in range(4):
        assert log_in(browsers(), "crew", "wrong guess!").status_code == 401
    assert log_in(browsers(), "crew").status_code == 303


def test_an_address_is_limited_across_accounts(server: Server, browsers: Browsers) -> None:
    server.user("crew", "viewer")
    guesser = browsers()
    for n in range(20):  # a guesser spreading over names no account has
        assert log_in(guesser, f"name{n}", "wrong guess!").status_code == 401
    answer = log_in(browsers(), "crew")
    assert answer.status_code == 429 and "for your address" in text(soup(answer), ".flash-error")


def test_the_count_forgets_failures_older_than_the_window(quick_server: Server) -> None:
    quick_server.user("crew", "viewer")
    with quick_server.client() as client:
        client.headers["Accept"] = "text/html"
        for _ in range(5):
            assert log_in(client, "crew", "wrong guess!").status_code == 401
        assert log_in(client, "crew").status_code == 429
        time.sleep(2.1)
        assert log_in(client, "crew").status_code == 303


def test_retry_after_counts_down_to_when_the_oldest_failure_leaves_the_window() -> None:
    now = [1000.0]
    limits = LoginLimits(per_account=2, per_address=10, window_s=60.0, clock=lambda: now[0])
    limits.failed("crew", "10.0.0.1")
    now[0] += 20
    limits.failed("crew", "10.0.0.1")
    with pytest.raises(TooManyLogins) as refused:
        limits.check("crew", "10.0.0.2")
    assert refused.value.retry_after_s == 40
    now[0] += 40.5  # the first failure has left the window
    limits.check("crew", "10.0.0.2")


def test_no_more_than_the_slots_hash_at_once() -> None:
    limits = LoginLimits(per_account=5, per_address=20, window_s=60.0)
    running, peak, lock = [0], [0], threading.Lock()

    def check() -> int:
        with lock:
            running[0] += 1
            peak[0] = max(peak[0], running[0])
        time.sleep(0.05)
        with lock:
            running[0] -= 1
        return 1

    async def burst() -> int:
        done = []

        async def one() -> None:
            done.append(await limits.password_check(check))

        async with anyio.create_task_group() as group:
            for _ in range(4 * CHECKS_AT_ONCE + 2):
                group.start_soon(one)
        return sum(done)

    assert anyio.run(burst) == 4 * CHECKS_AT_ONCE + 2
    assert peak[0] == CHECKS_AT_ONCE
