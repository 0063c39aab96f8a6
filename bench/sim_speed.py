"""How fast `propwatch simulate` writes logs: median of several runs, in-process and as a whole process.

    .venv/bin/python bench/sim_speed.py [--runs N] [--minutes M]

Prints a Markdown table (for docs/benchmarks.md). In-process times call ``simulate_flight`` after one
warm-up run; whole-process times run ``python -m app.cli simulate`` and include the interpreter start and
the imports. Nothing here is asserted: machines differ.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from app.sim.simulator import FlightOptions, simulate_flight


def _cases(minutes: float) -> list[tuple[str, FlightOptions, list[str]]]:
    """(label, in-process options, the same as command-line arguments)."""
    d = minutes * 60
    return [
        ("IMU 400 Hz", FlightOptions(duration_s=d), []),
        ("IMU 400 Hz + batch sampler", FlightOptions(duration_s=d, batch=True), ["--batch"]),
        ("IMU 25 Hz", FlightOptions(duration_s=d, imu_rate_hz=25), ["--imu-rate", "25"]),
        ("IMU 400 Hz, octo", FlightOptions(duration_s=d, frame="octo"), ["--frame", "octo"]),
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--minutes", type=float, default=10.0)
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "flight.bin"
        for label, options, extra in _cases(args.minutes):
            summary = simulate_flight(out, options)  # warm-up: page cache, lazy imports
            inside = []
            for _ in range(args.runs):
                started = time.perf_counter()
                simulate_flight(out, options)
                inside.append(time.perf_counter() - started)
            command = [sys.executable, "-m", "app.cli", "simulate", str(out), "--duration",
                       str(args.minutes * 60), *extra]
            whole = []
            for _ in range(args.runs):
                started = time.perf_counter()
                subprocess.run(command, check=True, capture_output=True)
                whole.append(time.perf_counter() - started)
            size_mb = summary.size_bytes / 1e6
            median = statistics.median(inside)
            rows.append(f"| {label} | {size_mb:.1f} | {summary.messages} | {median:.2f} | "
                        f"{statistics.median(whole):.2f} | {size_mb / median:.0f} |")
    print(f"{args.minutes:g}-minute flight, median of {args.runs} runs (Python {sys.version.split()[0]})\n")
    print("| case | log MB | messages | in-process s | whole process s | MB/s in-process |")
    print("|---|---:|---:|---:|---:|---:|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
