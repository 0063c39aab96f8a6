"""Peak memory of building a baseline from N logs: all read first (as the web process once did), or
read one at a time (``read_baseline``, as a worker does now). Each build runs in a fresh process, the
two kinds alternating; peak is that process's VmHWM (reset at exec, unlike ``ru_maxrss``).

    python bench/baseline_memory.py [--flights 3] [--minutes 24] [--runs 2]

The logs are simulated 400 Hz flights (24 min: about 100 MB each). Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from functools import partial
from pathlib import Path


def _child(kind: str, folder: Path) -> None:
    from app.analysis.pipeline import build_baseline, read_baseline
    from app.logs import read_log

    paths = sorted(folder.glob("*.bin"))
    if kind == "all":
        build_baseline([read_log(p) for p in paths])
    else:
        read_baseline([partial(read_log, p) for p in paths])
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            print(int(line.split()[1]) / 1024)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--flights", type=int, default=3)
    parser.add_argument("--minutes", type=float, default=24.0)
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--child", nargs=2, metavar=("KIND", "DIR"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.child[0], Path(args.child[1]))
        return
    from app.sim.simulator import FlightOptions, simulate_flight

    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.flights):
            options = FlightOptions(duration_s=60 * args.minutes, seed=100 + k)
            simulate_flight(Path(tmp, f"flight{k}.bin"), options)
        size = sum(p.stat().st_size for p in Path(tmp).glob("*.bin")) / args.flights / 1e6
        peaks: dict[str, list[float]] = {"all": [], "one at a time": []}
        for _ in range(args.runs):
            for kind in peaks:
                out = subprocess.run([sys.executable, __file__, "--child", kind.split()[0], tmp], check=True,
                                     capture_output=True, text=True).stdout
                peaks[kind].append(float(out.split()[-1]))
    print(f"A baseline of {args.flights} simulated 400 Hz logs of {size:.1f} MB, built in a fresh process "
          f"{args.runs} times each way, alternating.\n")
    print("| logs read | peak MB (each run) | median | median / one log |\n|---|---|---:|---:|")
    for kind, taken in peaks.items():
        median = statistics.median(taken)
        print(f"| {kind} | {' / '.join(f'{p:.0f}' for p in taken)} | {median:.0f} | {median / size:.2f} |")


if __name__ == "__main__":
    main()
