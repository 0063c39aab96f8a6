"""Read speed and peak memory of propwatch's DataFlash reader against pymavlink, side by side.

    python bench/read_speed.py [LOG.bin] [--repeat N]

Without LOG, writes a vibration-rate log (bench/make_vibration_log.py) to bench/out/. Each reader runs
in its own fresh process, timed whole (interpreter start and imports included), reading the messages
the analysis uses; the peak resident memory is that process's own. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
USED = [
    "IMU", "ACC", "ISBH", "ISBD", "MODE", "CTUN", "XKF1", "GPS", "ATT", "RCOU", "VIBE", "PARM", "MSG",
    "VER", "EV", "ARM",
]

OURS = """
import json, resource, sys, time
from app.logs import read_log
started = time.perf_counter()
log = read_log(sys.argv[1])
read_s = time.perf_counter() - started
samples = sum(len(a) for a in log.accel)
print(json.dumps({"samples": samples, "read_s": read_s,
                  "peak_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""

THEIRS = """
import json, resource, sys
from pymavlink import DFReader
reader = DFReader.DFReader_binary(sys.argv[1], zero_time_base=False)
count = 0
while reader.recv_match(type=sys.argv[2].split(",")) is not None:
    count += 1
print(json.dumps({"messages": count, "peak_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""


def _run(code: str, *args: str) -> tuple[float, dict[str, float]]:
    started = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", code, *args], check=True, capture_output=True, text=True, cwd=ROOT
    )
    return time.perf_counter() - started, json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log", nargs="?", type=Path)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    log = args.log
    if log is None:
        log = HERE / "out" / "vibration.bin"
        if not log.exists():
            log.parent.mkdir(parents=True, exist_ok=True)
            subprocess.run([sys.executable, str(HERE / "make_vibration_log.py"), str(log)], check=True)
    size_mb = log.stat().st_size / 1e6

    ours = [_run(OURS, str(log)) for _ in range(args.repeat)]
    theirs = [_run(THEIRS, str(log), ",".join(USED)) for _ in range(max(1, args.repeat // 2))]
    t_ours = statistics.median(t for t, _ in ours)
    t_theirs = statistics.median(t for t, _ in theirs)
    peak_ours = max(r["peak_kib"] for _, r in ours) * 1024 / 1e6
    peak_theirs = max(r["peak_kib"] for _, r in theirs) * 1024 / 1e6

    print(f"file: {log.name}, {size_mb:.1f} MB; accel samples read by propwatch: {ours[0][1]['samples']}; "
          f"messages pymavlink matched: {theirs[0][1]['messages']}")
    print()
    print("| reader | wall time (s, whole process) | MB/s | peak RSS (MB) | peak / file size |")
    print("|---|---|---|---|---|")
    for name, t, peak in (("propwatch read_log", t_ours, peak_ours), ("pymavlink recv_match", t_theirs,
                                                                       peak_theirs)):
        print(f"| {name} | {t:.3f} | {size_mb / t:.1f} | {peak:.0f} | {peak / size_mb:.2f} |")
    print()
    print(f"speed-up: {t_theirs / t_ours:.1f}x (median of {len(ours)} / {len(theirs)} runs)")
    read_s = statistics.median(r["read_s"] for _, r in ours)
    print(f"propwatch in-process read_log alone: {read_s:.3f} s ({size_mb / read_s:.0f} MB/s)")


if __name__ == "__main__":
    main()
