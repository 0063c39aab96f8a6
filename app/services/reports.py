"""Stored analyses as the JSON of DESIGN.md: one flight of the ``analyze --json`` shape, with the
engine and the baseline it was scored with."""

from __future__ import annotations

from typing import Any

from app.analysis import ENGINE_VERSION
from app.analysis.pipeline import AnalysisConfig
from app.db.models import Analysis, Baseline

AXES = ("x", "y", "z")


def engine_document(analysis: Analysis) -> dict[str, Any]:
    params = analysis.params or {}
    default = AnalysisConfig()
    sdp = params.get("sdp", {})
    return {"version": analysis.engine_version or ENGINE_VERSION, "mode": params.get("mode", default.mode),
            "lag": int(sdp.get("lag", default.sdp.lag)),
            "delta_deg": float(sdp.get("delta_deg", default.sdp.delta_deg)),
            "arms": int(sdp.get("arms", default.sdp.arms)),
            "image_px": int(sdp.get("image_px", default.sdp.image_px))}


def baseline_document(baseline: Baseline | None) -> dict[str, Any] | None:
    if baseline is None:
        return None
    sources = sorted(baseline.sources, key=lambda s: s.log_id)
    return {"id": baseline.id, "files": [s.log.original_name for s in sources],
            "log_ids": [s.log_id for s in sources], "note": baseline.note, "axes": baseline.stats}


def analysis_document(analysis: Analysis, file_name: str, baseline: Baseline | None) -> dict[str, Any]:
    """The flight's analysis as ``analyze --json`` gives one flight, plus ``engine`` and ``baseline``."""
    status = analysis.status if analysis.status in ("ok", "no_hover") else "no_hover"
    return {
        "engine": engine_document(analysis),
        "baseline": baseline_document(baseline),
        "file": file_name,
        "status": status,
        "error": None,
        "hover_windows": [{"start_s": w["start_s"], "end_s": w["end_s"]} for w in analysis.hover_windows],
        "axes": {a.axis: {"similarity": a.similarity, "threshold": a.threshold, "verdict": a.verdict}
                 for a in analysis.axes},
        "verdict": analysis.verdict,
        "reason": analysis.reason,
    }
