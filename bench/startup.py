"""Whole-process time of `propwatch inspect` on small real logs, against pymavlink (DataFlash) and pyulog
(.ulg) reading the same file in a process of their own.

    python bench/startup.py [LOG...] [--runs N]

Without LOG: a 2.1 MB DataFlash log and two .ulg of ../shared/realdata. Every run is a fresh process,
timed from start to exit (interpreter start and imports included); the two commands alternate run by run;
medians of N. Prints Markdown. app/ is compiled to bytecode first, as an installed copy is (pip compiles
at install, the image at build): with PYTHONDONTWRITEBYTECODE set, as on the CI machines, every run would
otherwise compile propwatch's modules again while pymavlink and pyulog load theirs compiled.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REALDATA = ROOT.parent / "shared" / "realdata"
DEFAULT_LOGS = [REALDATA / "propcut" / "10_mm_cut_hover_1.BIN", REALDATA / "ulog" / "13.ulg",
                REALDATA / "ulog" / "sample_log_small.ulg"]
TYPES = "IMU,ACC,ISBH,ISBD,MODE,CTUN,XKF1,GPS,ATT,RCOU,VIBE,PARM,MSG,VER,EV,ARM"  # what propwatch reads

PYMAVLINK = """
import sys
from pymavlink import DFReader
reader = DFReader.DFReader_binary(sys.argv[1], zero_time_base=False)
while reader.recv_match(type=sys.argv[2].split(",")) is not None:
    pass
"""
PYULOG = """
import sys
from pyulog import ULog
ULog(sys.argv[1])
"""


def _seconds(commands: list[list[str]], runs: int) -> list[float]:
    times: list[list[float]] = [[] for _ in commands]
    for _ in range(runs):
        for command, kept in zip(commands, times, strict=True):
            started = time.perf_counter()
            subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           cwd=ROOT)
            kept.append(time.perf_counter() - started)
    return [statistics.median(t) for t in times]


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("logs", nargs="*", type=Path)
    parser.add_argument("--runs", type=int, default=9)
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    print("| log | MB | propwatch inspect, s | other reader | its whole process, s | ratio |")
    print("|---|---:|---:|---|---:|---:|")
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "app")], check=True)
    for log in args.logs or DEFAULT_LOGS:
        if log.suffix.lower() == ".ulg":
            name, other = "pyulog ULog()", [sys.executable, "-c", PYULOG, str(log)]
        else:
            name, other = "pymavlink recv_match", [sys.executable, "-c", PYMAVLINK, str(log), TYPES]
        ours, theirs = _seconds([[sys.executable, "-m", "app.cli", "inspect", str(log)], other], args.runs)
        print(f"| {log.name} | {log.stat().st_size / 1e6:.1f} | {ours:.3f} | {name} | {theirs:.3f} | "
              f"{theirs / ours:.2f}× |")
    # the floor under every row: the interpreter alone, and with numpy imported
    floor = [[sys.executable, "-c", "pass"], [sys.executable, "-c", "import numpy"]]
    bare, numpy = _seconds(floor, args.runs)
    print(f"\nA process that does nothing: {bare:.3f} s; one that imports numpy: {numpy:.3f} s.")


if __name__ == "__main__":
    main()
