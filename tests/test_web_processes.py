"""`propwatch serve --web-processes 2` as an operator runs it: both processes answer on the one port, a
login made in one holds in the other (demo mode's random cookie key is shared), failed logins are
limited across them, and SIGTERM stops them all."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import httpx

from tests.serve_support import free_port, healthy, serve_env
from tests.services.conftest import wait_for


def _web_processes(pid: int) -> set[int]:
    """The children uvicorn's supervisor spawned (each runs multiprocessing's spawn entry point)."""
    found = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        for child in (task / "children").read_text().split():
            if b"multiprocessing.spawn" in Path(f"/proc/{child}/cmdline").read_bytes():
                found.add(int(child))
    return found


def _serving(response: httpx.Response, port: int, processes: set[int]) -> int:
    """Which of ``processes`` holds the connection ``response`` came on (its socket in /proc)."""
    client_port = response.extensions["network_stream"].get_extra_info("client_addr")[1]
    sockets = {}
    for pid in processes:
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            try:
                link = os.readlink(fd)
            except OSError:
                continue
            if link.startswith("socket:["):
                sockets[int(link[8:-1])] = pid
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        fields = line.split()
        local, remote = (int(fields[i].split(":")[1], 16) for i in (1, 2))
        inode = int(fields[9])
        if local == port and remote == client_port and inode in sockets:
            return sockets[inode]
    raise AssertionError(f"no web process holds the connection from port {client_port}")


def _csrf(client: httpx.Client) -> str:
    return client.get("/login").text.split('name="csrf_token" value="', 1)[1].split('"', 1)[0]


def test_two_web_processes_share_logins_and_their_limits_and_stop_together(tmp_path: Path) -> None:
    env = serve_env(tmp_path / "data", login_failures_per_account="4")
    del env["PROPWATCH_SECRET_KEY"]  # demo mode: a random key, which both processes must share
    port = free_port()
    log = (tmp_path / "serve.err").open("w")
    serve = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--demo", "--port", str(port),
                              "--workers", "0", "--web-processes", "2"], env=env, text=True,
                             stdout=subprocess.PIPE, stderr=log)
    url = f"http://127.0.0.1:{port}"
    try:
        assert serve.stdout is not None
        login = next(line for line in serve.stdout if line.startswith("demo login: demo / "))
        password = login.removeprefix("demo login: demo / ").split()[0]
        wait_for(lambda: healthy(f"{url}/healthz") and len(_web_processes(serve.pid)) == 2, timeout_s=90)
        web = _web_processes(serve.pid)
        with httpx.Client(base_url=url, timeout=30) as first:
            answer = first.post("/login", data={"name": "demo", "password": password,
                                                "csrf_token": _csrf(first), "next": "/"})
            assert answer.status_code == 303
            cookies = first.cookies
        served: dict[int, list[int]] = {pid: [] for pid in web}
        browsers = [httpx.Client(base_url=url, timeout=30, cookies=cookies) for _ in range(30)]
        try:
            for browser in browsers:  # a connection each: the processes take them as they come
                page = browser.get("/")
                served[_serving(page, port, web)].append(page.status_code)
        finally:
            for browser in browsers:
                browser.close()
        # both answered, and never sent the browser back to the login: each reads the other's cookie
        assert all(served.values()) and {s for codes in served.values() for s in codes} == {200}

        tried: dict[int, list[int]] = {pid: [] for pid in web}
        for _ in range(40):
            with httpx.Client(base_url=url, timeout=30) as guesser:
                answer = guesser.post("/login", data={"name": "demo", "password": "wrong guess",
                                                      "csrf_token": _csrf(guesser)})
                tried[_serving(answer, port, web)].append(answer.status_code)
            if all(len(codes) >= 3 for codes in tried.values()):
                break
        for codes in tried.values():  # each process allows its half of the 4 failures, then refuses
            assert codes[:3] == [401, 401, 429], tried
    finally:
        serve.send_signal(signal.SIGTERM)
        serve.communicate(timeout=60)  # and closes its stdout
        log.close()
    assert serve.returncode == 0, (tmp_path / "serve.err").read_text()[-2000:]
    for pid in web:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        raise AssertionError(f"web process {pid} outlived serve")
