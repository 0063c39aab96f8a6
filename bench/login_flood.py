"""What a flood of wrong passwords does to everyone else: `propwatch serve` in a subprocess, a guesser
posting wrong passwords from T threads for S seconds, and meanwhile the latency of /healthz and of the
login page, against the same measured before the flood.

    python bench/login_flood.py [--threads 16] [--seconds 10] [--port 8765]

The server runs with the environment it is given: PROPWATCH_LOGIN_FAILURES_PER_ADDRESS=1000000 lifts
the address limit to see the password-check slots alone. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
from served import wait_healthy

CSRF = re.compile(r'name="csrf_token" value="([^"]+)"')


def _latencies(url: str, path: str, until: float, every_s: float = 0.1) -> list[float]:
    out = []
    with httpx.Client(base_url=url, timeout=30) as client:
        while time.monotonic() < until:
            start = time.perf_counter()
            client.get(path)
            out.append(time.perf_counter() - start)
            time.sleep(every_s)
    return out


def _guess(url: str, until: float, answers: list[int]) -> None:
    with httpx.Client(base_url=url, timeout=60) as client:
        n = 0
        while time.monotonic() < until:
            token = CSRF.search(client.get("/login").text)
            assert token is not None
            answer = client.post("/login", data={"name": "crew", "password": f"guess {n}",
                                                 "csrf_token": token.group(1), "next": "/"})
            answers.append(answer.status_code)
            n += 1


def _row(label: str, values: list[float]) -> str:
    ms = sorted(v * 1000 for v in values)
    p90 = ms[min(len(ms) - 1, int(0.9 * len(ms)))]
    return f"| {label} | {len(ms)} | {statistics.median(ms):.1f} | {p90:.1f} | {ms[-1]:.1f} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--threads", type=int, default=16)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--port", type=int, default=8765)
    args = parser.parse_args()
    settings = [f"{k}={v}" for k, v in sorted(os.environ.items()) if k.startswith("PROPWATCH_LOGIN_")]
    print("```sh\n" + " ".join([*settings, os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    url = f"http://127.0.0.1:{args.port}"
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "PROPWATCH_DATA_DIR": str(Path(tmp) / "data"), "PROPWATCH_SECRET_KEY": "b" * 40}
        cli = [sys.executable, "-m", "app.cli"]
        subprocess.run([*cli, "migrate"], env=env, check=True, capture_output=True)
        subprocess.run([*cli, "user", "create", "crew", "--role", "viewer", "--password-stdin"], env=env,
                       input="a long enough password\n", text=True, check=True, capture_output=True)
        serve = subprocess.Popen([*cli, "serve", "--port", str(args.port), "--workers", "0"], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            wait_healthy(url)
            quiet = {p: _latencies(url, p, time.monotonic() + 3) for p in ("/healthz", "/login")}
            until = time.monotonic() + args.seconds
            answers: list[int] = []
            guessers = [threading.Thread(target=_guess, args=(url, until, answers))
                        for _ in range(args.threads)]
            for thread in guessers:
                thread.start()
            time.sleep(0.5)  # the flood under way
            during: dict[str, list[float]] = {}
            probes = [threading.Thread(target=lambda p=p: during.__setitem__(p, _latencies(url, p, until)))
                      for p in ("/healthz", "/login")]
            for thread in probes:
                thread.start()
            for thread in probes + guessers:
                thread.join()
        finally:
            serve.terminate()
            serve.wait(timeout=30)
    limit = os.environ.get("PROPWATCH_LOGIN_FAILURES_PER_ADDRESS", "default")
    print(f"{args.threads} guessing threads for {args.seconds:g} s; address limit {limit}: "
          f"{answers.count(401)} passwords checked and wrong (401), {answers.count(429)} refused (429), "
          f"{len(answers) - answers.count(401) - answers.count(429)} other.\n")
    print("| request | n | median ms | p90 ms | max ms |\n|---|---:|---:|---:|---:|")
    for path in ("/healthz", "/login"):
        print(_row(f"{path}, before the flood", quiet[path]))
        print(_row(f"{path}, during it", during[path]))


if __name__ == "__main__":
    main()
