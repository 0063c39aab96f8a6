"""Which hover rule rejects what, per real log: the review behind app/analysis/hover.py's defaults.

    python bench/hover_rules.py [--realdata ../shared/realdata]

Per log: its length, the steady time the windows hold and in how many, then the seconds each rule
removed from what the rules before it had left (in the order they are applied; "-" where the log lacks
the rule's signal), and the steady seconds in stretches shorter than the minimum window. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from app.analysis.hover import hover_report
from app.errors import LogFormatError
from app.logs import read_log

SHORT = {"altitude-holding mode": "mode", "armed": "armed", "altitude >": "alt", "throttle >": "thr>",
         "|vz|": "vz", "horizontal speed": "speed", "rotors running": "rotors", "thrust steady": "thrust",
         "tilt within": "tilt", "trim <": "trim", "throttle steady": "thr steady"}

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"


def _column(rule: str) -> str:
    return next(v for k, v in SHORT.items() if rule.startswith(k))


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--realdata", type=Path, default=REALDATA)
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    columns = list(dict.fromkeys(SHORT.values()))
    print("| log | length s | steady s (windows) | " + " | ".join(columns) + " | in stretches < min |")
    print("|---|---|---|" + "---|" * len(columns) + "---|")
    for path in sorted(p for p in args.realdata.rglob("*") if p.is_file() and p.suffix.lower() in
                       {".bin", ".log", ".tlog", ".ulg", ".csv"}):
        try:
            report = hover_report(read_log(path))
        except LogFormatError as err:
            print(f"| {path.relative_to(args.realdata)} | unreadable: {err} |")
            continue
        removed = {_column(rule): seconds for rule, seconds in report.rejected_s.items()}
        cells = [f"{removed[c]:.0f}" if c in removed else "-" for c in columns]
        print(f"| {path.relative_to(args.realdata)} | {report.log_s:.0f} | {report.steady_s:.0f} "
              f"({len(report.windows)}) | " + " | ".join(cells) + f" | {report.too_short_s:.0f} |")


if __name__ == "__main__":
    main()
