"""Reading a large PX4 ULog: propwatch's reader against pyulog, time and peak memory.

    python bench/ulog_read.py [--times N...] [--runs R] [--also DIR]

The log is ../shared/realdata/ulog/13.ulg with its data messages repeated N times (each repeat's
timestamps moved past the previous one's end), written to bench/out/. Each reader runs in a fresh
process (interpreter start and imports included), reading the topics propwatch reads: ``read_ulog``
(the whole FlightLog) and pyulog's ``ULog`` with the same topic filter. Peak memory is each process's
VmHWM. ``--also DIR`` adds ``read_ulog`` of another checkout (say an older commit's ``git worktree``).
The readers alternate run by run; medians of R. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import statistics
import struct
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT.parent / "shared" / "realdata" / "ulog" / "13.ulg"

OURS = """
import sys
from app.logs.ulog import read_ulog
read_ulog(sys.argv[1])
"""
PYULOG = """
import sys
import pyulog
from app.logs.ulog import TOPICS
pyulog.ULog(sys.argv[1], message_name_filter_list=list(TOPICS))
"""


def _messages(raw: bytes) -> list[tuple[int, int, int]]:
    """(offset, payload size, type) of every message after the 16-byte header."""
    pos, out = 16, []
    while pos + 3 <= len(raw):
        size, kind = struct.unpack_from("<HB", raw, pos)
        if pos + 3 + size > len(raw):
            break
        out.append((pos, size, kind))
        pos += 3 + size
    return out


def repeated(raw: bytes, times: int) -> bytes:
    """The log with its data messages ``times`` times over. Every PX4 topic starts with its uint64
    timestamp, so each repeat moves it by the span of the original's data."""
    messages = _messages(raw)
    data = [(p, s) for p, s, k in messages if k == ord("D")]
    stamps = [struct.unpack_from("<Q", raw, p + 5)[0] for p, _ in data]
    span = max(stamps) - min(stamps) + 1000
    parts = [raw[:16]] + [raw[p:p + 3 + s] for p, s, k in messages if k != ord("D")]
    for i in range(times):
        for p, s in data:
            message = bytearray(raw[p:p + 3 + s])
            stamp = struct.unpack_from("<Q", message, 5)[0]
            struct.pack_into("<Q", message, 5, stamp + i * span)
            parts.append(bytes(message))
    return b"".join(parts)


def _run(code: str, path: Path, cwd: Path = ROOT) -> tuple[float, float]:
    """Seconds and peak MB of one fresh process."""
    started = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", code + "\nprint(open('/proc/self/status').read())",
                             str(path.resolve())], cwd=cwd, stdout=subprocess.PIPE, text=True)
    out, _ = proc.communicate()
    seconds = time.perf_counter() - started
    if proc.returncode:
        raise SystemExit(f"reader failed on {path}")
    peak_kb = next(int(line.split()[1]) for line in out.splitlines() if line.startswith("VmHWM:"))
    return seconds, peak_kb / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--times", type=int, nargs="+", default=[30])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--also", type=Path, default=None, metavar="DIR")
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    readers = [("propwatch read_ulog", OURS, ROOT), ("pyulog ULog()", PYULOG, ROOT)]
    if args.also is not None:
        readers.append((f"read_ulog of {args.also}", OURS, args.also.resolve()))
    print("| log MB | " + " | ".join(f"{name}, s | peak MB" for name, _, _ in readers) + " |")
    print("|---:|" + "---:|---:|" * len(readers))
    raw = SOURCE.read_bytes()
    out = ROOT / "bench" / "out"
    out.mkdir(exist_ok=True)
    for times in args.times:
        path = out / f"13x{times}.ulg"
        path.write_bytes(repeated(raw, times))
        runs: list[list[tuple[float, float]]] = [[] for _ in readers]
        for _ in range(args.runs):
            for (_, code, cwd), kept in zip(readers, runs, strict=True):
                kept.append(_run(code, path, cwd))
        cells = []
        for kept in runs:
            seconds, mb = (statistics.median(v) for v in zip(*kept, strict=True))
            cells.append(f"{seconds:.2f} | {mb:.0f}")
        print(f"| {path.stat().st_size / 1e6:.1f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
