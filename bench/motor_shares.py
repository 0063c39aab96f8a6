"""The motor outputs on the labelled propcut quad: the second opinion's thresholds come from this.

    python bench/motor_shares.py [--realdata ../shared/realdata]

Every baseline of one or two healthy flights against every other flight: the hottest motor's share
change against the baseline's shares (app/analysis/rotors.py), and each healthy flight's two halves
(split where half its steady time has passed) against each other. Then the same pairs' yaw part of the
share change: with ArduCopter's quad X (motors 1, 2 spin CCW, 3, 4 CW) a shift of the centre of gravity
moves shares in roll and pitch only, so the yaw part, (d1 + d2 - d3 - d4) / 2, is what balance cannot
explain. Prints Markdown.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from app.analysis.hover import HoverWindow, hover_windows
from app.analysis.rotors import RotorSummary, combine, motor_count, second_opinion, summarize
from app.logs import FlightLog, read_log

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"
HEALTHY = ("good_prop_hover_1", "good_prop_hover_2", "good_prop_straight_line_1")
CUT = ("5_mm_cut_hover_1", "10_mm_cut_hover_1", "20_mm_cut_hover_1", "25_mm_cut_hover_1",
       "25_mm_cut_straight_line_1")


def _summary(log: FlightLog, windows: list[HoverWindow]) -> RotorSummary:
    stream = log.best_accel()
    assert stream is not None
    return summarize(log, windows, stream)


def _cell(flight: RotorSummary, base: RotorSummary, log: FlightLog) -> str:
    signal = second_opinion(flight, base, motor_count(log)).signals[0]
    if signal.value is None:
        return "-"
    rotor = second_opinion(flight, base, motor_count(log)).suspect_rotor
    return f"m{rotor} {signal.value:+.1f}" if rotor else f"{signal.value:+.1f}"


# ArduCopter quad X: motors 1 and 2 spin CCW, 3 and 4 CW.
_YAW = np.array([1.0, 1.0, -1.0, -1.0]) / 2


def _yaw_cell(flight: RotorSummary, base: RotorSummary) -> str:
    if flight.motor_share is None or base.motor_share is None:
        return "-"
    change = (np.asarray(flight.motor_share) / np.asarray(base.motor_share) - 1.0) * 100.0
    return f"{float(change @ _YAW):+.1f}"


def _halves(windows: list[HoverWindow]) -> tuple[list[HoverWindow], list[HoverWindow]]:
    half, seen, split = sum(w.duration_s for w in windows) / 2, 0.0, windows[-1].end_s
    for w in windows:
        if seen + w.duration_s >= half:
            split = w.start_s + half - seen
            break
        seen += w.duration_s
    first = [HoverWindow(w.start_s, min(w.end_s, split), w.reason) for w in windows if w.start_s < split]
    second = [HoverWindow(max(w.start_s, split), w.end_s, w.reason) for w in windows if w.end_s > split]
    return first, second


def _pairs(summaries: dict[str, RotorSummary], cell: Callable[[str, RotorSummary], str]) -> None:
    """A table: every baseline of one or two healthy flights against every flight not in it."""
    names = list(summaries)
    print("| baseline | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for size in (1, 2):
        for chosen in itertools.combinations(HEALTHY, size):
            base = combine([summaries[n] for n in chosen])
            cells = ["·" if n in chosen else cell(n, base) for n in names]
            print(f"| {' + '.join(chosen)} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--realdata", type=Path, default=REALDATA)
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    logs = {n: read_log(args.realdata / "propcut" / f"{n}.BIN") for n in HEALTHY + CUT}
    summaries = {n: _summary(log, hover_windows(log)) for n, log in logs.items()}
    names = list(logs)
    print("Hottest motor and its share change (%) against the baseline's shares.\n")
    _pairs(summaries, lambda n, base: _cell(summaries[n], base, logs[n]))
    print("\nHalves of each healthy flight, each against the other.\n")
    print("| flight | second against first | first against second |")
    print("|---|---|---|")
    for name in HEALTHY:
        first, second = (_summary(logs[name], w) for w in _halves(hover_windows(logs[name])))
        print(f"| {name} | {_cell(second, first, logs[name])} | {_cell(first, second, logs[name])} |")
    print("\nYaw part of the share change (%), the same pairs.\n")
    _pairs(summaries, lambda n, base: _yaw_cell(summaries[n], base))
    print("\n| flight | halves: second against first |")
    print("|---|---|")
    for name in names:
        first, second = (_summary(logs[name], w) for w in _halves(hover_windows(logs[name])))
        print(f"| {name} | {_yaw_cell(second, first)} |")


if __name__ == "__main__":
    main()
