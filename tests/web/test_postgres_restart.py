"""PostgreSQL restarts under a running server: while it is down requests get 503 {detail}, never a 500;
once it is back everything stored before is there and uploads work again, with no restart of ours.
Restarts the local cluster (`pg_ctlcluster`, as .ci/run starts it): root, as CI runs."""

from __future__ import annotations

import subprocess
import time
from contextlib import contextmanager
from pathlib import Path

import httpx

from app.db.engine import make_engine
from tests.conftest import realdata_path
from tests.pg import fresh_postgres_url
from tests.services.conftest import wait_for
from tests.web.conftest import _serve, _settings


def _cluster(action: str) -> None:
    version = next(p.name for p in Path("/etc/postgresql").iterdir())
    subprocess.run(["pg_ctlcluster", "--skip-systemctl-redirect", version, "main", action], check=True,
                   capture_output=True)


def _ready() -> bool:
    return subprocess.run(["pg_isready", "-q", "-h", "127.0.0.1", "-p", "5432"]).returncode == 0


def test_a_postgresql_restart_loses_nothing_and_needs_no_restart_of_ours(tmp_path: Path) -> None:
    log = Path(realdata_path("propcut/good_prop_hover_1.BIN")).read_bytes()[:500_000]
    with fresh_postgres_url() as url, contextmanager(_serve)(_settings(tmp_path / "data", url),
                                                             make_engine(url)) as server:
        token = server.token("maintainer")
        with httpx.Client(base_url=server.url, headers={"Authorization": f"Bearer {token}"},
                          timeout=30) as client:
            stored = client.post("/api/v1/logs", files={"file": ("before.bin", log)})
            assert stored.status_code == 202
            _cluster("stop")
            try:
                while_down = client.get(f"/api/v1/logs/{stored.json()['id']}")
                assert while_down.status_code == 503, while_down.text
                assert while_down.json()["detail"].startswith("the database is unavailable")
            finally:
                _cluster("start")
                wait_for(_ready, timeout_s=60)
            deadline = time.monotonic() + 30
            while (again := client.get(f"/api/v1/logs/{stored.json()['id']}")).status_code == 503:
                assert time.monotonic() < deadline, "the server did not reconnect"
                time.sleep(0.5)
            assert again.status_code == 200 and again.json()["file"] == "before.bin"
            after = client.post("/api/v1/logs", files={"file": ("after.bin", log[:400_000])})
            assert after.status_code == 202, after.text
