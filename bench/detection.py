"""Detection quality of the SDP method on the labelled real flights (realdata/propcut).

    python bench/detection.py [--realdata ../shared/realdata]

1. The shipped defaults, like the paper's Table 3: baseline good_prop_hover_1, every other propcut flight
   scored; then the reverse direction, baseline good_prop_hover_2.
2. Sensitivity: mode x segment length x group length x image size, both baselines, one line per setting;
   then single segments scored alone and other between-flight floors.
3. Group-level ROC AUC per axis for the defaults, both baselines.
4. What centring removes: the spread of the hover segments' means against the vibration inside them.

The deviation d of a flight on an axis is (healthy_mean - similarity) / flight_std(groups): how many
healthy spreads it lies below the baseline's healthy mean; suspect is d > 2, fault d > 3 (k_suspect,
k_fault). Prints Markdown.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from app.analysis.hover import hover_windows
from app.analysis.pipeline import AnalysisConfig, Baseline, FlightResult, analyze_flight, build_baseline
from app.analysis.segments import AXES, cut_segments, segment_length
from app.errors import AnalysisError
from app.logs import FlightLog, read_log

HEALTHY = ("good_prop_hover_1.BIN", "good_prop_hover_2.BIN")
CUT = ("5_mm_cut_hover_1.BIN", "10_mm_cut_hover_1.BIN", "20_mm_cut_hover_1.BIN", "25_mm_cut_hover_1.BIN")
FLAGGED = ("suspect", "fault")
GRID_MODES = ("baseline", "paper")
GRID_SEGMENT_S = (1.0, 2.0, 4.0)
GRID_GROUP_S = (8.0, 16.0)
GRID_IMAGE_PX = (16, 20, 24)


def short(name: str) -> str:
    """good_prop_hover_1, 5_mm_cut, ...: the healthy ones keep their number."""
    stem = name.removesuffix(".BIN")
    return stem if stem.startswith("good") else stem.removesuffix("_hover_1")


def auc(negatives: list[float], positives: list[float]) -> float:
    """P(a positive (damaged) scores lower than a negative (healthy)): 1 separates perfectly, 0.5 is
    chance, below 0.5 the damaged ones look *more* like the baseline."""
    neg, pos = np.asarray(negatives), np.asarray(positives)
    if not neg.size or not pos.size:
        return float("nan")
    less = (pos[:, None] < neg[None, :]).mean()
    ties = (pos[:, None] == neg[None, :]).mean()
    return float(less + 0.5 * ties)


def deviation(result: FlightResult, baseline: Baseline, axis: str) -> float:
    """(healthy_mean - similarity) / flight_std(groups) on ``axis``; NaN when the flight was not scored."""
    if axis not in result.axes:
        return float("nan")
    score, ref = result.axes[axis], baseline.axes[axis]
    groups = score.segments / baseline.group_size
    return (ref.healthy_mean - score.similarity) / ref.flight_std(groups)


def fmt(value: float, digits: int = 2) -> str:
    return "-" if math.isnan(value) else f"{value:.{digits}f}"


def score_all(logs: dict[str, FlightLog], base: str, cfg: AnalysisConfig
              ) -> tuple[Baseline, dict[str, FlightResult]]:
    """Baseline from ``base``; every other flight scored against it."""
    baseline = build_baseline([logs[base]], cfg)
    return baseline, {name: analyze_flight(log, baseline) for name, log in logs.items() if name != base}


def defaults_table(logs: dict[str, FlightLog], base: str, note: str) -> None:
    baseline, results = score_all(logs, base, AnalysisConfig())
    first = baseline.axes["z"]
    print(f"\n##### Baseline {short(base)}{note}\n")
    print(f"{len(first.healthy)} baseline segments of {baseline.segment_samples} samples "
          f"({baseline.segment_samples / baseline.rate_hz:.2f} s at {baseline.rate_hz:.0f} Hz), "
          f"groups of {baseline.group_size}, {baseline.config.sdp.image_px} px images; "
          "held-out healthy mean / std per axis: "
          + ", ".join(f"{a} {baseline.axes[a].healthy_mean:.3f} / {baseline.axes[a].healthy_std:.3f}"
                      for a in AXES) + "\n")
    print("| flight | segments | similarity x/y/z | threshold x/y/z | suspect below x/y/z | d x/y/z "
          "| verdict |")
    print("|---|---|---|---|---|---|---|")
    for name, result in results.items():
        if not result.axes:
            print(f"| {short(name)} | - | - | - | - | - | **{result.verdict}** ({result.reason}) |")
            continue
        s = result.axes
        print(f"| {short(name)} | {s['z'].segments} "
              f"| {'/'.join(f'{s[a].similarity:.3f}' for a in AXES)} "
              f"| {'/'.join(f'{s[a].threshold:.3f}' for a in AXES)} "
              f"| {'/'.join(f'{s[a].suspect_below:.3f}' for a in AXES)} "
              f"| {'/'.join(fmt(deviation(result, baseline, a), 1) for a in AXES)} "
              f"| **{result.verdict}** |")


def _direction(logs: dict[str, FlightLog], base: str, other: str, cfg: AnalysisConfig
               ) -> tuple[list[str], bool, int | None]:
    """Cells of one baseline direction, whether it passes tests/analysis/test_propcut_verdicts.py (the
    other healthy flight is not a fault, and every cut flight is flagged with z below suspect), and the
    image size the baseline was built with."""
    try:
        baseline, results = score_all(logs, base, cfg)
    except AnalysisError as exc:  # a setting the baseline cannot be built with is a row, not a crash
        return [f"error: {exc}", "-", "-", "-"], False, None
    healthy = results[other]
    cut_d = [deviation(results[c], baseline, "z") for c in CUT]
    lowest = min((d for d in cut_d if not math.isnan(d)), default=float("nan"))
    flagged = sum(results[c].verdict in FLAGGED for c in CUT)
    z = [results[c].axes.get("z") for c in CUT]
    z_below = all(s is not None and s.similarity < s.suspect_below for s in z)
    passes = healthy.verdict in ("healthy", "suspect") and flagged == len(CUT) and z_below
    d_healthy = deviation(healthy, baseline, "z")
    return ([fmt(d_healthy, 1), fmt(lowest, 1), f"{flagged}/{len(CUT)}", healthy.verdict], passes,
            baseline.config.sdp.image_px)


def _px_cell(cfg: AnalysisConfig, px1: int | None, px2: int | None) -> str:
    """The image size both directions used; "auto" when it came from dots_per_pixel."""
    sizes = "/".join(dict.fromkeys(str(p) for p in (px1, px2) if p is not None)) or "-"
    return sizes if cfg.dots_per_pixel is None else f"{sizes} (auto)"


def centring_table(logs: dict[str, FlightLog]) -> None:
    """What centring removes: each hover segment's mean, against the vibration inside the segment."""
    cfg = AnalysisConfig()
    print("\n#### Segment means against the vibration inside a segment (shipped hover rules, 2 s segments)\n")
    print("Per axis: the mean of all hover samples, the standard deviation of the segment means, and the "
          "median within-segment standard deviation, m/s^2.\n")
    print("| flight | segments | mean x/y/z | spread of segment means x/y/z | within-segment std x/y/z |")
    print("|---|---|---|---|---|")
    for name, log in logs.items():
        stream = log.best_accel()
        if stream is None:
            continue
        segs = cut_segments(stream, hover_windows(log, cfg.hover), segment_length(stream, cfg.segment_s))
        axes = [segs.axes[a] for a in AXES]
        print(f"| {short(name)} | {len(segs)} | {'/'.join(f'{x.mean():+.2f}' for x in axes)} "
              f"| {'/'.join(f'{x.mean(axis=1).std():.3f}' for x in axes)} "
              f"| {'/'.join(f'{np.median(x.std(axis=1)):.3f}' for x in axes)} |")


def sensitivity_table(logs: dict[str, FlightLog]) -> None:
    default = AnalysisConfig()
    print("\n#### Sensitivity (z deviation d in healthy spreads; suspect d > 2, fault d > 3)\n")
    print("Per baseline: d of the other healthy flight, the smallest d of the 4 cut flights, how many cut "
          "flights are suspect or fault, and the other healthy flight's verdict. *pass*: both directions "
          "meet tests/analysis/test_propcut_verdicts.py (healthy not fault; every cut suspect or fault "
          "with z below its suspect line). The shipped default is marked **default**.\n")
    auto_px = build_baseline([logs[HEALTHY[0]]], default).config.sdp.image_px
    print(f"Every row has a fixed image size. The shipped sizing (about {default.dots_per_pixel:g} dots per "
          f"pixel) picks {auto_px} px for these flights' 2 s segments in 16 s groups: that row is the "
          "shipped default.\n")
    print("| | mode | segment s | group s | px | b1: healthy d | b1: min cut d | b1: cuts flagged "
          "| b1: healthy verdict | b2: healthy d | b2: min cut d | b2: cuts flagged | b2: healthy verdict "
          "| pass |")
    print("|---" * 14 + "|")
    for mode, segment_s, group_s, px in itertools.product(GRID_MODES, GRID_SEGMENT_S, GRID_GROUP_S,
                                                          GRID_IMAGE_PX):
        cfg = replace(default, mode=mode, segment_s=segment_s, group_s=group_s,
                      sdp=replace(default.sdp, image_px=px), dots_per_pixel=None)
        one, pass1, _ = _direction(logs, HEALTHY[0], HEALTHY[1], cfg)
        two, pass2, _ = _direction(logs, HEALTHY[1], HEALTHY[0], cfg)
        ships = (default.mode, default.segment_s, default.group_s, auto_px)
        shipped = (mode, segment_s, group_s, px) == ships
        mark = "**default**" if shipped else ""
        print(f"| {mark} | {mode} | {segment_s:g} | {group_s:g} | {px} | " + " | ".join(one + two)
              + f" | {'pass' if pass1 and pass2 else 'fail'} |")


def offgrid_table(logs: dict[str, FlightLog]) -> None:
    """Settings the grid leaves out: single segments scored alone, and the between-flight floor."""
    default = AnalysisConfig()
    checks = [(f"one segment per group, {s:g} s", replace(default, segment_s=s, group_s=s))
              for s in GRID_SEGMENT_S]
    checks += [(f"between-flight std {b:g}", replace(default, between_flight_std=b))
               for b in (0.0, 0.02, 0.05)]
    print("\n#### Off the grid (shipped defaults otherwise; columns as above)\n")
    print("| setting | px | b1: healthy d | b1: min cut d | b1: cuts flagged | b1: healthy verdict "
          "| b2: healthy d | b2: min cut d | b2: cuts flagged | b2: healthy verdict | pass |")
    print("|---" * 11 + "|")
    for label, cfg in checks:
        one, pass1, px1 = _direction(logs, HEALTHY[0], HEALTHY[1], cfg)
        two, pass2, px2 = _direction(logs, HEALTHY[1], HEALTHY[0], cfg)
        print(f"| {label} | {_px_cell(cfg, px1, px2)} | " + " | ".join(one + two)
              + f" | {'pass' if pass1 and pass2 else 'fail'} |")


def roc_table(logs: dict[str, FlightLog]) -> None:
    print("\n#### Group-level ROC AUC, shipped defaults\n")
    print("Every sliding group's similarity of a cut flight (positive) against every sliding group of the "
          "other healthy flight (negative); sliding groups overlap, so these are not independent samples.\n")
    print("| baseline | cut flight | groups | AUC x | AUC y | AUC z |")
    print("|---|---|---|---|---|---|")
    for base, other in (HEALTHY, HEALTHY[::-1]):
        _, results = score_all(logs, base, AnalysisConfig())
        healthy = results[other].axes
        pooled: dict[str, list[float]] = {a: [] for a in AXES}
        for name in CUT:
            axes = results[name].axes
            for a in AXES:
                pooled[a] += list(axes[a].group_similarities) if axes else []
            count = len(axes["z"].group_similarities) if axes else 0
            cells = [fmt(auc(list(healthy[a].group_similarities), list(axes[a].group_similarities)))
                     if axes and healthy else "-" for a in AXES]
            print(f"| {short(base)} | {short(name)} | {count} | " + " | ".join(cells) + " |")
        cells = [fmt(auc(list(healthy[a].group_similarities), pooled[a])) if healthy else "-" for a in AXES]
        print(f"| {short(base)} | all cuts | {len(pooled['z'])} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    default = Path(__file__).resolve().parents[2] / "shared" / "realdata"
    parser.add_argument("--realdata", type=Path, default=default)
    args = parser.parse_args()
    start = time.perf_counter()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```")
    logs = {name: read_log(args.realdata / "propcut" / name) for name in (*HEALTHY, *CUT)}
    cfg = AnalysisConfig()
    print(f"\nShipped defaults: mode {cfg.mode}, segment {cfg.segment_s:g} s, group {cfg.group_s:g} s, "
          f"image size for about {cfg.dots_per_pixel:g} dots per pixel (8 to {cfg.max_image_px} px; dot "
          f"{cfg.sdp.dot_px}, oversample {cfg.sdp.oversample}), between-flight "
          f"std {cfg.between_flight_std:g}, fault d > {cfg.k_fault:g}, suspect d > {cfg.k_suspect:g}.")
    print("\n#### Shipped defaults, per flight (cf. the paper's Table 3)")
    defaults_table(logs, HEALTHY[0], "")
    defaults_table(logs, HEALTHY[1], " (the reverse direction)")
    sensitivity_table(logs)
    offgrid_table(logs)
    roc_table(logs)
    centring_table(logs)
    print(f"\n{time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
