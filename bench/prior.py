"""The between-flight prior (app/analysis/prior.py): how much healthy flights of one airframe differ.

    python bench/prior.py [--realdata ../shared/realdata] [--sim N] [--sim-dir DIR]

For every airframe with two or more healthy flights, every ordered pair (baseline flight, scored flight):
the scored flight's median similarity against the baseline's healthy mean, less what the flight's own
group spread explains (the same leave-one-flight-out estimate a baseline of several flights makes).
Per airframe and axis: the between-flight std in similarity units, and as a multiple of the baseline's
within-flight group std. The prior is their root mean square over airframes, each airframe weighing the
same. Halves of a single flight are shown, not pooled: they hold no between-flight variation.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
from labelled import Airframe, real_airframes, seed_list, sim_fleets

from app.analysis.baseline import MEDIAN_SPREAD
from app.analysis.pipeline import AnalysisConfig, analyze_flight, build_baseline
from app.analysis.segments import AXES
from app.errors import AnalysisError

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"


def excess(frame: Airframe, cfg: AnalysisConfig) -> dict[str, tuple[list[float], list[float]]]:
    """Per axis: each pair's squared excess (similarity units) and the same over the within std squared."""
    out: dict[str, tuple[list[float], list[float]]] = {a: ([], []) for a in AXES}
    for base_name, base_log in frame.healthy.items():
        try:
            engine = build_baseline([base_log], cfg)
        except AnalysisError:
            continue
        for name, log in frame.healthy.items():
            if name == base_name:
                continue
            result = analyze_flight(log, engine)
            for axis, score in result.axes.items():
                ref = engine.axes[axis]
                within = MEDIAN_SPREAD * ref.healthy_std / math.sqrt(score.segments / engine.group_size)
                e = (ref.healthy_mean - score.similarity) ** 2 - within**2
                out[axis][0].append(e)
                out[axis][1].append(e / ref.healthy_std**2)
    return out


def _rms(values: list[float]) -> float:
    return math.sqrt(max(float(np.mean(values)), 0.0)) if values else math.nan


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--realdata", type=Path, default=REALDATA)
    parser.add_argument("--sim", type=int, default=5, help="simulated healthy flights per quad (default 5)")
    parser.add_argument("--sim-dir", type=Path, help="keep (and reuse) the simulated logs here")
    parser.add_argument("--sim-seeds", default="7", help="simulated fleets, e.g. 1-6 (default 7)")
    parser.add_argument("--max-tilt-deg", type=float, help="another tilt limit of the hover rules")
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    cfg = AnalysisConfig()
    if args.max_tilt_deg is not None:
        cfg = replace(cfg, hover=replace(cfg.hover, max_tilt_deg=args.max_tilt_deg))
    frames = real_airframes(args.realdata)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.sim_dir or Path(tmp)
        if args.sim:
            frames += sim_fleets(args.sim, seed_list(args.sim_seeds), folder)
    print("| airframe | healthy flights | pairs | between std x/y/z | as x within std x/y/z | pooled |")
    print("|---|---|---|---|---|---|")
    pooled_abs: dict[str, list[float]] = {a: [] for a in AXES}
    pooled_rel: dict[str, list[float]] = {a: [] for a in AXES}
    for frame in frames:
        if len(frame.healthy) < 2:
            continue
        per_axis = excess(frame, cfg)
        pairs = len(per_axis["z"][0])
        absolute = [_rms(per_axis[a][0]) for a in AXES]
        relative = [_rms(per_axis[a][1]) for a in AXES]
        if not frame.halves:
            for a, v, r in zip(AXES, absolute, relative, strict=True):
                pooled_abs[a].append(v**2)
                pooled_rel[a].append(r**2)
        label = frame.name + (" (halves of one flight)" if frame.halves else "")
        print(f"| {label} | {len(frame.healthy)} | {pairs} "
              f"| {'/'.join(f'{v:.3f}' for v in absolute)} | {'/'.join(f'{v:.2f}' for v in relative)} "
              f"| {'no' if frame.halves else 'yes'} |")
    largest = [math.sqrt(max(pooled_abs[a])) if pooled_abs[a] else math.nan for a in AXES]
    prior = [_rms(pooled_abs[a]) for a in AXES]
    ratio = [_rms(pooled_rel[a]) for a in AXES]
    print("\nPrior (RMS over the pooled airframes): between std x/y/z "
          f"{'/'.join(f'{v:.3f}' for v in prior)}; "
          f"as a multiple of the within std {'/'.join(f'{v:.2f}' for v in ratio)}; the largest "
          f"airframe's between std x/y/z {'/'.join(f'{v:.3f}' for v in largest)}")


if __name__ == "__main__":
    main()
