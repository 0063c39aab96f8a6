"""Time of the analysis after reading: a 10-minute simulated hover at 400 Hz, 3 axes, every segment.

    python bench/analysis_speed.py [--runs N]

Writes two simulated flights (healthy baseline, 8 g*mm imbalance) to a temporary folder, reads them,
then times ``build_baseline`` and ``analyze_flight`` in-process. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from app.analysis.pipeline import analyze_flight, build_baseline
from app.logs import read_log
from app.sim.simulator import FlightOptions, simulate_flight


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        healthy, damaged = Path(tmp, "healthy.bin"), Path(tmp, "damaged.bin")
        simulate_flight(healthy, FlightOptions(duration_s=660.0, seed=1))
        simulate_flight(damaged, FlightOptions(duration_s=660.0, seed=2, imbalance_gmm=8.0))
        base_log, flight_log = read_log(healthy), read_log(damaged)
    build_s, analyze_s = [], []
    for _ in range(args.runs):
        for stream in (*base_log.accel, *flight_log.accel):  # as a freshly read log: no rate known yet
            stream.__dict__.pop("rate_hz", None)
        started = time.perf_counter()
        baseline = build_baseline([base_log])
        built = time.perf_counter()
        result = analyze_flight(flight_log, baseline)
        analyze_s.append(time.perf_counter() - built)
        build_s.append(built - started)
    segments = next(iter(result.axes.values())).segments
    hover_s = sum(w.duration_s for w in result.windows)
    print(f"hover {hover_s:.0f} s, {result.stream}, {segments} segments x 3 axes, "
          f"{baseline.config.sdp.image_px} px images; median of {args.runs} runs")
    print()
    print("| step | seconds |")
    print("|---|---:|")
    print(f"| build_baseline (hover windows, segments, leave-one-out) | {statistics.median(build_s):.3f} |")
    print(f"| analyze_flight (hover windows, segments, scores) | {statistics.median(analyze_s):.3f} |")


if __name__ == "__main__":
    main()
