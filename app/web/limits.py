"""Request bodies are bounded before anything reads them.

FastAPI parses a form (spooling files to disk) before a route's dependencies run, so the login check
and the per-file limits come too late to stop a large body. This ASGI middleware answers 413 as soon
as a body passes its route's limit, declared (Content-Length) or counted as it arrives (chunked), 408
when a body stops arriving for ``body_idle_s``, and lets an upload's body be read only when its caller
may upload (app.web.gate).
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from app.web.gate import Gate

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

UPLOAD_PATHS = frozenset({"/api/v1/logs", "/api/v1/logs/raw", "/upload"})
FORM_SLACK_BYTES = 64 * 1024  # multipart framing and the form's other fields
OTHER_BODY_BYTES = 1024 * 1024  # JSON and forms: a baseline's log ids, a note, a login
MAX_FILES_PER_UPLOAD = 20  # the upload page takes several files in one request


class BodyLimit:
    def __init__(self, app: ASGIApp, *, max_upload_bytes: int, upload_gate: Gate,
                 body_idle_s: float = 30.0) -> None:
        self.app = app
        self.max_upload_bytes = max_upload_bytes
        self.upload_gate = upload_gate
        self.body_idle_s = body_idle_s

    def limit(self, path: str) -> int:
        if path == "/upload":
            return MAX_FILES_PER_UPLOAD * self.max_upload_bytes + FORM_SLACK_BYTES
        if path in UPLOAD_PATHS:
            return self.max_upload_bytes + FORM_SLACK_BYTES
        return OTHER_BODY_BYTES

    def too_large(self, path: str) -> str:
        if path in UPLOAD_PATHS:
            return f"the upload is larger than the limit of {self.max_upload_bytes} bytes"
        return f"the request is larger than the limit of {self.limit(path)} bytes"

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        path, limit = scope["path"], self.limit(scope["path"])
        if path in UPLOAD_PATHS:
            barred = await self.upload_gate(scope)
            if barred is not None:
                await barred(scope, receive, send)
                return
        declared = dict(scope.get("headers", [])).get(b"content-length", b"")
        if declared.isdigit() and int(declared) > limit:
            await _refuse(scope, send, 413, self.too_large(path))
            return
        received, complete, started = 0, False, False
        refusal: tuple[int, str] | None = None

        async def counted() -> Message:
            nonlocal received, complete, refusal
            if complete:  # the body is in: what comes now (a disconnect) may take as long as it takes
                return await receive()
            try:
                message = await asyncio.wait_for(receive(), self.body_idle_s)
            except TimeoutError:
                refusal = 408, f"the request body stalled: nothing arrived for {self.body_idle_s:g} s"
                return {"type": "http.disconnect"}  # the app stops reading; its answer is replaced
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                complete = not message.get("more_body", False)
                if received > limit:
                    refusal = 413, self.too_large(path)
                    return {"type": "http.disconnect"}
            return message

        async def guarded(message: Message) -> None:
            nonlocal started
            if refusal is not None:
                if message["type"] == "http.response.start" and not started:
                    started = True
                    await _refuse(scope, send, *refusal)
                return
            await send(message)

        try:
            await self.app(scope, counted, guarded)
        except Exception:
            if refusal is None:
                raise  # a real error, not the cut-off body
        if refusal is not None and not started:
            await _refuse(scope, send, *refusal)


async def _refuse(_scope: Scope, send: Send, status: int, detail: str) -> None:
    headers = [(b"content-type", b"application/json"), (b"connection", b"close")]
    if status == 401:
        headers.append((b"www-authenticate", b"Bearer"))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": json.dumps({"detail": detail}).encode()})
