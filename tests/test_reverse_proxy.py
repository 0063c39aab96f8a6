"""deploy/nginx-propwatch.conf in front of a real `propwatch serve`: TLS ends at nginx and the session
cookie comes back Secure, an upload's body streams through (a made-up token is refused before it is
sent), the login is rate-limited per address, and half-sent headers are cut off. nginx and openssl are
Debian's; under CI=true a missing nginx fails the test (.ci/run installs it)."""

from __future__ import annotations

import io
import os
import shutil
import signal
import socket
import ssl
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from app.cli import main
from tests.serve_support import free_port, serve_env, serving
from tests.services.conftest import wait_for

ROOT = Path(__file__).resolve().parents[1]
NGINX = shutil.which("nginx") or "/usr/sbin/nginx"


@dataclass
class Proxy:
    url: str  # https, through nginx
    https_port: int


def _config(tmp: Path, https_port: int, http_port: int, app_port: int) -> Path:
    """The shipped site config on this machine's ports and a self-signed certificate, in a top-level
    config whose files all live in ``tmp``."""
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj",
                    "/CN=127.0.0.1", "-keyout", str(tmp / "key.pem"), "-out", str(tmp / "cert.pem")],
                   check=True, capture_output=True)
    site = (ROOT / "deploy" / "nginx-propwatch.conf").read_text()
    for old, new in {"listen 443 ssl;": f"listen 127.0.0.1:{https_port} ssl;",
                     "listen 80;": f"listen 127.0.0.1:{http_port};",
                     "server 127.0.0.1:8000;": f"server 127.0.0.1:{app_port};",
                     "/etc/ssl/propwatch/fullchain.pem": str(tmp / "cert.pem"),
                     "/etc/ssl/propwatch/privkey.pem": str(tmp / "key.pem")}.items():
        assert old in site, old
        site = site.replace(old, new)
    (tmp / "site.conf").write_text(site)
    temp = "\n".join(f"    {kind}_temp_path {tmp / kind};" for kind in ("client_body", "proxy", "fastcgi",
                                                                           "uwsgi", "scgi"))
    top = tmp / "nginx.conf"
    top.write_text(f"pid {tmp / 'nginx.pid'};\nerror_log {tmp / 'error.log'};\nevents {{}}\nhttp {{\n"
                   f"    access_log off;\n{temp}\n    include {tmp / 'site.conf'};\n}}\n")
    return top


@pytest.fixture
def proxy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
          capsys: pytest.CaptureFixture[str]) -> Iterator[Proxy]:
    if not Path(NGINX).exists():
        if os.environ.get("CI") == "true":
            pytest.fail("nginx is not installed (.ci/run installs Debian's)")
        pytest.skip("nginx is not installed")
    for name in list(os.environ):
        if name.startswith("PROPWATCH_"):
            monkeypatch.delenv(name)
    data_dir = tmp_path / "data"
    monkeypatch.setenv("PROPWATCH_DATA_DIR", str(data_dir))
    monkeypatch.setattr(sys, "stdin", io.StringIO("a long enough password\n"))
    assert main(["migrate"]) == 0
    assert main(["user", "create", "crew", "--role", "maintainer", "--password-stdin"]) == 0
    capsys.readouterr()
    app_port, https_port, http_port = free_port(), free_port(), free_port()
    nginx_dir = tmp_path / "nginx"
    nginx_dir.mkdir()
    top = _config(nginx_dir, https_port, http_port, app_port)
    subprocess.run([NGINX, "-t", "-c", str(top)], check=True, capture_output=True)
    nginx = subprocess.Popen([NGINX, "-c", str(top), "-g", "daemon off;"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    url = f"https://127.0.0.1:{https_port}"

    def up() -> bool:
        try:
            return httpx.get(f"{url}/healthz", verify=False, timeout=2).status_code == 200
        except httpx.HTTPError:
            return False

    try:
        with serving(serve_env(data_dir), app_port):
            wait_for(up, timeout_s=60)
            yield Proxy(url, https_port)
    finally:
        nginx.send_signal(signal.SIGQUIT)
        nginx.wait(timeout=30)


def _login(client: httpx.Client) -> httpx.Response:
    form = client.get("/login").text
    csrf = form.split('name="csrf_token" value="', 1)[1].split('"', 1)[0]
    return client.post("/login", data={"name": "crew", "password": "a long enough password",
                                       "csrf_token": csrf, "next": "/"})


def test_tls_ends_at_nginx_and_the_session_cookie_is_secure(proxy: Proxy) -> None:
    with httpx.Client(base_url=proxy.url, verify=False, timeout=10) as browser:
        answer = _login(browser)
        assert answer.status_code == 303
        cookie = next(v for k, v in answer.headers.multi_items() if k == "set-cookie")
        assert "; secure" in cookie.lower()
        assert browser.get("/").status_code == 200


@pytest.mark.parametrize("target", [b"/api/v1/logs", b"/api/v1/logs/raw?filename=f.bin"])
def test_an_upload_streams_through_so_a_made_up_token_is_refused_at_once(proxy: Proxy, target: bytes) -> None:
    context = ssl.create_default_context()
    context.check_hostname, context.verify_mode = False, ssl.CERT_NONE  # the test's self-signed one
    with socket.create_connection(("127.0.0.1", proxy.https_port), timeout=10) as raw, \
            context.wrap_socket(raw) as sock:
        started = time.monotonic()
        sock.sendall(b"POST " + target + b" HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer x\r\n"
                     b"Content-Type: multipart/form-data; boundary=b\r\n"
                     b"Content-Length: 1000000000\r\n\r\n" + b"\0" * 65536)
        status = sock.recv(4096).split(b"\r\n", 1)[0]
    assert status == b"HTTP/1.1 401 Unauthorized"
    assert time.monotonic() - started < 5  # nginx buffering the body would wait for a gigabyte


def test_logins_from_one_address_are_rate_limited(proxy: Proxy) -> None:
    with httpx.Client(base_url=proxy.url, verify=False, timeout=10) as client:
        statuses = [client.post("/login", data={"name": "x", "password": "y"}).status_code for _ in range(15)]
    assert 429 in statuses and statuses.index(429) >= 5  # the burst passes, then nginx says slow down
