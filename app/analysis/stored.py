"""Baselines as plain JSON-able dicts, so the service can keep them and score against them later.

The dict names the engine version that built it; a baseline of another engine is refused rather
than silently scored with different rules. Engine 0.3 and 0.4 baselines hold the same patterns and prior
ratios as 0.5 ones, so nobody has to rebuild them: 0.3's are read with the between-flight floor applied
(added in 0.4). Neither holds the vibration spectrum (0.5), so that signal says so until the baseline is
built again.
"""

from __future__ import annotations

import contextlib
from dataclasses import asdict, replace
from typing import Any

import numpy as np

from app.analysis import ENGINE_VERSION
from app.analysis.baseline import AxisBaseline, Range, pooled_between
from app.analysis.display import U8, from_text, to_text
from app.analysis.hover import HoverConfig
from app.analysis.pipeline import AnalysisConfig, Baseline
from app.analysis.rotors import RotorSummary
from app.analysis.sdp import SdpParams
from app.errors import AnalysisError


def _axis_dict(axis: AxisBaseline) -> dict[str, Any]:
    return {
        "reference": axis.reference.tolist(),
        "reference_grey": axis.reference_grey.tolist(),
        "value_range": [axis.value_range.low, axis.value_range.high],
        "group_size": axis.group_size,
        "healthy": list(axis.healthy),
        "between_std": axis.between_std,
        "k_fault": axis.k_fault,
        "k_suspect": axis.k_suspect,
        "between_prior": axis.between_prior,
        "between_measured": axis.between_measured,
        "flights": axis.flights,
        "between_floor": axis.between_floor,
    }


def baseline_to_dict(baseline: Baseline) -> dict[str, Any]:
    return {
        "engine": ENGINE_VERSION,
        "files": list(baseline.files),
        "source": baseline.source,
        "rate_hz": baseline.rate_hz,
        "segment_samples": baseline.segment_samples,
        "config": asdict(baseline.config),
        "flight_segments": list(baseline.flight_segments),
        "rotors": None if baseline.rotors is None else baseline.rotors.to_dict(),
        "axes": {name: _axis_dict(axis) for name, axis in baseline.axes.items()},
        "display": {name: to_text(image) for name, image in baseline.display.items()},
    }


def _axis(data: dict[str, Any]) -> AxisBaseline:
    low, high = data["value_range"]
    return AxisBaseline(
        reference=np.asarray(data["reference"], np.uint8),
        reference_grey=np.asarray(data["reference_grey"], np.uint8),
        value_range=Range(low, high),
        group_size=int(data["group_size"]),
        healthy=tuple(float(v) for v in data["healthy"]),
        between_std=float(data["between_std"]),
        k_fault=float(data["k_fault"]),
        k_suspect=float(data["k_suspect"]),
        between_prior=float(data["between_prior"]),
        between_measured=None if data["between_measured"] is None else float(data["between_measured"]),
        flights=int(data["flights"]),
        between_floor=float(data.get("between_floor", 0.0)),
    )


def _with_floor(axis: AxisBaseline, flight_segments: tuple[int, ...], config: AnalysisConfig) -> AxisBaseline:
    """An engine 0.3 axis under 0.4's rules: its prior raised to the floor, pooled again with what its
    flights measured (the flights a leave-one-out could hold out, as building it counted them)."""
    sizes = [n for n in flight_segments if n]
    total, group = sum(sizes), axis.group_size
    held_out = sum(n >= group and total - n >= group for n in sizes) if len(sizes) > 1 else 0
    floor = config.between_floor
    between = pooled_between(max(axis.between_prior, floor), axis.between_measured, held_out,
                             config.prior_weight)
    return replace(axis, between_std=between, between_floor=floor)


UPGRADABLE = {"0.3", "0.4"}


def _display(kept: dict[str, Any]) -> dict[str, U8]:
    """The pictures' densities; an unreadable one is left out (its picture falls back to the grid)."""
    out = {}
    for axis, text in kept.items():
        with contextlib.suppress(ValueError, TypeError):
            out[axis] = from_text(str(text))
    return out


def baseline_from_dict(data: dict[str, Any]) -> Baseline:
    """The Baseline a dict of ``baseline_to_dict`` describes; AnalysisError for another engine's."""
    engine = data.get("engine")
    if engine != ENGINE_VERSION and engine not in UPGRADABLE:
        raise AnalysisError(f"the baseline was built by engine {data.get('engine')}, this is engine "
                            f"{ENGINE_VERSION}: build it again from its flights")
    config = dict(data["config"])
    config["sdp"] = SdpParams(**config["sdp"])
    config["hover"] = HoverConfig(**config["hover"])
    config["between_prior"] = tuple(float(v) for v in config["between_prior"])
    baseline = Baseline(
        files=tuple(data["files"]),
        source=str(data["source"]),
        rate_hz=float(data["rate_hz"]),
        segment_samples=int(data["segment_samples"]),
        config=AnalysisConfig(**config),
        axes={name: _axis(axis) for name, axis in data["axes"].items()},
        flight_segments=tuple(int(n) for n in data["flight_segments"]),
        rotors=None if data["rotors"] is None else RotorSummary.from_dict(data["rotors"]),
        display=_display(data.get("display") or {}),
    )
    if engine != "0.3":
        return baseline
    axes = {name: _with_floor(axis, baseline.flight_segments, baseline.config)
            for name, axis in baseline.axes.items()}
    return replace(baseline, axes=axes)
