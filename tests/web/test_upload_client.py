"""`propwatch upload` as a CI job runs it: the real command against a real server with a worker."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from tests.conftest import realdata_path
from tests.web.api_support import run_jobs
from tests.web.conftest import Server

HEALTHY = "propcut/good_prop_hover_2.BIN"
CUT = "propcut/25_mm_cut_hover_1.BIN"


def upload(*args: str | Path, token: str | None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "PROPWATCH_TOKEN"}
    if token is not None:
        env["PROPWATCH_TOKEN"] = token
    return subprocess.run([sys.executable, "-m", "app.cli", "upload", "--quiet", *map(str, args)],
                          capture_output=True, text=True, timeout=300, env=env)


def test_upload_wait_and_fail_on(worked: Server) -> None:
    token = worked.token("maintainer")
    first = upload(realdata_path(HEALTHY), "--url", worked.url, "--wait", token=token)
    assert first.returncode == 0, first.stderr
    verdict, name, url = first.stdout.split()[:3]
    assert (verdict, name) == ("unknown", "good_prop_hover_2.BIN")  # no baseline yet
    log_id = int(url.rsplit("/", 1)[1])
    assert url == f"{worked.url}/flights/{log_id}"

    with worked.client(token) as client:
        airframe = client.get(f"/api/v1/logs/{log_id}").json()["airframe_id"]
        made = client.post(f"/api/v1/airframes/{airframe}/baselines",
                           json={"log_ids": [log_id], "note": "new props"})
    assert made.status_code == 201, made.text
    run_jobs(worked)

    cut = upload(realdata_path(CUT), "--url", worked.url, "--fail-on", "suspect", token=token)
    assert cut.returncode == 3, (cut.stdout, cut.stderr)
    line = cut.stdout.strip()
    assert line.split()[:2] == ["suspect", "25_mm_cut_hover_1.BIN"] and " z 0." in line  # a thin baseline

    again = upload(realdata_path(HEALTHY), "--url", worked.url, "--fail-on", "fault", token=token)
    assert again.returncode == 0, again.stderr
    assert again.stdout.split()[0] == "healthy"  # the baseline flight itself, scored against it


def test_refusals_are_one_line_each_and_exit_1(worked: Server, tmp_path: Path) -> None:
    token = worked.token("maintainer")
    note = tmp_path / "notes.txt"
    note.write_text("not a log\n")
    run = upload(note, tmp_path / "missing.bin", "--url", worked.url, token=token)
    assert run.returncode == 1 and run.stdout == ""
    lines = run.stderr.splitlines()
    assert len(lines) == 2 and all(line.startswith("propwatch upload: ") for line in lines)
    assert "missing.bin: no such file" in lines[0] and "notes.txt: not a flight log" in lines[1]

    viewer = upload(realdata_path(HEALTHY), "--url", worked.url, token=worked.token("viewer"))
    assert viewer.returncode == 1 and "maintainer" in viewer.stderr

    down = upload(realdata_path(HEALTHY), "--url", "http://127.0.0.1:9", token=token)
    assert down.returncode == 1 and "cannot reach" in down.stderr


def test_no_token_is_a_usage_error(worked: Server) -> None:
    run = upload(realdata_path(HEALTHY), "--url", worked.url, token=None)
    assert run.returncode == 2 and "--token" in run.stderr
