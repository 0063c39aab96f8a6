"""How many failed logins an account and a client address may have, and how many passwords are checked
at once.

A password check is argon2: deliberately slow and heavy. Unlimited, a guesser tries passwords as fast
as the server hashes, and every other request waits for a CPU. So failures are counted per account and
per client address over a sliding window; past either limit a login is refused with 429 and
``Retry-After`` before any hashing. At most CHECKS_AT_ONCE passwords are hashed at a time (one per two
cores): a burst of logins waits for that slot in the event loop, holding neither a core nor one of the
threads the other requests run in. The counts live in this web process: a restart forgets them.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable
from typing import TypeVar

import anyio
import anyio.to_thread

from app.errors import PropwatchError

T = TypeVar("T")

CHECKS_AT_ONCE = max(1, (os.cpu_count() or 2) // 2)
QUEUE_WAIT_S = 10.0  # a login waiting longer than this for a check slot is refused, not left hanging


class TooManyLogins(PropwatchError):
    """429: a login refused before its password was checked; ``retry_after_s`` says when to try again."""

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


class LoginLimits:
    def __init__(self, *, per_account: int, per_address: int, window_s: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.per_account, self.per_address, self.window_s = per_account, per_address, window_s
        self._clock = clock
        self._failures: defaultdict[tuple[str, str], deque[float]] = defaultdict(deque)
        self._lock = threading.Lock()
        self._checks = anyio.CapacityLimiter(CHECKS_AT_ONCE)

    def _recent(self, key: tuple[str, str], now: float) -> deque[float]:
        times = self._failures[key]
        while times and times[0] <= now - self.window_s:
            times.popleft()
        if not times:
            del self._failures[key]  # the dict holds only keys that failed lately
            return deque()
        return times

    def check(self, name: str, address: str) -> None:
        """TooManyLogins when the account or the address is past its limit."""
        now = self._clock()
        with self._lock:
            for key, limit, who in ((("account", name.lower()), self.per_account, "this account"),
                                    (("address", address), self.per_address, "your address")):
                times = self._recent(key, now)
                if len(times) >= limit:
                    wait = max(1, math.ceil(times[0] + self.window_s - now))
                    raise TooManyLogins(f"too many failed logins for {who}; try again in {wait} s", wait)

    def failed(self, name: str, address: str) -> None:
        now = self._clock()
        with self._lock:
            for key in (("account", name.lower()), ("address", address)):
                self._failures[key].append(now)

    def succeeded(self, name: str) -> None:
        """A right password clears the account's failures (not the address's: one right guess among
        many wrong ones must not reopen the address)."""
        with self._lock:
            self._failures.pop(("account", name.lower()), None)

    async def password_check(self, check: Callable[[], T]) -> T:
        """``check`` (which hashes a password) in a worker thread, once one of the CHECKS_AT_ONCE slots
        is free; TooManyLogins when none frees within QUEUE_WAIT_S."""
        with anyio.move_on_after(QUEUE_WAIT_S) as waited:
            await self._checks.acquire()
        if waited.cancelled_caught:
            raise TooManyLogins("too many logins at once; try again in a few seconds", 5)
        try:
            return await anyio.to_thread.run_sync(check)
        finally:
            self._checks.release()
