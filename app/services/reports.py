"""Stored analyses as the JSON of DESIGN.md: one flight of the ``analyze --json`` shape, with the
engine and the baseline it was scored with."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from typing import Any

from sqlalchemy.orm import Session

from app.analysis import ENGINE_VERSION
from app.analysis.document import engine_dict
from app.analysis.pipeline import AnalysisConfig
from app.analysis.sdp import SdpParams
from app.config import Settings
from app.db.models import Analysis, Baseline
from app.errors import NotFoundError
from app.services import history
from app.services.history import FlightEntry
from app.store import images_prefix, open_store


def engine_document(analysis: Analysis) -> dict[str, Any]:
    """``analyze --json``'s engine block from the parameters stored with the analysis (the defaults
    for one that was not scored)."""
    params = analysis.params or {}
    default = AnalysisConfig()
    config = replace(default, mode=params.get("mode", default.mode),
                     sdp=SdpParams(**params["sdp"]) if "sdp" in params else default.sdp)
    return engine_dict(config, analysis.engine_version or ENGINE_VERSION)


def baseline_document(baseline: Baseline | None) -> dict[str, Any] | None:
    if baseline is None:
        return None
    sources = sorted(baseline.sources, key=lambda s: s.log_id)
    return {"id": baseline.id, "files": [s.log.original_name for s in sources],
            "log_ids": [s.log_id for s in sources], "note": baseline.note, "axes": baseline.stats,
            "strength": (baseline.details or {}).get("strength")}  # None: built before engine 0.3


def analysis_document(analysis: Analysis, file_name: str, baseline: Baseline | None) -> dict[str, Any]:
    """The flight's analysis as ``analyze --json`` gives one flight, plus ``engine`` and ``baseline``."""
    # "no_baseline" extends the analyze --json statuses: the service can hold a flight it cannot score yet
    status = analysis.status if analysis.status in ("ok", "no_hover", "no_baseline") else "no_hover"
    details = analysis.details or {}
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
        # engine 0.3 on; None for a flight not scored, and for rows stored before
        "evidence": details.get("evidence"),
        "second_opinion": details.get("second_opinion"),
        "suspect_rotor": details.get("suspect_rotor"),
    }


def flight_document(*, session: Session, entry: FlightEntry) -> dict[str, Any] | None:
    """``analysis_document`` of a flight's latest analysis, once its latest job is done; else None."""
    analysis = entry.analysis
    if analysis is None or entry.status != "done":
        return None
    baseline = history.baseline(session=session, baseline_id=analysis.baseline_id)
    return analysis_document(analysis, entry.log.original_name, baseline)


def snowflake(*, settings: Settings, entry: FlightEntry, axis: str) -> tuple[Iterator[bytes], int]:
    """The PNG of one axis of a flight's latest analysis, in chunks, and its size; NotFoundError when it
    has none."""
    found = next((a for a in entry.analysis.axes if a.axis == axis), None) if entry.analysis else None
    if found is None or found.image_path is None:
        raise NotFoundError(f"log {entry.log.id} has no {axis} snowflake yet")
    key = found.image_path
    store = open_store(settings)
    # the stored name is ours, but only a picture of this log is ever served
    if not key.startswith(images_prefix(entry.log.id)) or not key.endswith(".png"):
        raise NotFoundError(f"the {axis} snowflake of log {entry.log.id} is missing from {store.where}")
    try:
        return store.stream(key)
    except (FileNotFoundError, ValueError):
        raise NotFoundError(f"the {axis} snowflake of log {entry.log.id} is missing from {store.where}"
                            ) from None
