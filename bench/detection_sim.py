"""Detection quality of the SDP method on simulated flights: imbalance severity against sample rate.

    python bench/detection_sim.py [--duration S] [--out DIR]

One airframe. The baseline is built from two healthy flights; two more healthy flights and one flight
per imbalance (g*mm on rotor 1) are scored. Accelerometer sources: the IMU message at 25 and 400 Hz,
and the batch sampler (ISBD, about 2 kHz, 0.5 s batches, so 0.5 s segments). For each normalization:
per-axis median similarity and verdict of every flight, and the segment-level ROC AUC of each
imbalance against the healthy test flights on z. Prints Markdown.
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import replace
from pathlib import Path

from detection import auc, segment_scores  # bench/ is this script's folder

from app.analysis.pipeline import AnalysisConfig, analyze_flight, build_baseline
from app.analysis.segments import AXES
from app.logs import FlightLog, read_log
from app.sim.simulator import FlightOptions, simulate_flight

IMBALANCES_GMM = (2.0, 5.0, 10.0, 20.0)
SOURCES = (("IMU 25 Hz", 25, False, 8.0), ("IMU 400 Hz", 400, False, 4.0), ("ISBD", 400, True, 0.5))


def _flight(folder: Path, name: str, options: FlightOptions) -> FlightLog:
    path = folder / f"{name}.bin"
    simulate_flight(path, options)
    return read_log(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--out", type=Path, help="keep the simulated logs here (default: a temporary folder)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for label, rate, batch, segment_s in SOURCES:
            base = FlightOptions(duration_s=args.duration, imu_rate_hz=rate, batch=batch)
            healthy_base = [_flight(folder, f"{rate}{batch}_base{s}", replace(base, seed=s)) for s in (1, 2)]
            healthy_test = [_flight(folder, f"{rate}{batch}_ok{s}", replace(base, seed=s)) for s in (3, 4)]
            damaged = [_flight(folder, f"{rate}{batch}_u{u:g}", replace(base, seed=10 + i, imbalance_gmm=u))
                       for i, u in enumerate(IMBALANCES_GMM)]
            print(f"\n### {label}, {segment_s:g} s segments\n")
            print("| mode | healthy 3 | healthy 4 | " + " | ".join(f"{u:g} g*mm" for u in IMBALANCES_GMM)
                  + " | z AUC per imbalance |")
            print("|---" * (4 + len(IMBALANCES_GMM)) + "|")
            for mode in ("baseline", "paper"):
                cfg = AnalysisConfig(mode=mode, segment_s=segment_s)
                baseline = build_baseline(healthy_base, cfg)
                cells = []
                for log in healthy_test + damaged:
                    result = analyze_flight(log, baseline)
                    sims = "/".join(f"{result.axes[a].similarity:.2f}" for a in AXES) if result.axes else "-"
                    cells.append(f"{sims} **{result.verdict}**")
                negatives = [s for log in healthy_test for s in segment_scores(log, baseline)["z"]]
                aucs = "/".join(f"{auc(negatives, segment_scores(log, baseline)['z']):.2f}"
                                for log in damaged)
                print(f"| {mode} | " + " | ".join(cells) + f" | {aucs} |")


if __name__ == "__main__":
    main()
