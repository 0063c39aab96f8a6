"""A full data dir: `propwatch serve` with its data dir on a 3 MB tmpfs (a real full disk; the database
elsewhere) answers an upload that does not fit 507 {detail}, keeps nothing of it, and goes on serving.
Needs root to mount, as CI has; under CI=true a failed mount fails the test."""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from app.cli import main
from tests.conftest import realdata_path
from tests.serve_support import serve_env, serving


@dataclass
class Full:
    url: str
    token: str
    data_dir: Path


@pytest.fixture
def small_disk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
               capsys: pytest.CaptureFixture[str]) -> Iterator[Full]:
    data_dir = tmp_path / "data"
    data_dir.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(data_dir)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        if os.environ.get("CI") == "true":
            pytest.fail(f"cannot mount a small tmpfs: {mounted.stderr.strip()}")
        pytest.skip("mounting a tmpfs needs root")
    try:
        for name in list(os.environ):
            if name.startswith("PROPWATCH_"):
                monkeypatch.delenv(name)
        database = f"sqlite:///{tmp_path / 'propwatch.db'}"
        monkeypatch.setenv("PROPWATCH_DATA_DIR", str(data_dir))
        monkeypatch.setenv("PROPWATCH_DATABASE_URL", database)
        assert main(["migrate"]) == 0
        capsys.readouterr()
        assert main(["token", "create", "uploader", "--role", "maintainer"]) == 0
        token = capsys.readouterr().out.strip()
        with serving(serve_env(data_dir, database_url=database)) as (_, url):
            yield Full(url, token, data_dir)
    finally:
        subprocess.run(["umount", str(data_dir)], check=True)


def test_an_upload_that_does_not_fit_is_507_and_leaves_nothing(small_disk: Full) -> None:
    log = Path(realdata_path("propcut/good_prop_hover_2.BIN")).read_bytes()
    headers = {"Authorization": f"Bearer {small_disk.token}"}
    with httpx.Client(base_url=small_disk.url, headers=headers, timeout=60) as client:
        small = client.post("/api/v1/logs", files={"file": ("small.bin", log[:600_000])})
        assert small.status_code == 202, small.text  # this one fits
        for size in (1_500_000, 2_500_000):  # spooled by the form parser, or staged for keeping
            answer = client.post("/api/v1/logs", files={"file": ("big.bin", log[:size])})
            assert answer.status_code == 507, answer.text
            assert json.loads(answer.text) == {"detail": "the server's disk is full: nothing was stored; "
                                                         "reads still work, try writing again later"}
        listed = client.get(f"/api/v1/logs/{small.json()['id']}")
        assert listed.status_code == 200
        assert client.get("/api/v1/airframes").status_code == 200
    assert list((small_disk.data_dir / "tmp").iterdir()) == []
    assert len(list((small_disk.data_dir / "blobs").iterdir())) == 1
