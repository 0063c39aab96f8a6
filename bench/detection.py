"""Detection quality of the SDP method on the labelled real flights (realdata/propcut).

    python bench/detection.py [--realdata ../shared/realdata]

Baseline from good_prop_hover_1; every other propcut flight scored. For each normalization, segment
length and image size: the per-axis median similarity of every flight (like the paper's Table 3), the
segment-level ROC AUC of "cut" against "healthy" (good_prop_hover_2's segments) per axis, and the
verdict of every flight. Prints Markdown.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np

from app.analysis.pipeline import AnalysisConfig, Baseline, analyze_flight, build_baseline
from app.analysis.sdp import SdpParams
from app.analysis.segments import AXES
from app.logs import FlightLog, read_log

HEALTHY_BASE = "good_prop_hover_1.BIN"
HEALTHY_TEST = "good_prop_hover_2.BIN"
CUT = ["5_mm_cut_hover_1.BIN", "10_mm_cut_hover_1.BIN", "20_mm_cut_hover_1.BIN", "25_mm_cut_hover_1.BIN"]


def segment_scores(log: FlightLog, baseline: Baseline) -> dict[str, list[float]]:
    """Similarity of every hover segment of ``log`` to the baseline, per axis, as the pipeline scores it."""
    result = analyze_flight(log, baseline)
    return {axis: list(result.axes[axis].segment_similarities) if result.axes else [] for axis in AXES}


def auc(negatives: list[float], positives: list[float]) -> float:
    """P(a cut segment scores lower than a healthy one): 1 separates perfectly, 0.5 is chance."""
    neg, pos = np.asarray(negatives), np.asarray(positives)
    if not neg.size or not pos.size:
        return float("nan")
    less = (pos[:, None] < neg[None, :]).mean()
    ties = (pos[:, None] == neg[None, :]).mean()
    return float(less + 0.5 * ties)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = Path(__file__).resolve().parents[2] / "shared" / "realdata"
    parser.add_argument("--realdata", type=Path, default=default)
    args = parser.parse_args()
    logs = {name: read_log(args.realdata / "propcut" / name) for name in [HEALTHY_BASE, HEALTHY_TEST, *CUT]}
    print("| mode | segment s | image px | thresholds x/y/z | AUC x/y/z | " + " | ".join(
        n.replace("_hover_1.BIN", "").replace("_hover_2.BIN", "") for n in [HEALTHY_TEST, *CUT]) + " |")
    print("|---" * (5 + 1 + len(CUT)) + "|")
    for mode, segment_s, px in itertools.product(("baseline", "paper"), (4.0, 8.0, 12.0), (32, 64)):
        cfg = AnalysisConfig(mode=mode, segment_s=segment_s, sdp=SdpParams(image_px=px))
        baseline = build_baseline([logs[HEALTHY_BASE]], cfg)
        healthy = segment_scores(logs[HEALTHY_TEST], baseline)
        cut = [segment_scores(logs[n], baseline) for n in CUT]
        aucs = "/".join(f"{auc(healthy[a], [s for c in cut for s in c[a]]):.2f}" for a in AXES)
        thresholds = "/".join(f"{baseline.axes[a].threshold:.2f}" for a in AXES)
        cells = []
        for name in [HEALTHY_TEST, *CUT]:
            result = analyze_flight(logs[name], baseline)
            sims = "/".join(f"{result.axes[a].similarity:.2f}" for a in AXES) if result.axes else "-"
            cells.append(f"{sims} **{result.verdict}**")
        print(f"| {mode} | {segment_s:g} | {px} | {thresholds} | {aucs} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
