"""`propwatch worker` as a process, on SQLite and PostgreSQL: killed with SIGKILL mid-job, its job is
done exactly once by the next worker after the lease runs out; SIGTERM gives the job back and exits 0.

The job is held mid-way by a named pipe in place of its log (a data dir that hangs): a real analysis
takes well under a second, even of a ten-minute 400 Hz log, too short to kill a worker inside it reliably.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.models import utcnow
from tests.conftest import realdata_path
from tests.services.conftest import (
    GOOD,
    analyses_of,
    block_blob,
    ingest_file,
    latest_job,
    restore_blob,
    wait_for,
)

LEASE_S = 2.0


def start_worker(settings: Settings, *args: str) -> subprocess.Popen[str]:
    env = {**os.environ, "PROPWATCH_DATA_DIR": str(settings.data_dir),
           "PROPWATCH_DATABASE_URL": settings.db_url, "PROPWATCH_JOB_LEASE_S": str(LEASE_S),
           "PROPWATCH_WORKER_POLL_S": "0.1"}
    return subprocess.Popen([sys.executable, "-m", "app.cli", "worker", *args], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def test_a_job_whose_worker_was_killed_is_done_exactly_once_after_its_lease(
        factory: sessionmaker[Session], settings: Settings) -> None:
    log_id = ingest_file(factory, settings, realdata_path(GOOD))
    saved = block_blob(settings, factory, log_id)
    first = start_worker(settings)
    try:
        wait_for(lambda: latest_job(factory, log_id).status == "running")
        time.sleep(1.5 * LEASE_S)  # still its job: the lease was renewed
        job = latest_job(factory, log_id)
        assert job.status == "running" and job.lease_until is not None and job.lease_until > utcnow()
        assert job.worker is not None and job.worker.split(":")[1] == str(first.pid)
    finally:
        first.kill()
        first.communicate()
    assert first.returncode == -signal.SIGKILL
    restore_blob(saved)
    second = start_worker(settings, "--max-jobs", "1")
    out, err = second.communicate(timeout=60)
    assert second.returncode == 0, err
    job = latest_job(factory, log_id)
    assert (job.status, job.attempts, job.last_error) == ("done", 2, None)
    assert job.worker is not None and job.worker.split(":")[1] == str(second.pid)
    assert len(analyses_of(factory, log_id)) == 1
    assert f"log {log_id} attempt 2: done" in err


def test_sigterm_gives_the_job_back_after_the_grace_period_and_exits_0(
        factory: sessionmaker[Session], settings: Settings) -> None:
    log_id = ingest_file(factory, settings, realdata_path(GOOD))
    saved = block_blob(settings, factory, log_id)
    worker = start_worker(settings, "--grace", "0.5")
    try:
        wait_for(lambda: latest_job(factory, log_id).status == "running")
        worker.send_signal(signal.SIGTERM)
        out, err = worker.communicate(timeout=20)
    finally:
        worker.kill()
        restore_blob(saved)
    assert worker.returncode == 0, err
    assert "SIGTERM: stopping after the current job" in err and "released, queued again" in err
    job = latest_job(factory, log_id)
    assert (job.status, job.worker, job.attempts, job.lease_until) == ("queued", None, 0, None)
    assert analyses_of(factory, log_id) == []
