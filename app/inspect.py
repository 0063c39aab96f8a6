"""`propwatch inspect`: what a log holds, as the JSON of DESIGN.md or as text for people."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from app.analysis.hover import hover_windows
from app.logs import read_log


def inspect_log(path: str | Path) -> dict[str, Any]:
    """The ``inspect --json`` document of one log. Raises LogFormatError for unusable input."""
    log = read_log(path)
    accel = []
    for a in log.accel:
        accel.append({
            "source": a.source,
            "instance": a.instance,
            "samples": len(a),
            "rate_hz": round(a.rate_hz, 3),
            "mean": [round(float(v), 6) for v in a.accel_mps2.mean(axis=0, dtype=np.float64).tolist()],
            "std": [round(float(v), 6) for v in a.accel_mps2.std(axis=0, dtype=np.float64).tolist()],
        })
    return {
        "file": Path(path).name,
        "format": log.format,
        "firmware": log.identity.firmware,
        "board_id": log.identity.board_id,
        "duration_s": round(log.duration_s, 3),
        "accel": accel,
        "hover_windows": [
            {"start_s": w.start_s, "end_s": w.end_s, "reason": w.reason} for w in hover_windows(log)
        ],
        "warnings": list(log.warnings),
    }


def format_text(report: dict[str, Any]) -> str:
    lines = [
        f"{report['file']}: {report['format']}, {report['duration_s']:.1f} s",
        f"  firmware  {report['firmware'] or 'unknown'}",
        f"  board id  {report['board_id'] or 'unknown'}",
        "  accelerometers:",
    ]
    for a in report["accel"]:
        mean = " ".join(f"{v:7.2f}" for v in a["mean"])
        std = " ".join(f"{v:6.2f}" for v in a["std"])
        lines.append(
            f"    {a['source']:>15}[{a['instance']}] {a['samples']:>8} samples {a['rate_hz']:8.1f} Hz"
            f"  mean {mean}  std {std} m/s^2"
        )
    if not report["accel"]:
        lines.append("    none")
    lines.append("  hover windows:")
    for w in report["hover_windows"]:
        lines.append(f"    {w['start_s']:8.1f} - {w['end_s']:8.1f} s  ({w['end_s'] - w['start_s']:.1f} s)")
    if report["hover_windows"]:
        lines.append(f"    rules: {report['hover_windows'][0]['reason']}")
    else:
        lines.append("    none found")
    for w in report["warnings"]:
        lines.append(f"  warning: {w}")
    return "\n".join(lines)
