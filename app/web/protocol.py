"""The HTTP protocol `serve` runs: uvicorn's httptools protocol, with a bound on how long a client may
take to send a request's headers.

uvicorn closes a connection left idle between requests (its keep-alive timeout), but not one that
connects and sends its headers a byte at a time, or never finishes them: a few hundred such clients hold
every connection slot. Here each request's headers must be complete within ``header_timeout_s`` of the
connection or of the request's first byte; otherwise the connection is closed. Bodies are bounded in
app.web.limits, the number of connections by uvicorn's ``limit_concurrency``. A reverse proxy in front
(docs/deploy.md) bounds all three again, per client.
"""

from __future__ import annotations

import asyncio

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol


class BoundedHeaders(HttpToolsProtocol):
    header_timeout_s = 10.0
    _header_timer: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._await_headers()

    def on_message_begin(self) -> None:
        super().on_message_begin()
        self._await_headers()  # a kept-alive connection's next request starts its own clock

    def on_headers_complete(self) -> None:
        self._stop_waiting()
        super().on_headers_complete()

    def connection_lost(self, exc: Exception | None) -> None:
        self._stop_waiting()
        super().connection_lost(exc)

    def _await_headers(self) -> None:
        self._stop_waiting()
        self._header_timer = self.loop.call_later(self.header_timeout_s, self._headers_too_slow)

    def _stop_waiting(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _headers_too_slow(self) -> None:
        self._header_timer = None
        self.transport.close()


def bounded_headers(timeout_s: float) -> type[BoundedHeaders]:
    """The protocol class, with this process's header timeout (one per process: serve's settings)."""
    BoundedHeaders.header_timeout_s = timeout_s
    return BoundedHeaders
