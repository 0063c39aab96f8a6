"""Leave-flights-out evaluation over every labelled airframe: how the defaults are chosen.

    python bench/evaluation.py [--realdata ../shared/realdata] [--sim N] [--sim-seeds 1-6] [--grid]

For each airframe, every baseline of one or two of its healthy flights; every other flight of it scored
against each. Per airframe: healthy scorings called fault / suspect, damaged scorings flagged (suspect or
fault), flights unknown, and the z-axis AUC of the deviation d (damaged against healthy scorings). With
``--grid``, the totals under other priors and decision limits, from the same similarities (the
thresholds are recomputed, the patterns are not redrawn). ``--sim N`` adds a simulated quad at 25 and at
400 Hz with N healthy and N damaged flights that differ like real ones (bench/labelled.py), per fleet
of ``--sim-seeds`` (each seed its own airframe and flight conditions). Prints Markdown.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from labelled import Airframe, real_airframes, seed_list, sim_fleets

from app.analysis.baseline import AxisBaseline, pooled_between
from app.analysis.pipeline import (
    AnalysisConfig,
    Baseline,
    FlightResult,
    analyze_flight,
    build_baseline,
    with_second_opinion,
)
from app.analysis.prior import PRIOR_MARGIN
from app.analysis.segments import AXES
from app.analysis.verdict import flight_verdict
from app.errors import AnalysisError


@dataclass
class Scoring:
    airframe: str
    baseline: tuple[str, ...]
    flight: str
    damaged: bool
    result: FlightResult
    engine: Baseline

    def deviation(self, axis: str, prior_scale: float = PRIOR_MARGIN) -> float:
        score = self.result.axes.get(axis)
        if score is None:
            return math.nan
        ref = _rescaled(self.engine, axis, prior_scale)
        return (ref.healthy_mean - score.similarity) / ref.flight_std(score.segments / self.engine.group_size)

    def verdict(self, prior_scale: float = PRIOR_MARGIN, k_suspect: float | None = None,
                k_fault: float | None = None, thin: bool | None = None, floor: float | None = None) -> str:
        """The verdict under another prior and other limits; ``thin=False`` lifts the thin-baseline cap."""
        if not self.result.axes:
            return "unknown"
        scores = {}
        for axis, score in self.result.axes.items():
            ref = _rescaled(self.engine, axis, prior_scale, k_suspect, k_fault, floor)
            groups = score.segments / self.engine.group_size
            scores[axis] = replace(score, threshold=ref.threshold(groups),
                                   suspect_below=ref.suspect_below(groups))
        verdict, reason = flight_verdict(scores, thin=self.engine.thin and thin is not False)
        if self.result.second is None:
            return verdict
        return with_second_opinion(verdict, reason, self.result.second)[0]

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"


def _rescaled(engine: Baseline, axis: str, prior_scale: float, k_suspect: float | None = None,
              k_fault: float | None = None, floor: float | None = None) -> AxisBaseline:
    ref = engine.axes[axis]
    # prior_scale is relative to the measured prior; the shipped one is PRIOR_MARGIN times that
    prior = max(ref.between_prior * prior_scale / PRIOR_MARGIN, ref.between_floor if floor is None else floor)
    between = pooled_between(prior, ref.between_measured, ref.flights, engine.config.prior_weight)
    return replace(ref, between_std=between, k_suspect=k_suspect or ref.k_suspect,
                   k_fault=k_fault or ref.k_fault)


def score_airframe(frame: Airframe, cfg: AnalysisConfig) -> tuple[list[Scoring], list[str]]:
    out, problems = [], []
    names = list(frame.healthy)
    for size in (1, 2):
        for chosen in itertools.combinations(names, size):
            try:
                engine = build_baseline([frame.healthy[n] for n in chosen], cfg)
            except AnalysisError as err:
                problems.append(f"baseline {' + '.join(chosen)}: {err}")
                continue
            others = [(n, frame.healthy[n], False) for n in names if n not in chosen]
            others += [(n, log, True) for n, log in frame.damaged.items()]
            for name, log, damaged in others:
                out.append(Scoring(frame.name, chosen, name, damaged, analyze_flight(log, engine), engine))
    for name, log in frame.whole.items():
        try:
            engine = build_baseline([log], cfg)
        except AnalysisError as err:
            problems.append(f"baseline {name}: {err}")
            continue
        for other, flight in frame.damaged.items():
            out.append(Scoring(frame.name, (name,), other, True, analyze_flight(flight, engine), engine))
    return out, problems


def auc(healthy: list[float], damaged: list[float]) -> float:
    """P(a damaged scoring deviates more than a healthy one)."""
    h = np.asarray([v for v in healthy if not math.isnan(v)])
    d = np.asarray([v for v in damaged if not math.isnan(v)])
    if not h.size or not d.size:
        return math.nan
    return float((d[:, None] > h[None, :]).mean() + 0.5 * (d[:, None] == h[None, :]).mean())


def counts(scorings: list[Scoring], **kw: float | bool) -> dict[str, int]:
    healthy = [s.verdict(**kw) for s in scorings if not s.damaged]
    damaged = [s.verdict(**kw) for s in scorings if s.damaged]
    return {"healthy": len(healthy), "h_fault": healthy.count("fault"), "h_suspect": healthy.count("suspect"),
            "h_unknown": healthy.count("unknown"), "damaged": len(damaged),
            "d_flagged": sum(v in ("suspect", "fault") for v in damaged), "d_fault": damaged.count("fault"),
            "d_unknown": damaged.count("unknown")}


def _pct(a: int, b: int) -> str:
    return f"{a}/{b}" + (f" ({100 * a / b:.0f} %)" if b else "")


def summary_table(by_frame: dict[str, list[Scoring]], frames: dict[str, Airframe]) -> None:
    print("| airframe | healthy scorings | healthy fault | healthy suspect | damaged flagged | damaged fault "
          "| unknown (healthy/damaged) | AUC z | AUC worst axis-max |")
    print("|---|---|---|---|---|---|---|---|---|")
    total: dict[str, int] = {}
    for name, scorings in by_frame.items():
        c = counts(scorings)
        total = {k: total.get(k, 0) + v for k, v in c.items()}
        hz = [s.deviation("z") for s in scorings if not s.damaged]
        dz = [s.deviation("z") for s in scorings if s.damaged]
        hm = [max(s.deviation(a) for a in AXES) for s in scorings if not s.damaged]
        dm = [max(s.deviation(a) for a in AXES) for s in scorings if s.damaged]
        label = name + (" (healthy = halves of one flight)" if frames[name].halves else "")
        print(f"| {label} | {c['healthy']} | {c['h_fault']} | {_pct(c['h_suspect'], c['healthy'])} "
              f"| {_pct(c['d_flagged'], c['damaged'])} | {c['d_fault']} | {c['h_unknown']}/{c['d_unknown']} "
              f"| {auc(hz, dz):.2f} | {auc(hm, dm):.2f} |")
    for rate in (25, 400):
        part = [s for name, sc in by_frame.items() if name.startswith(f"sim quad {rate} Hz") for s in sc]
        fleets = sum(name.startswith(f"sim quad {rate} Hz") for name in by_frame)
        if fleets > 1:
            c = counts(part)
            print(f"| *sim quad {rate} Hz, {fleets} fleets* | {c['healthy']} | {c['h_fault']} "
                  f"| {_pct(c['h_suspect'], c['healthy'])} | {_pct(c['d_flagged'], c['damaged'])} "
                  f"| {c['d_fault']} | {c['h_unknown']}/{c['d_unknown']} | | |")
    print(f"| **total** | {total['healthy']} | {total['h_fault']} "
          f"| {_pct(total['h_suspect'], total['healthy'])} "
          f"| {_pct(total['d_flagged'], total['damaged'])} | {total['d_fault']} "
          f"| {total['h_unknown']}/{total['d_unknown']} | | |")


def detail_table(scorings: list[Scoring]) -> None:
    print("| airframe | baseline | flight | label | steady s used | d x/y/z | verdict |")
    print("|---|---|---|---|---|---|---|")
    for s in scorings:
        ev = s.result.evidence
        used = f"{ev.used_s:.0f}" if ev else "-"
        d = "/".join("-" if math.isnan(v) else f"{v:.1f}" for v in (s.deviation(a) for a in AXES))
        label = "damaged" if s.damaged else "healthy"
        print(f"| {s.airframe} | {' + '.join(s.baseline)} | {s.flight} | {label} "
              f"| {used} | {d} | {s.verdict()} |")


def grid_table(scorings: list[Scoring]) -> None:
    """Real and simulated airframes apart, the simulated ones per IMU rate (their damage at 25 Hz is
    invisible by construction), and the airframe with the largest share of healthy scorings suspect."""
    real = [s for s in scorings if not s.airframe.startswith("sim")]
    sims = [[s for s in scorings if s.airframe.startswith(f"sim quad {r} Hz")] for r in (25, 400)]
    frames = sorted({s.airframe for s in scorings})
    print("| prior x | floor | suspect d > | real: healthy fault (without the thin rule) "
          "| real: healthy suspect | worst airframe: healthy suspect | real: damaged flagged "
          "| sim 25 Hz: healthy suspect / damaged flagged | sim 400 Hz: healthy suspect / damaged flagged |")
    print("|---|---|---|---|---|---|---|---|---|")
    for scale, floor, ks in itertools.product((1.0, 1.25, 1.5, 2.0), (0.0, 0.1, 0.15, 0.2), (1.5, 2.0)):
        kw: dict[str, float | bool] = {"prior_scale": scale, "k_suspect": ks, "floor": floor}
        r = counts(real, **kw)
        m = [counts(part, **kw) if part else None for part in sims]
        uncapped = counts(real, **kw, thin=False)["h_fault"]
        shares = {f: counts([s for s in scorings if s.airframe == f], **kw) for f in frames}
        worst = max((f for f in frames if shares[f]["healthy"]),
                    key=lambda f: shares[f]["h_suspect"] / shares[f]["healthy"])
        w = shares[worst]
        cells = [f"{_pct(c['h_suspect'], c['healthy'])} / {_pct(c['d_flagged'], c['damaged'])}" if c else "-"
                 for c in m]
        print(f"| {scale:g} | {floor:g} | {ks:g} | {r['h_fault']} ({uncapped}) "
              f"| {_pct(r['h_suspect'], r['healthy'])} | {worst}: {_pct(w['h_suspect'], w['healthy'])} "
              f"| {_pct(r['d_flagged'], r['damaged'])} | {cells[0]} | {cells[1]} |")


HOVER_VARIANTS = {
    "shipped": {},
    "windows of 10 s or more (engine 0.2)": {"min_duration_s": 10.0},
    "windows of 2 s or more": {"min_duration_s": 2.0},
    "vertical speed < 0.5 m/s (engine 0.2)": {"max_vertical_speed_mps": 0.5},
    "horizontal speed < 1 m/s (engine 0.2)": {"max_horizontal_speed_mps": 1.0},
    "both speeds as in engine 0.2": {"max_vertical_speed_mps": 0.5, "max_horizontal_speed_mps": 1.0},
    "tilt within 10 deg of trim": {"max_tilt_deg": 10.0},
    "no throttle-steady rule": {"max_throttle_std": 1.0},
}


def variants_table(frames: list[Airframe]) -> None:
    print("| hover rules | real: healthy fault / suspect | real: damaged flagged "
          "| sim: healthy fault / suspect | sim: damaged flagged | unknown | mean steady s used |")
    print("|---|---|---|---|---|---|---|")
    for label, change in HOVER_VARIANTS.items():
        base = AnalysisConfig()
        cfg = replace(base, hover=replace(base.hover, **change))
        scorings = [s for f in frames for s in score_airframe(f, cfg)[0]]
        cells = []
        for part in ([s for s in scorings if not s.airframe.startswith("sim")],
                     [s for s in scorings if s.airframe.startswith("sim")]):
            c = counts(part) if part else None
            cells.append(f"{c['h_fault']} / {_pct(c['h_suspect'], c['healthy'])} "
                         f"| {_pct(c['d_flagged'], c['damaged'])}" if c else "- | -")
        unknown = sum(s.verdict() == "unknown" for s in scorings)
        used = [s.result.evidence.used_s for s in scorings if s.result.evidence]
        print(f"| {label} | {cells[0]} | {cells[1]} | {unknown} | {np.mean(used):.0f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--realdata", type=Path, default=REALDATA)
    parser.add_argument("--sim", type=int, default=0, help="simulated flights per label (default: none)")
    parser.add_argument("--sim-dir", type=Path, help="keep (and reuse) the simulated logs here")
    parser.add_argument("--sim-seeds", default="7", help="simulated fleets, e.g. 1-6 (default 7)")
    parser.add_argument("--grid", action="store_true", help="totals under other priors and limits")
    parser.add_argument("--detail", action="store_true", help="one row per scoring of a real airframe")
    parser.add_argument("--hover", action="store_true", help="totals under other hover rules")
    args = parser.parse_args()
    start = time.perf_counter()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    frames = real_airframes(args.realdata)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.sim_dir or Path(tmp)
        if args.sim:
            frames += sim_fleets(args.sim, seed_list(args.sim_seeds), folder)
    cfg = AnalysisConfig()
    by_frame: dict[str, list[Scoring]] = {}
    for frame in frames:
        scorings, problems = score_airframe(frame, cfg)
        by_frame[frame.name] = scorings
        for p in problems:
            print(f"- {frame.name}: {p}")
    prior = "/".join(f"{v:.2f}" for v in cfg.between_prior)
    print(f"\nShipped defaults: prior {prior} (x within std), weight {cfg.prior_weight:g}, thin below "
          f"{cfg.thin_below_flights} flights, suspect d > {cfg.k_suspect:g}, fault d > {cfg.k_fault:g}, "
          f"hover windows of {cfg.hover.min_duration_s:g} s or more.\n")
    summary_table(by_frame, {f.name: f for f in frames})
    everything = [s for v in by_frame.values() for s in v]
    if args.detail:
        print()
        detail_table([s for s in everything if not s.airframe.startswith("sim")])
    if args.grid:
        print()
        grid_table(everything)
    if args.hover:
        print()
        variants_table(frames)
    print(f"\n{time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
