"""The JSON shapes of an analysis (DESIGN.md ``analyze --json``) that the CLI and the service share:
the engine block, the baseline block, and a scored flight's second opinion."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from app.analysis import ENGINE_VERSION
from app.analysis.pipeline import AnalysisConfig, Baseline, FlightResult
from app.analysis.rotors import SecondOpinion
from app.errors import AnalysisError


def number(value: float, what: str) -> float:
    # The document is dumped with allow_nan=False: name the culprit instead of a bare ValueError.
    out = float(value)
    if not math.isfinite(out):
        raise AnalysisError(f"the analysis produced a non-finite {what}")
    return round(out, 6)


def engine_dict(config: AnalysisConfig, version: str = ENGINE_VERSION) -> dict[str, Any]:
    sdp = config.sdp
    return {"version": version, "mode": config.mode, "lag": sdp.lag,
            "delta_deg": float(sdp.delta_deg), "arms": sdp.arms, "image_px": sdp.image_px}


def baseline_dict(baseline: Baseline) -> dict[str, Any]:
    axes = {
        axis: {
            "healthy_mean": number(ref.healthy_mean, f"healthy mean ({axis})"),
            "healthy_std": number(ref.healthy_std, f"healthy std ({axis})"),
            "threshold": number(ref.threshold(), f"threshold ({axis})"),
        }
        for axis, ref in baseline.axes.items()
    }
    return {"files": [Path(f).name for f in baseline.files], "axes": axes, "strength": baseline.strength()}


def second_opinion_dict(second: SecondOpinion | None) -> dict[str, Any] | None:
    if second is None:
        return None
    return {
        "signals": [{"name": s.name, "value": None if s.value is None else number(s.value, s.name),
                     "baseline": None if s.baseline is None else number(s.baseline, s.name),
                     "says": s.says, "text": s.text} for s in second.signals],
        "suspect_rotor": second.suspect_rotor,
        "rotor_text": second.rotor_text,
    }


def suspect_rotor(result: FlightResult) -> int | None:
    """The rotor to inspect first: named only when the flight is judged damaged."""
    if result.second is None or result.verdict not in ("suspect", "fault"):
        return None
    return result.second.suspect_rotor
