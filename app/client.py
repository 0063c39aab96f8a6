"""``propwatch upload``: the client for fleet scripts and CI jobs, over the REST API.

Exit codes (the first that applies, in this order):

- 1: a file or the server refused, an analysis failed, or the server could not be reached (after the
  retries); one line per problem on stderr
- 3: a verdict matched ``--fail-on suspect`` or ``--fail-on fault``
- 4: a flight could not be judged (verdict ``unknown``: too short, cut off, no baseline yet, ...) and
  ``--fail-on`` names ``unknown``
- 0: otherwise. 2 is a usage error (the command line).

``--json`` prints one JSON object per file on stdout (JSON Lines) instead of the table. Progress bars
are drawn only on a terminal.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, BinaryIO

import httpx
from tqdm import tqdm

EXIT_OK, EXIT_UNUSABLE, EXIT_FAIL_ON, EXIT_UNJUDGED = 0, 1, 3, 4
VERDICT_LEVELS = {"fault": ("fault",), "suspect": ("suspect", "fault")}
FAIL_ON = ("suspect", "fault", "unknown")
CHUNK_BYTES = 256 * 1024
RETRY_STATUS = frozenset({502, 503, 504})  # the server or its database busy or restarting
MAX_BACKOFF_S = 30.0


@dataclass
class Outcome:
    file: str
    id: int | None = None
    url: str | None = None
    api_url: str | None = None
    status: str | None = None
    verdict: str | None = None
    reason: str | None = None
    detail: str | None = None
    problem: str | None = None


def parse_fail_on(text: str | None) -> frozenset[str]:
    """``suspect,unknown`` -> its levels; ValueError naming the unknown ones."""
    levels = frozenset(part.strip() for part in (text or "").split(",") if part.strip())
    wrong = sorted(levels - set(FAIL_ON))
    if wrong:
        raise ValueError(f"--fail-on takes {', '.join(FAIL_ON)} (comma-separated), not {', '.join(wrong)}")
    return levels


def _chunks(handle: BinaryIO, bar: tqdm[Any]) -> Iterator[bytes]:
    """The file's bytes, moving a progress bar as httpx sends them."""
    while chunk := handle.read(CHUNK_BYTES):
        bar.update(len(chunk))
        yield chunk


def _detail(answer: httpx.Response) -> str:
    try:
        body = answer.json()
    except ValueError:
        return f"HTTP {answer.status_code}"
    detail = body.get("detail") if isinstance(body, dict) else None
    return str(detail) if detail else f"HTTP {answer.status_code}"


class _Retrying:
    """Requests that are sent again, after a growing pause, when the connection fails or the server
    answers 502/503/504; the last answer or error stands after ``retries`` more tries."""

    def __init__(self, client: httpx.Client, retries: int, backoff_s: float) -> None:
        self.client, self.retries, self.backoff_s = client, retries, backoff_s

    def send(self, make: Callable[[], httpx.Response]) -> httpx.Response:
        for attempt in range(self.retries + 1):
            last = attempt == self.retries
            try:
                answer = make()
            except httpx.TransportError:
                if last:
                    raise
            else:
                if answer.status_code not in RETRY_STATUS or last:
                    return answer
            time.sleep(min(self.backoff_s * 2**attempt, MAX_BACKOFF_S))
        raise AssertionError("unreachable: the last attempt returns or raises")


def _upload(http: _Retrying, path: Path, airframe: str | None, progress: bool) -> Outcome:
    outcome = Outcome(path.name)
    size = path.stat().st_size

    def post() -> httpx.Response:  # each try reads the file from its start
        with path.open("rb") as handle, tqdm(total=size, unit="B", unit_scale=True, desc=path.name,
                                             disable=not progress, leave=False, file=sys.stderr) as bar:
            # the file as the body: the server hashes it into place, with no form to take apart
            query = {"filename": path.name, **({"airframe": airframe} if airframe else {})}
            headers = {"Content-Length": str(size), "Content-Type": "application/octet-stream"}
            return http.client.post("/api/v1/logs/raw", params=query, content=_chunks(handle, bar),
                                    headers=headers)

    answer = http.send(post)
    if answer.status_code not in (200, 202):
        outcome.problem = f"{path.name}: {_detail(answer)}"
        return outcome
    body = answer.json()
    outcome.id, outcome.url, outcome.status = body["id"], body.get("url"), body["status"]
    outcome.api_url = answer.headers.get("location") or f"/api/v1/logs/{outcome.id}"
    return outcome


def _wait(http: _Retrying, outcome: Outcome, timeout_s: float, poll_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        answer = http.send(lambda: http.client.get(f"/api/v1/logs/{outcome.id}"))
        if answer.status_code != 200:
            outcome.problem = f"{outcome.file}: {_detail(answer)}"
            return
        body = answer.json()
        outcome.status = body["status"]
        if outcome.status == "done":
            analysis = body.get("analysis") or {}
            outcome.verdict = analysis.get("verdict", "unknown")
            outcome.reason = analysis.get("reason")
            axes = analysis.get("axes", {})
            outcome.detail = "  ".join(f"{a} {s['similarity']:.3f}/{s['threshold']:.3f}"
                                       for a, s in sorted(axes.items())) or outcome.reason
            return
        if outcome.status == "failed":
            outcome.problem = f"{outcome.file}: analysis failed: {body.get('error') or 'no reason given'}"
            return
        if time.monotonic() > deadline:
            outcome.problem = f"{outcome.file}: still {outcome.status} after {timeout_s:g} s"
            return
        time.sleep(poll_s)


def exit_code(outcomes: Sequence[Outcome], fail_on: frozenset[str]) -> int:
    if any(o.problem for o in outcomes):
        return EXIT_UNUSABLE
    verdicts = {o.verdict for o in outcomes}
    if any(verdicts & set(VERDICT_LEVELS[level]) for level in fail_on if level in VERDICT_LEVELS):
        return EXIT_FAIL_ON
    if "unknown" in fail_on and "unknown" in verdicts:
        return EXIT_UNJUDGED
    return EXIT_OK


def _report(outcome: Outcome, as_json: bool) -> None:
    if as_json:
        print(json.dumps({k: v for k, v in asdict(outcome).items() if k != "detail"}), flush=True)
    elif outcome.problem:
        print(f"propwatch upload: {outcome.problem}", file=sys.stderr)
    else:
        state = outcome.verdict or outcome.status
        extra = f"  {outcome.detail}" if outcome.detail else ""
        print(f"{state:<8} {outcome.file}  {outcome.url}{extra}")


def upload(*, files: Sequence[str], url: str, token: str, airframe: str | None, wait: bool,
           fail_on: frozenset[str] = frozenset(), timeout_s: float = 900.0, poll_s: float = 2.0,
           quiet: bool = False, as_json: bool = False, retries: int = 4, backoff_s: float = 1.0) -> int:
    """Upload every file, optionally wait for the verdicts (always with ``fail_on``); report each file;
    the exit code (module docstring)."""
    outcomes: list[Outcome] = []
    progress = not (quiet or as_json) and sys.stderr.isatty()  # in a CI log a bar is only noise
    present = [name for name in files if Path(name).is_file()]
    outcomes += [Outcome(Path(n).name, problem=f"{n}: no such file") for n in files if n not in present]
    headers = {"Authorization": f"Bearer {token}"}
    try:
        with httpx.Client(base_url=url.rstrip("/"), headers=headers, timeout=httpx.Timeout(60.0)) as client:
            http = _Retrying(client, retries, backoff_s)
            for name in present:
                outcome = _upload(http, Path(name), airframe, progress)
                if outcome.problem is None and (wait or fail_on):
                    _wait(http, outcome, timeout_s, poll_s)
                outcomes.append(outcome)
    except httpx.HTTPError as err:
        for outcome in outcomes:
            _report(outcome, as_json)
        print(f"propwatch upload: cannot reach {url}: {err}", file=sys.stderr)
        return EXIT_UNUSABLE
    for outcome in outcomes:
        _report(outcome, as_json)
    return exit_code(outcomes, fail_on)
