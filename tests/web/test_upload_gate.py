"""`propwatch upload` as the gate of a CI job: real logs against a real server with a worker, each case
giving its documented exit code; JSON Lines for scripts; no progress bars in a log; retries on 503."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from app.client import upload
from tests.conftest import realdata_path
from tests.web.conftest import Server

HEALTHY = "csv/quadcarbono_1000_M1_Hnominal_1000g_inertial.csv"
DAMAGED = "csv/quadcarbono_1000_M1_Hasymm164_1000g_inertial.csv"


def _run(*args: str | Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "app.cli", "upload", *map(str, args)],
                          capture_output=True, text=True, timeout=300, env=env)


def _thirds(tmp: Path) -> list[Path]:
    """The healthy flight as three flights of a third each: a baseline of three is not thin, so a
    fault can be confirmed (the CSV source holds one healthy flight of this airframe)."""
    head, *rows = realdata_path(HEALTHY).read_text().splitlines(keepends=True)
    out = []
    for k in range(3):
        part = tmp / f"healthy_part{k}.csv"
        part.write_text(head + "".join(rows[k * len(rows) // 3 : (k + 1) * len(rows) // 3]))
        out.append(part)
    return out


@pytest.mark.realdata
def test_a_ci_gate_passes_healthy_fails_a_fault_and_a_flight_it_cannot_judge(worked: Server,
                                                                              tmp_path: Path) -> None:
    token = worked.token("maintainer")
    env = {k: v for k, v in os.environ.items() if not k.startswith("PROPWATCH_")}
    env |= {"PROPWATCH_URL": worked.url, "PROPWATCH_TOKEN": token}  # what a CI job's secrets give
    parts = _thirds(tmp_path)
    made = _run(*parts, "--airframe", "quad 1 kg", "--wait", "--json", env=env)
    assert made.returncode == 0, made.stderr
    ids = [json.loads(line)["id"] for line in made.stdout.splitlines()]
    with worked.client(token) as client:
        airframe = client.get(f"/api/v1/logs/{ids[0]}").json()["airframe_id"]
        assert client.post(f"/api/v1/airframes/{airframe}/baselines",
                           json={"log_ids": ids, "note": "three healthy parts"}).status_code == 201

    gate = ("--airframe", "quad 1 kg", "--fail-on", "fault,unknown")
    healthy = _run(realdata_path(HEALTHY), *gate, env=env)
    assert healthy.returncode == 0, (healthy.stdout, healthy.stderr)
    assert healthy.stdout.split()[0] == "healthy"
    assert "\r" not in healthy.stderr and "%|" not in healthy.stderr  # no progress bar in a CI log

    fault = _run(realdata_path(DAMAGED), *gate, env=env)
    assert fault.returncode == 3, (fault.stdout, fault.stderr)
    assert fault.stdout.split()[0] == "fault"

    cut = tmp_path / "cut_off.csv"
    cut.write_bytes(realdata_path(DAMAGED).read_bytes()[:30_000])  # a log cut short: too little to judge
    unjudged = _run(cut, *gate, "--json", env=env)
    assert unjudged.returncode == 4, (unjudged.stdout, unjudged.stderr)
    (line,) = unjudged.stdout.splitlines()
    result = json.loads(line)
    assert result["verdict"] == "unknown" and result["status"] == "done" and result["problem"] is None
    assert result["api_url"] == f"{worked.url}/api/v1/logs/{result['id']}" and result["reason"]
    # without unknown in --fail-on, the same flight passes: a gate says what it fails on
    assert _run(cut, "--airframe", "quad 1 kg", "--fail-on", "fault", env=env).returncode == 0
    # both: the verdict's code comes first
    both = _run(realdata_path(DAMAGED), cut, *gate, env=env)
    assert both.returncode == 3 and len(both.stdout.splitlines()) == 2


def test_a_bad_fail_on_or_no_server_is_a_usage_error(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PROPWATCH_")} | {"PROPWATCH_TOKEN": "x"}
    log = tmp_path / "a.bin"
    log.write_bytes(b"\0")
    wrong = _run(log, "--url", "http://127.0.0.1:9", "--fail-on", "suspect,broken", env=env)
    assert wrong.returncode == 2 and "not broken" in wrong.stderr
    assert _run(log, env=env).returncode == 2  # neither --url nor PROPWATCH_URL


class _Flaky(BaseHTTPRequestHandler):
    """Answers the first ``failures`` requests 503, then as the API does."""

    failures = 2
    seen: list[str] = []

    def do_POST(self) -> None:  # noqa: N802 - http.server's name
        self.rfile.read(int(self.headers["content-length"]))
        self.seen.append("POST")
        if len(self.seen) <= self.failures:
            self._answer(503, {"detail": "the database is unavailable or busy; try again shortly"})
        else:
            self._answer(202, {"id": 7, "status": "queued", "airframe_id": None,
                               "url": "http://127.0.0.1/flights/7", "api_url": "http://127.0.0.1/api/v1/logs/7"})

    def _answer(self, status: int, body: dict[str, object]) -> None:
        data = json.dumps(body).encode()
        self.send_response(status)
        self.send_header("content-type", "application/json")
        self.send_header("content-length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, *args: object) -> None:
        pass


@pytest.mark.parametrize(("retries", "code", "posts"), [(4, 0, 3), (1, 1, 2)])
def test_an_upload_is_sent_again_after_a_503(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                             retries: int, code: int, posts: int) -> None:
    _Flaky.seen = []
    receiver = ThreadingHTTPServer(("127.0.0.1", 0), _Flaky)
    thread = threading.Thread(target=receiver.serve_forever, daemon=True)
    thread.start()
    log = tmp_path / "flight.bin"
    log.write_bytes(b"x" * 1000)
    try:
        answer = upload(files=[str(log)], url=f"http://127.0.0.1:{receiver.server_port}", token="t",
                        airframe=None, wait=False, retries=retries, backoff_s=0.01)
    finally:
        receiver.shutdown()
        receiver.server_close()
        thread.join(timeout=10)
    assert answer == code and _Flaky.seen == ["POST"] * posts
    out, err = capsys.readouterr()
    if code == 0:
        assert out.split()[:2] == ["queued", "flight.bin"] and err == ""
    else:
        assert "try again shortly" in err
