"""The vibration-line signal on every labelled airframe: how far healthy flights rise above each other's
spectrum, and how far damaged ones rise above the healthy ones'.

    python bench/rotor_lines.py [--realdata ../shared/realdata] [--sim N] [--sim-seeds 1-6] [--sim-dir D]

Each ordered pair (baseline of one healthy flight, other flight of the airframe), as the evaluation
forms them (bench/labelled.py: halves where an airframe has one healthy flight, and its damaged flights
against the whole healthy one); plus the CSV quad against itself with 1 kg of payload, healthy both, a
change of configuration a one-flight baseline does not know. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from labelled import Airframe, real_airframes, seed_list, sim_fleets

from app.analysis.features import extract
from app.analysis.pipeline import AnalysisConfig, cut_of
from app.analysis.rotors import LINE_DAMAGE_RATIO
from app.analysis.spectrum import Line, Spectrum, strongest_line
from app.logs import FlightLog, read_log

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"


def spectrum_of(log: FlightLog) -> Spectrum | None:
    features = extract(log, cut_of(AnalysisConfig()))
    return None if features.rotors is None else features.rotors.spectrum


def pairs(frame: Airframe) -> tuple[list[Line], list[Line]]:
    healthy = {name: spectrum_of(log) for name, log in frame.healthy.items()}
    damaged = {name: spectrum_of(log) for name, log in frame.damaged.items()}
    bases = healthy | {name: spectrum_of(log) for name, log in frame.whole.items()}
    h_lines, d_lines = [], []
    for base_name, base in bases.items():
        if base is None:
            continue
        others = [] if base_name in frame.whole else [
            (n, s, h_lines) for n, s in healthy.items() if n != base_name]
        for _, spec, into in others + [(n, s, d_lines) for n, s in damaged.items()]:
            line = None if spec is None else strongest_line(spec, base)
            if line is not None:
                into.append(line)
    return h_lines, d_lines


def _span(lines: list[Line]) -> str:
    if not lines:
        return "-"
    low, high = min(lines, key=lambda x: x.ratio), max(lines, key=lambda x: x.ratio)
    return f"{low.ratio:.2f}-{high.ratio:.2f} (largest at {high.freq_hz:.0f} Hz, {high.axis})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--realdata", type=Path, default=REALDATA)
    parser.add_argument("--sim", type=int, default=0, help="healthy and damaged flights per simulated fleet")
    parser.add_argument("--sim-seeds", default="7")
    parser.add_argument("--sim-dir", type=Path, default=None)
    args = parser.parse_args()
    frames = real_airframes(args.realdata)
    if args.sim:
        folder = args.sim_dir or Path(tempfile.mkdtemp(prefix="propwatch-sim-"))
        frames += sim_fleets(args.sim, seed_list(args.sim_seeds), folder)
    print(f"Line ratio: amplitude over the baseline's strongest within the tolerance; damage above "
          f"{LINE_DAMAGE_RATIO:g}.\n")
    print("| airframe | healthy pairs | healthy ratio | healthy above | damaged pairs | damaged ratio "
          "| damaged above |")
    print("|---|---|---|---|---|---|---|")
    totals = {"h": 0, "h_over": 0, "d": 0, "d_over": 0}
    for frame in frames:
        h, d = pairs(frame)
        h_over = sum(x.ratio > LINE_DAMAGE_RATIO for x in h)
        d_over = sum(x.ratio > LINE_DAMAGE_RATIO for x in d)
        totals = {"h": totals["h"] + len(h), "h_over": totals["h_over"] + h_over,
                  "d": totals["d"] + len(d), "d_over": totals["d_over"] + d_over}
        print(f"| {frame.name} | {len(h)} | {_span(h)} | {h_over} | {len(d)} | {_span(d)} | {d_over} |")
    print(f"| **total** | {totals['h']} | | {totals['h_over']} | {totals['d']} | | {totals['d_over']} |")
    csv = args.realdata / "csv"
    light = spectrum_of(read_log(csv / "quadcarbono_M1_Hnominal_corto_inertial.csv"))
    loaded = spectrum_of(read_log(csv / "quadcarbono_1000_M1_Hnominal_1000g_inertial.csv"))
    print("\nThe CSV quad with and without 1 kg of payload (both healthy):\n")
    for name, flight, base in (("without payload, baseline with", light, loaded),
                               ("with payload, baseline without", loaded, light)):
        line = strongest_line(flight, base) if flight and base else None
        print(f"- {name}: " + ("-" if line is None else
                               f"{line.ratio:.2f} at {line.freq_hz:.0f} Hz ({line.axis})"))


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
