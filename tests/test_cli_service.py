"""`propwatch migrate`, `user create`, `token create` and `serve` as an operator runs them: exit codes
0 ok, 1 unusable input (one line on stderr), 2 usage; passwords never defaulted, tokens shown once."""

from __future__ import annotations

import getpass
import hashlib
import io
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from sqlalchemy import inspect, select
from sqlalchemy.orm import Session, sessionmaker

from app import cli_service
from app.cli import main
from app.db.engine import make_engine, session_factory
from app.db.models import ROLES, ApiToken, Base, Job, User
from app.services import users
from tests.serve_support import free_port, healthy, serve_env, serving
from tests.services.conftest import wait_for

PASSWORD = "a long enough password"


@pytest.fixture
def data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The data dir of every command in the test, with its default SQLite database."""
    for name in list(os.environ):
        if name.startswith("PROPWATCH_"):
            monkeypatch.delenv(name)
    monkeypatch.setenv("PROPWATCH_DATA_DIR", str(tmp_path / "data"))
    return tmp_path / "data"


@pytest.fixture
def factory(data_dir: Path) -> Iterator[sessionmaker[Session]]:
    engine = make_engine(f"sqlite:///{data_dir / 'propwatch.db'}")
    yield session_factory(engine)
    engine.dispose()


@pytest.fixture
def migrated(data_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["migrate"]) == 0
    capsys.readouterr()


def one_line(err: str) -> str:
    assert err.count("\n") == 1 and err.startswith("propwatch: "), err
    return err


def test_migrate_creates_the_schema_of_an_empty_database(data_dir: Path, factory: sessionmaker[Session],
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["migrate"]) == 0
    assert re.fullmatch(r"the database schema is at revision \w+\n", capsys.readouterr().out)
    with factory() as session:
        tables = set(inspect(session.connection()).get_table_names())
    assert tables == set(Base.metadata.tables) | {"alembic_version"}
    assert main(["migrate"]) == 0  # twice changes nothing


def test_user_create_reads_the_password_from_stdin(migrated: None, factory: sessionmaker[Session],
                                                   monkeypatch: pytest.MonkeyPatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(sys, "stdin", io.StringIO(PASSWORD + "\n"))
    assert main(["user", "create", "alice", "--role", "admin", "--password-stdin"]) == 0
    assert capsys.readouterr() == ("created the admin alice\n", "")
    with factory() as session:
        assert users.authenticate(session=session, name="alice", password=PASSWORD).role == "admin"
        hashed = session.scalars(select(User.password_hash)).one()
    assert hashed and PASSWORD not in hashed


def test_user_create_prompts_twice_and_refuses_a_mismatch(migrated: None, factory: sessionmaker[Session],
                                                          monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    typed = iter([PASSWORD, PASSWORD + "x", PASSWORD, PASSWORD])
    monkeypatch.setattr(getpass, "getpass", lambda prompt: next(typed))
    assert main(["user", "create", "bob", "--role", "viewer"]) == 1
    assert "the two passwords differ" in one_line(capsys.readouterr().err)
    with factory() as session:
        assert session.scalar(select(User.id)) is None
    assert main(["user", "create", "bob", "--role", "viewer"]) == 0
    with factory() as session:
        assert users.authenticate(session=session, name="bob", password=PASSWORD).role == "viewer"


@pytest.mark.parametrize(("args", "password", "message"), [
    (["carol", "--role", "admin"], "short", "at least 10 characters"),
    (["bad name", "--role", "admin"], PASSWORD, "a name is 1-64"),
])
def test_user_create_refuses_unusable_input(migrated: None, monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str], args: list[str],
                                            password: str, message: str) -> None:
    monkeypatch.setattr(sys, "stdin", io.StringIO(password + "\n"))
    assert main(["user", "create", *args, "--password-stdin"]) == 1
    assert message in one_line(capsys.readouterr().err)


def test_user_create_twice_is_a_conflict(migrated: None, monkeypatch: pytest.MonkeyPatch,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    for _ in range(2):
        monkeypatch.setattr(sys, "stdin", io.StringIO(PASSWORD + "\n"))
        code = main(["user", "create", "dave", "--role", "maintainer", "--password-stdin"])
    assert code == 1
    assert "already a user 'dave'" in one_line(capsys.readouterr().err)


def test_commands_on_an_unmigrated_database_say_so_before_asking_anything(
        data_dir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(getpass, "getpass", lambda prompt: pytest.fail("prompted"))
    for args in (["user", "create", "erin", "--role", "admin"], ["token", "create", "ci", "--role", "admin"]):
        assert main(args) == 1
        err = one_line(capsys.readouterr().err)
        assert "the database schema is empty: run `propwatch migrate` first" in err


def test_token_create_prints_the_token_once_and_stores_only_its_hash(
        migrated: None, factory: sessionmaker[Session], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["token", "create", "fleet-ci", "--role", "maintainer"]) == 0
    out, err = capsys.readouterr()
    token = out.removesuffix("\n")
    assert out == token + "\n" and token.startswith(users.TOKEN_PREFIX) and len(token) > 40
    assert "shown this once" in err
    with factory() as session:
        row = session.scalars(select(ApiToken)).one()
        assert row.token_hash == hashlib.sha256(token.encode()).hexdigest()
        stored = [getattr(row, column.key) for column in ApiToken.__table__.columns]
        assert token not in stored and (row.name, row.role) == ("fleet-ci", "maintainer")
        principal = users.principal_for_token(session=session, token=token)
    assert principal.role == "maintainer" and principal.via_token


@pytest.mark.parametrize("args", [
    ["user", "create", "alice"], ["user", "create", "alice", "--role", "root"], ["user"], ["token"],
    ["token", "create", "--role", "admin"], ["worker", "--max-jobs", "0"], ["worker", "--grace", "soon"],
    ["serve", "--workers", "-1"], ["serve", "--port", "http"], ["migrate", "now"],
])
def test_usage_errors_exit_2(data_dir: Path, capsys: pytest.CaptureFixture[str], args: list[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2
    assert "usage: propwatch" in capsys.readouterr().err


@pytest.mark.parametrize(("env", "args", "message"), [
    ({"PROPWATCH_JOB_LEASE_S": "0"}, ["worker"], "PROPWATCH_JOB_LEASE_S: Input should be greater than 0"),
    ({}, ["serve"], "PROPWATCH_SECRET_KEY is not set"),
    ({"PROPWATCH_SECRET_KEY": "short"}, ["migrate"], "at least 32 characters"),
])
def test_unusable_settings_exit_2_with_one_line(data_dir: Path, monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str], env: dict[str, str],
                                                args: list[str], message: str) -> None:
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    assert main(args) == 2
    assert message in one_line(capsys.readouterr().err)


def test_the_cli_offers_the_roles_of_the_models() -> None:
    assert cli_service.ROLES == ROLES


def test_serve_demo_seeds_the_fleet_serves_it_with_workers_and_stops_them_on_sigterm(
        data_dir: Path, factory: sessionmaker[Session]) -> None:
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("PROPWATCH_")}
    env |= {"PROPWATCH_DATA_DIR": str(data_dir), "PROPWATCH_WORKER_POLL_S": "0.2"}
    serve = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--demo", "--port", str(port),
                              "--workers", "2"], env=env, text=True, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE)
    try:
        wait_for(lambda: healthy(f"http://127.0.0.1:{port}/healthz"), timeout_s=60)
        with factory() as session:
            assert session.scalar(select(Job.id).where(Job.status == "queued")) is not None

        def settled() -> bool:
            with factory() as session:
                return set(session.scalars(select(Job.status))) == {"done"}

        wait_for(settled, timeout_s=30)  # the re-scores the demo's baselines queued
        with factory() as session:
            workers = set(session.scalars(select(Job.worker).where(Job.worker != "demo-seed")))
    finally:
        serve.send_signal(signal.SIGTERM)
        out, err = serve.communicate(timeout=60)
    assert serve.returncode == 0, err
    lines = out.splitlines()
    login = next(line for line in lines if line.startswith("demo login: demo / "))
    assert f"propwatch: serving on http://127.0.0.1:{port}/" in lines
    with factory() as session:
        password = login.removeprefix("demo login: demo / ").split()[0]
        assert users.authenticate(session=session, name="demo", password=password).role == "admin"
    assert workers
    for name in workers:  # the worker processes were stopped with the server
        assert name is not None
        with pytest.raises(ProcessLookupError):
            os.kill(int(name.split(":")[1]), 0)


def _children(pid: int) -> set[int]:
    """Child processes of any thread of ``pid`` (a restarted worker is the supervising thread's child)."""
    tasks = Path(f"/proc/{pid}/task").iterdir()
    return {int(p) for task in tasks for p in (task / "children").read_text().split()}


def test_serve_starts_a_worker_again_when_one_dies(data_dir: Path) -> None:
    port = free_port()
    env = serve_env(data_dir)
    command = [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", "2"]
    serve = subprocess.Popen(command, env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        wait_for(lambda: healthy(f"http://127.0.0.1:{port}/healthz") and len(_children(serve.pid)) == 2,
                 timeout_s=60)
        first = _children(serve.pid)
        victim = min(first)
        os.kill(victim, signal.SIGKILL)
        wait_for(lambda: len(_children(serve.pid)) == 2 and victim not in _children(serve.pid), timeout_s=30)
        assert (first - {victim}) < _children(serve.pid)
    finally:
        serve.send_signal(signal.SIGTERM)
        _, err = serve.communicate(timeout=60)
    assert serve.returncode == 0, err
    assert f"worker 0 (pid {victim}) exited with -9; starting another" in err or \
        f"worker 1 (pid {victim}) exited with -9; starting another" in err


def test_workers_run_below_the_web_servers_cpu_priority(data_dir: Path) -> None:
    port = free_port()
    command = [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", "1"]
    serve = subprocess.Popen(command, env=serve_env(data_dir), stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: healthy(f"http://127.0.0.1:{port}/healthz") and len(_children(serve.pid)) == 1,
                 timeout_s=60)
        base = os.getpriority(os.PRIO_PROCESS, serve.pid)
        (worker,) = _children(serve.pid)
        wait_for(lambda: os.getpriority(os.PRIO_PROCESS, worker) == min(19, base + 10), timeout_s=30)
    finally:
        serve.send_signal(signal.SIGTERM)
        serve.wait(timeout=60)
    assert base == os.getpriority(os.PRIO_PROCESS, os.getpid())  # serve itself kept the priority it got


def _alive(pid: int) -> bool:
    """Whether ``pid`` still runs (a zombie waiting for its reaper does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def test_a_worker_exits_when_serve_is_killed(data_dir: Path) -> None:
    port = free_port()
    env = serve_env(data_dir, worker_poll_s="0.2")
    command = [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", "1"]
    serve = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    orphans: set[int] = set()
    try:
        wait_for(lambda: healthy(f"http://127.0.0.1:{port}/healthz") and len(_children(serve.pid)) == 1,
                 timeout_s=60)
        orphans = _children(serve.pid)
        serve.kill()  # SIGKILL: serve stops no one
        serve.wait(timeout=30)
        wait_for(lambda: not any(_alive(pid) for pid in orphans), timeout_s=30)
    finally:
        if serve.poll() is None:
            serve.kill()
            serve.wait()
        for pid in orphans:  # a worker left running would outlive the test
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)


def test_a_worker_stops_when_the_process_it_was_started_by_is_not_its_parent(migrated: None) -> None:
    # the portable half of the above: the parent named on the command line is gone (here: never was it)
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    worker = subprocess.Popen([sys.executable, "-m", "app.cli", "worker", "--parent", str(gone.pid)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _, err = worker.communicate(timeout=30)
    finally:
        if worker.poll() is None:
            worker.kill()
            worker.communicate()
    assert worker.returncode == 0, err
    assert f"the serve process {gone.pid} is gone: stopping" in err


def _spooled_under(pid: int) -> list[str]:
    """The files ``pid`` holds open, by path (an unlinked spool file reads '<dir>/#<n> (deleted)')."""
    links = []
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            links.append(os.readlink(fd))
        except OSError:
            continue  # closed meanwhile
    return links


def test_serve_spools_an_upload_under_the_data_dir(data_dir: Path, migrated: None,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["token", "create", "uploader", "--role", "maintainer"]) == 0
    token = capsys.readouterr().out.strip()
    spool_dir = str(data_dir / "tmp")
    seen: list[str] = []
    with serving(serve_env(data_dir)) as (serve, url):

        def body() -> Iterator[bytes]:
            yield (b'--b0undary\r\nContent-Disposition: form-data; name="file"; filename="big.bin"\r\n'
                   b"Content-Type: application/octet-stream\r\n\r\n")
            for _ in range(48):  # 3 MB: past the parser's 1 MB in memory
                yield b"\0" * 65536
            # the server holds the part in a file now; look where, while the request is still open
            wait_for(lambda: any(link.startswith(spool_dir) for link in _spooled_under(serve.pid)),
                     timeout_s=10)
            seen.extend(_spooled_under(serve.pid))
            yield b"\r\n--b0undary--\r\n"

        answer = httpx.post(f"{url}/api/v1/logs", content=body(), timeout=30,
                            headers={"Authorization": f"Bearer {token}",
                                     "Content-Type": "multipart/form-data; boundary=b0undary"})
    assert answer.status_code == 400  # three megabytes of zeros are no flight log
    spooled = [link for link in seen if link.endswith("(deleted)")]
    assert spooled and all(link.startswith(spool_dir) for link in spooled), seen


def test_serve_clears_unfinished_uploads_while_it_runs(data_dir: Path) -> None:
    with serving(serve_env(data_dir, tmp_sweep_s="0.5")):
        dead, fresh = data_dir / "tmp" / "upload-dead", data_dir / "tmp" / "upload-fresh"
        for path in (dead, fresh):  # after the start-up sweep: only a sweep while serving finds them
            path.write_bytes(b"half an upload")
        hours_ago = time.time() - 2 * 3600
        os.utime(dead, (hours_ago, hours_ago))  # as a process that died mid-upload two hours ago left it
        wait_for(lambda: not dead.exists(), timeout_s=15)
        assert fresh.exists()  # an upload that may still be running is left alone
