"""Detection quality of the SDP method on simulated flights: imbalance against noise and sample rate.

    python bench/detection_sim.py [--duration S] [--healthy N] [--damaged M] [--image-px PX] [--jobs J]
                                  [--out DIR]

One airframe (quad-01 of fleet 0), default wind. For every accelerometer source (IMU at 25 Hz, IMU at
400 Hz, the ISBD batch sampler at about 2 kHz, whose 1024-sample batches become the segments) and every
frame-vibration scale (``FlightOptions.vibration_scale``): a baseline from two healthy flights, then N
healthy test flights and M flights per imbalance (g*mm on rotor 1), each with its own seed, scored in
both normalization modes with the shipped defaults otherwise. The paper's own model (eq 17, whose fault
only scales the noise by 1.5) is run the same way with N healthy and N faulty flights.

Per row: the median over flights of each flight's x/y/z similarity and deviation d (healthy spreads
below the baseline's healthy mean), the verdict counts, the same with thresholds that have no
between-flight floor (between_flight_std 0), and the ROC AUC of the damaged flights against
the healthy test flights, flight-level (one number per flight) and group-level (every sliding group).
Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from detection import auc, deviation  # bench/ is this script's folder

from app.analysis.pipeline import AnalysisConfig, Baseline, FlightResult, analyze_flight, build_baseline
from app.analysis.segments import AXES
from app.analysis.verdict import flight_verdict
from app.errors import AnalysisError
from app.logs import read_log
from app.sim.simulator import FlightOptions, ModelName, simulate_flight

SOURCES = {"IMU 25 Hz": (25, False), "IMU 400 Hz": (400, False), "ISBD": (25, True)}
IMBALANCES_GMM = (2.0, 5.0, 10.0, 20.0)
NOISE_SCALES = (0.5, 1.0, 2.0)
MODES = ("baseline", "paper")
BASELINE_SEEDS = (1, 2)
PAPER_FAULT = 1.0  # any imbalance > 0 selects the paper model's fault parameters


@dataclass(frozen=True)
class Cell:
    source: str
    noise: float
    model: ModelName
    imbalances: tuple[float, ...]
    healthy: int
    damaged: int
    duration_s: float
    image_px: int | None  # None: the size the pipeline picks from the data
    out: Path | None


@dataclass(frozen=True)
class Scored:
    """One flight in one mode."""

    imbalance: float
    verdict: str
    no_floor: str  # the verdict with between_flight_std 0: what the floor is for
    similarity: dict[str, float]
    d: dict[str, float]
    groups: dict[str, tuple[float, ...]]
    image_px: int  # the baseline's image size


def _flights(cell: Cell, folder: Path) -> list[tuple[float, Path]]:
    """(imbalance, path) of the baseline flights (imbalance -1), healthy tests (0) and damaged ones."""
    rate, batch = SOURCES[cell.source]
    options = FlightOptions(duration_s=cell.duration_s, imu_rate_hz=rate, batch=batch, model=cell.model,
                            vibration_scale=cell.noise)
    plan = [(-1.0, seed) for seed in BASELINE_SEEDS] + [(0.0, 100 + i) for i in range(cell.healthy)]
    for j, u in enumerate(cell.imbalances):
        plan += [(u, 1000 + 100 * j + i) for i in range(cell.damaged)]
    out = []
    for u, seed in plan:
        path = folder / f"{cell.model}_{rate}{'b' if batch else ''}_n{cell.noise:g}_u{u:g}_s{seed}.bin"
        simulate_flight(path, replace(options, seed=seed, imbalance_gmm=max(u, 0.0)))
        out.append((u, path))
    return out


def _without_floor(result: FlightResult, baseline: Baseline) -> str:
    """The verdict the flight would get without the between-flight floor (between_flight_std = 0)."""
    if not result.axes:
        return result.verdict
    groups = result.axes["z"].segments / baseline.group_size
    scores = {}
    for axis, score in result.axes.items():
        ref = replace(baseline.axes[axis], between_std=0.0)
        scores[axis] = replace(score, threshold=ref.threshold(groups),
                               suspect_below=ref.suspect_below(groups))
    return flight_verdict(scores)[0]


def run_cell(cell: Cell) -> dict[str, list[Scored] | str]:
    """Simulate one cell's flights and score them in both modes; a mode without a baseline gets why."""
    tmp = Path(tempfile.mkdtemp(prefix="propwatch_sim_"))
    folder = cell.out or tmp
    folder.mkdir(parents=True, exist_ok=True)
    try:
        flights = [(u, read_log(path)) for u, path in _flights(cell, folder)]
    finally:
        shutil.rmtree(tmp)
    scored: dict[str, list[Scored] | str] = {}
    default = AnalysisConfig()
    for mode in MODES:
        cfg = replace(default, mode=mode)
        if cell.image_px is not None:
            cfg = replace(cfg, sdp=replace(default.sdp, image_px=cell.image_px), dots_per_pixel=None)
        try:
            baseline = build_baseline([log for u, log in flights if u < 0], cfg)
        except AnalysisError as exc:  # e.g. short flights hold too few batches for two groups
            scored[mode] = str(exc)
            continue
        rows = []
        for u, log in flights:
            if u < 0:
                continue
            r = analyze_flight(log, baseline)
            rows.append(Scored(u, r.verdict, _without_floor(r, baseline),
                               {a: r.axes[a].similarity if r.axes else np.nan for a in AXES},
                               {a: deviation(r, baseline, a) for a in AXES},
                               {a: r.axes[a].group_similarities if r.axes else () for a in AXES},
                               baseline.config.sdp.image_px))
        scored[mode] = rows
    return scored


def _triple(values: dict[str, list[float]], digits: int) -> str:
    return "/".join(f"{np.nanmedian(values[a]):.{digits}f}" if values[a] else "-" for a in AXES)


def _counts(verdicts: list[str]) -> str:
    counts = Counter(verdicts)
    text = f"{counts['healthy']}/{counts['suspect']}/{counts['fault']}"
    return text + (f" ({counts['unknown']} unknown)" if counts["unknown"] else "")


def _groups(flights: list[Scored], axis: str) -> list[float]:
    return [g for s in flights for g in s.groups[axis]]


def print_table(title: str, cells: list[tuple[Cell, dict[str, list[Scored] | str]]], label: str) -> None:
    print(f"\n##### {title}\n")
    print(f"| noise | mode | {label} | flights | similarity x/y/z | d x/y/z | healthy/suspect/fault "
          "| same, no floor | flight AUC x/y/z | group AUC x/y/z |")
    print("|---" * 10 + "|")
    for cell, scored in cells:
        for mode in MODES:
            rows = scored[mode]
            if isinstance(rows, str):
                print(f"| {cell.noise:g} | {mode} | - | - | no baseline: {rows} | | | | | |")
                continue
            healthy = [s for s in rows if s.imbalance == 0]
            for u in (0.0, *cell.imbalances):
                these = [s for s in rows if s.imbalance == u]
                verdicts, no_floor = _counts([s.verdict for s in these]), _counts([s.no_floor for s in these])
                sims = {a: [s.similarity[a] for s in these] for a in AXES}
                ds = {a: [s.d[a] for s in these] for a in AXES}
                flight_auc = group_auc = "-"
                if u:
                    flight_auc = "/".join(f"{auc([h.similarity[a] for h in healthy], sims[a]):.2f}"
                                          for a in AXES)
                    group_auc = "/".join(f"{auc(_groups(healthy, a), _groups(these, a)):.2f}" for a in AXES)
                name = "healthy" if u == 0 else ("fault" if cell.model == "paper" else f"{u:g}")
                px = these[0].image_px if these else "?"
                print(f"| {cell.noise:g} | {mode}, {px} px | {name} | {len(these)} | {_triple(sims, 3)} "
                      f"| {_triple(ds, 1)} | {verdicts} | {no_floor} | {flight_auc} | {group_auc} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--duration", type=float, default=120.0, help="seconds per flight (default 120)")
    parser.add_argument("--healthy", type=int, default=20, help="healthy test flights per cell (default 20)")
    parser.add_argument("--damaged", type=int, default=5, help="flights per imbalance (default 5)")
    parser.add_argument("--image-px", type=int, default=None,
                        help="a fixed snowflake image size (default: the size the pipeline picks)")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--out", type=Path, help="keep the simulated logs here (default: deleted)")
    args = parser.parse_args()
    start = time.perf_counter()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    size = f"{args.image_px} px images" if args.image_px else "image size picked from the data"
    print(f"{args.duration:g} s flights, {size}, other analysis settings shipped; "
          f"per cell a baseline of {len(BASELINE_SEEDS)} healthy flights, "
          f"{args.healthy} healthy test flights and {args.damaged} per imbalance "
          f"({', '.join(f'{u:g}' for u in IMBALANCES_GMM)} g*mm on rotor 1); paper model: {args.healthy} "
          f"healthy and {args.healthy} faulty. Noise = vibration_scale (frame vibration x that).")
    rest = (args.duration, args.image_px, args.out)
    cells = [Cell(source, noise, "physical", IMBALANCES_GMM, args.healthy, args.damaged, *rest)
             for source in SOURCES for noise in NOISE_SCALES]
    # the paper model ignores vibration_scale (eq 17 replaces the accelerometer): one noise level
    cells += [Cell(source, 1.0, "paper", (PAPER_FAULT,), args.healthy, args.healthy, *rest)
              for source in SOURCES]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(zip(cells, pool.map(run_cell, cells), strict=True))
    print("\n#### Physical model: imbalance (g*mm) against frame-vibration scale")
    for source in SOURCES:
        print_table(source, [(c, r) for c, r in results if c.source == source and c.model == "physical"],
                    "imbalance")
    print("\n#### The paper's model (eq 17): the fault scales the noise by 1.5 on every axis")
    for source in SOURCES:
        paper = [(c, r) for c, r in results if c.source == source and c.model == "paper"]
        print_table(source, paper, "state")
    flights = sum(len(BASELINE_SEEDS) + c.healthy + c.damaged * len(c.imbalances) for c in cells)
    seconds = time.perf_counter() - start
    print(f"\n{flights} flights simulated and scored; {seconds:.0f} s wall time with {args.jobs} jobs")


if __name__ == "__main__":
    main()
