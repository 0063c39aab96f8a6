"""Web server and worker on different "machines": two data dirs that share nothing, PostgreSQL and an
S3-compatible server (tests/s3.py) between them, as in compose.yaml. An upload over HTTP is analysed
by the worker, its pictures and file are served by the web server from the bucket, a baseline is built
and every flight scored again, `propwatch check` agrees, and a deletion leaves the bucket as it found it.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from app.db.engine import make_engine, session_factory, session_scope
from app.services import users
from tests.conftest import realdata_path
from tests.pg import fresh_postgres_url
from tests.s3 import bucket_keys, new_bucket
from tests.serve_support import serve_env, serving
from tests.services.conftest import wait_for

GOOD, CUT = "propcut/good_prop_hover_1.BIN", "propcut/25_mm_cut_hover_1.BIN"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def shared(s3_endpoint: str, s3_credentials: dict[str, str]) -> Iterator[dict[str, str]]:
    """What both machines are given: the database, the bucket and the store's credentials."""
    with fresh_postgres_url() as url:
        yield {"database_url": url, "store_url": f"s3://{new_bucket(s3_endpoint)}/fleet-a",
               "s3_endpoint_url": s3_endpoint}


def _env(data_dir: Path, shared: dict[str, str]) -> dict[str, str]:
    return serve_env(data_dir, **shared, worker_poll_s="0.2")


def _status(client: httpx.Client, log_id: int) -> str:
    return str(client.get(f"/api/v1/logs/{log_id}").json()["status"])


def _files(root: Path) -> list[str]:
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())


def test_a_worker_on_another_machine_analyses_what_the_web_server_took(
        shared: dict[str, str], tmp_path: Path, s3_endpoint: str) -> None:
    web_dir, worker_dir = tmp_path / "web", tmp_path / "worker"
    bucket = shared["store_url"].removeprefix("s3://").split("/")[0]
    with serving(_env(web_dir, shared)) as (_, url):
        engine = make_engine(shared["database_url"])
        with session_scope(session_factory(engine)) as session:
            _, token = users.create_token(session=session, name="ci", role="maintainer", created_by=None,
                                          actor="tests")
        engine.dispose()
        worker = subprocess.Popen([sys.executable, "-m", "app.cli", "worker"], env=_env(worker_dir, shared),
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            auth = {"Authorization": f"Bearer {token}"}
            with httpx.Client(base_url=url, headers=auth, timeout=60) as client:
                ids = []
                for name in (GOOD, CUT):
                    path = realdata_path(name)
                    answer = client.post("/api/v1/logs", data={"airframe": "quad-7"},
                                         files={"file": (path.name, path.read_bytes())})
                    assert answer.status_code == 202, answer.text
                    ids.append(int(answer.json()["id"]))
                good, cut = ids
                wait_for(lambda: all(_status(client, i) == "done" for i in ids), timeout_s=60)
                airframe = client.get(f"/api/v1/logs/{cut}").json()["airframe_id"]
                made = client.post(f"/api/v1/airframes/{airframe}/baselines", json={"log_ids": [good]})
                assert made.status_code == 201, made.text  # built from features the worker kept
                wait_for(lambda: client.get(f"/api/v1/logs/{cut}").json()["analysis"] is not None,
                         timeout_s=60)
                analysis = client.get(f"/api/v1/logs/{cut}").json()["analysis"]
                assert analysis["verdict"] in ("suspect", "fault"), analysis["reason"]
                png = client.get(f"/api/v1/logs/{cut}/snowflakes/z.png")
                assert png.status_code == 200 and png.content.startswith(PNG_MAGIC)
                assert int(png.headers["content-length"]) == len(png.content)
                file = client.get(f"/api/v1/logs/{cut}/file")
                assert file.status_code == 200 and file.content == realdata_path(CUT).read_bytes()
                assert file.headers["content-disposition"] == f'attachment; filename="{Path(CUT).name}"'

                keys = bucket_keys(s3_endpoint, bucket)
                assert {f"fleet-a/features/{good}.npz", f"fleet-a/features/{cut}.npz"} <= set(keys)
                assert {f"fleet-a/plots/{good}.json.gz", f"fleet-a/plots/{cut}.json.gz"} <= set(keys)
                assert len([k for k in keys if k.startswith("fleet-a/blobs/")]) == 2
                assert any(k.startswith(f"fleet-a/images/{cut}/") and k.endswith("_z.png") for k in keys)
                # nothing but transient staging on either machine's disk
                assert [f for f in _files(web_dir) if not f.startswith("tmp/")] == []
                assert [f for f in _files(worker_dir) if not f.startswith("tmp/")] == []

                checked = subprocess.run([sys.executable, "-m", "app.cli", "check", "--json"],
                                         env=_env(worker_dir, shared), capture_output=True, text=True)
                assert checked.returncode == 0, checked.stdout + checked.stderr

                assert client.delete(f"/api/v1/logs/{cut}").status_code == 204
                left = bucket_keys(s3_endpoint, bucket)
                gone = (f"fleet-a/images/{cut}/", f"fleet-a/features/{cut}.", f"fleet-a/plots/{cut}.",
                        "fleet-a/tmp/")
                assert not [k for k in left if k.startswith(gone)]
                assert len([k for k in left if k.startswith("fleet-a/blobs/")]) == 1
                assert client.get(f"/api/v1/logs/{good}/file").status_code == 200
        finally:
            worker.terminate()
            _, err = worker.communicate(timeout=60)
        assert worker.returncode == 0, err


def test_a_store_that_cannot_be_reached_stops_serve_and_worker_with_one_line(
        shared: dict[str, str], tmp_path: Path) -> None:
    env = _env(tmp_path, {**shared, "store_url": "s3://no-such-bucket"})
    for command in (["migrate"], ["worker", "--exit-when-idle"], ["serve", "--port", "1"]):
        done = subprocess.run([sys.executable, "-m", "app.cli", *command], env=env, capture_output=True,
                              text=True, timeout=120)
        if command == ["migrate"]:
            assert done.returncode == 0, done.stderr
            continue
        assert done.returncode == 1, done.stderr
        assert "s3://no-such-bucket refused the request" in done.stderr
        assert "Traceback" not in done.stderr
