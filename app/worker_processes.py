"""The worker processes ``propwatch serve`` runs beside the web server: started, started again when one
exits, stopped with it; and a worker that stops when its ``serve`` is gone.

Apart from the CLI so that commands which start no process (``inspect``, ``analyze``) do not import this.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from typing import TYPE_CHECKING, NoReturn

if TYPE_CHECKING:
    from app.config import Settings

SUPERVISE_S = 2.0
PARENT_POLL_S = 1.0
PR_SET_PDEATHSIG = 1  # linux/prctl.h


def stop_with_parent(parent: int, stop: threading.Event) -> None:
    """A worker that ``serve`` started stops when ``serve`` is gone, killed too: on Linux the kernel sends
    it SIGTERM when its parent dies (PR_SET_PDEATHSIG); everywhere, and for a parent that died before
    that was set, a thread sees that the parent changed."""
    log = logging.getLogger("app.worker")
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            prctl = ctypes.CDLL(None, use_errno=True).prctl
            prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # no prctl here: the thread below does it

    def watch() -> None:
        while os.getppid() == parent:
            if stop.wait(PARENT_POLL_S):
                return
        log.info("the serve process %d is gone: stopping", parent)
        stop.set()

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def start_worker(settings: Settings) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PROPWATCH_DATA_DIR": str(settings.data_dir.resolve()),
           "PROPWATCH_DATABASE_URL": settings.db_url}
    return subprocess.Popen([sys.executable, "-m", "app.cli", "worker", "--parent", str(os.getpid())],
                            env=env)


def stop_workers(workers: list[subprocess.Popen[bytes]]) -> None:
    """SIGTERM, time to finish or release their jobs, then SIGKILL."""
    from app.worker import GRACE_S

    for proc in workers:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + GRACE_S + 5
    for proc in workers:
        try:
            proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _supervise(workers: list[subprocess.Popen[bytes]], settings: Settings, stop: threading.Event) -> None:
    """Start a worker again when one exits while the server runs (its job is released by its lease), and
    every PROPWATCH_TMP_SWEEP_S remove what died processes left in tmp/, not only at the next start."""
    from app.storage import sweep_tmp

    log = logging.getLogger("app.serve")
    swept_at = time.monotonic()
    while not stop.wait(min(SUPERVISE_S, settings.tmp_sweep_s)):
        for i, proc in enumerate(workers):
            if proc.poll() is not None and not stop.is_set():
                log.warning("worker %d (pid %d) exited with %s; starting another", i, proc.pid,
                            proc.returncode)
                workers[i] = start_worker(settings)
        if time.monotonic() - swept_at >= settings.tmp_sweep_s:
            swept_at = time.monotonic()
            if removed := sweep_tmp(settings):
                log.info("removed %d unfinished upload(s) or deletion(s) from %s", removed, settings.tmp_dir)


def supervise(workers: list[subprocess.Popen[bytes]], settings: Settings, stop: threading.Event) -> None:
    """``_supervise`` in a thread of its own until ``stop`` is set."""
    threading.Thread(target=_supervise, args=(workers, settings, stop), daemon=True).start()


def _exit_on_sigterm(_signum: int, _frame: object) -> NoReturn:
    raise SystemExit(0)


def exit_on_sigterm() -> None:
    """uvicorn shuts down on SIGTERM, then raises it again: this makes that an exit that stops the
    workers."""
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
