"""``propwatch upload``: the client for fleet scripts and CI jobs, over the REST API.

Exit codes: 0 every file uploaded (and, with --wait, analysed), 1 a file or the server refused
(one line per problem on stderr), 2 usage, 3 a verdict matched --fail-on.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, BinaryIO, cast

import httpx
from tqdm import tqdm

EXIT_OK, EXIT_UNUSABLE, EXIT_FAIL_ON = 0, 1, 3
FAIL_LEVELS = {"fault": ("fault",), "suspect": ("suspect", "fault")}
CHUNK_BYTES = 256 * 1024


@dataclass
class Outcome:
    file: str
    log_id: int | None = None
    url: str | None = None
    status: str | None = None
    verdict: str | None = None
    detail: str | None = None
    problem: str | None = None


class _Progress:
    """A file object that moves a progress bar as httpx reads it."""

    def __init__(self, handle: BinaryIO, bar: tqdm[Any]) -> None:
        self._handle, self._bar = handle, bar

    def read(self, size: int = -1) -> bytes:
        data = self._handle.read(CHUNK_BYTES if size is None or size < 0 else size)
        self._bar.update(len(data))
        return data

    def fileno(self) -> int:  # lets httpx send a Content-Length instead of a chunked body
        return self._handle.fileno()

    def __iter__(self) -> Iterator[bytes]:
        while chunk := self.read(CHUNK_BYTES):
            yield chunk


def _detail(answer: httpx.Response) -> str:
    try:
        body = answer.json()
    except ValueError:
        return f"HTTP {answer.status_code}"
    detail = body.get("detail") if isinstance(body, dict) else None
    return str(detail) if detail else f"HTTP {answer.status_code}"


def _upload(client: httpx.Client, path: Path, airframe: str | None, quiet: bool) -> Outcome:
    outcome = Outcome(path.name)
    size = path.stat().st_size
    with path.open("rb") as handle, tqdm(total=size, unit="B", unit_scale=True, desc=path.name,
                                         disable=quiet, leave=False, file=sys.stderr) as bar:
        body = cast(IO[bytes], _Progress(handle, bar))
        files = {"file": (path.name, body, "application/octet-stream")}
        answer = client.post("/api/v1/logs", files=files, data={"airframe": airframe} if airframe else {})
    if answer.status_code not in (200, 202):
        outcome.problem = f"{path.name}: {_detail(answer)}"
        return outcome
    body = answer.json()
    outcome.log_id, outcome.url, outcome.status = body["id"], body.get("url"), body["status"]
    return outcome


def _wait(client: httpx.Client, outcome: Outcome, timeout_s: float, poll_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        answer = client.get(f"/api/v1/logs/{outcome.log_id}")
        if answer.status_code != 200:
            outcome.problem = f"{outcome.file}: {_detail(answer)}"
            return
        body = answer.json()
        outcome.status = body["status"]
        if outcome.status == "done":
            analysis = body.get("analysis") or {}
            outcome.verdict = analysis.get("verdict", "unknown")
            axes = analysis.get("axes", {})
            outcome.detail = "  ".join(f"{a} {s['similarity']:.3f}/{s['threshold']:.3f}"
                                       for a, s in sorted(axes.items())) or analysis.get("reason")
            return
        if outcome.status == "failed":
            outcome.problem = f"{outcome.file}: analysis failed: {body.get('error') or 'no reason given'}"
            return
        if time.monotonic() > deadline:
            outcome.problem = f"{outcome.file}: still {outcome.status} after {timeout_s:g} s"
            return
        time.sleep(poll_s)


def upload(*, files: Sequence[str], url: str, token: str, airframe: str | None, wait: bool,
           fail_on: str | None, timeout_s: float = 900.0, poll_s: float = 2.0, quiet: bool = False) -> int:
    """Upload every file, optionally wait for the verdicts; print one line per file; the exit code."""
    outcomes: list[Outcome] = []
    missing = [f for f in files if not Path(f).is_file()]
    for name in missing:
        print(f"propwatch upload: {name}: no such file", file=sys.stderr)
    headers = {"Authorization": f"Bearer {token}"}
    try:
        with httpx.Client(base_url=url.rstrip("/"), headers=headers, timeout=httpx.Timeout(60.0)) as client:
            for name in files:
                if name in missing:
                    continue
                outcome = _upload(client, Path(name), airframe, quiet)
                if outcome.problem is None and (wait or fail_on):
                    _wait(client, outcome, timeout_s, poll_s)
                outcomes.append(outcome)
    except httpx.HTTPError as err:
        print(f"propwatch upload: cannot reach {url}: {err}", file=sys.stderr)
        return EXIT_UNUSABLE
    for outcome in outcomes:
        if outcome.problem:
            print(f"propwatch upload: {outcome.problem}", file=sys.stderr)
        else:
            state = outcome.verdict or outcome.status
            extra = f"  {outcome.detail}" if outcome.detail else ""
            print(f"{state:<8} {outcome.file}  {outcome.url}{extra}")
    if missing or any(o.problem for o in outcomes):
        return EXIT_UNUSABLE
    if fail_on and any(o.verdict in FAIL_LEVELS[fail_on] for o in outcomes):
        return EXIT_FAIL_ON
    return EXIT_OK
