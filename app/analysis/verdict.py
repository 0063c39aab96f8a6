"""From per-axis similarities to a verdict that says why.

The z axis weighs most: the paper (Section 2, eqs 3-5) puts the imbalance force close to e3, and on the
labelled real flights z separates cut from healthy propellers best (docs/method.md). A fault on z alone,
or on x and y together, is a fault; a suspect z, or a fault on x or y alone, is suspect. A thin
baseline (too few healthy flights to know how much healthy flights differ) raises a suspicion at most.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

AxisVerdict = Literal["healthy", "suspect", "fault"]
FlightVerdict = Literal["healthy", "suspect", "fault", "unknown"]
AXIS_WEIGHTS = {"x": 0.25, "y": 0.25, "z": 0.5}
_SEVERITY = {"healthy": 0, "suspect": 1, "fault": 2}


@dataclass(frozen=True)
class AxisScore:
    similarity: float
    threshold: float
    suspect_below: float
    group_similarities: tuple[float, ...]  # every run of consecutive segments; the median is ``similarity``
    segments: int

    @property
    def verdict(self) -> AxisVerdict:
        if self.similarity < self.threshold:
            return "fault"
        if self.similarity < self.suspect_below:
            return "suspect"
        return "healthy"


def flight_verdict(axes: dict[str, AxisScore], *, thin: bool = False) -> tuple[FlightVerdict, str]:
    """Weighted severity of the axes (z half, x and y a quarter each): >= 1 fault, >= 0.5 suspect;
    with a ``thin`` baseline a fault is reported as suspect, and the reason says so."""
    if not axes:
        return "unknown", "no axis could be scored"
    severity = sum(AXIS_WEIGHTS[a] * _SEVERITY[s.verdict] for a, s in axes.items())
    verdict: FlightVerdict = "fault" if severity >= 1.0 else "suspect" if severity >= 0.5 else "healthy"
    parts = [f"{a}: {s.similarity:.3f} vs threshold {s.threshold:.3f} ({s.verdict})"
             for a, s in sorted(axes.items())]
    reason = f"weighted severity {severity:.2f} (z counts double); " + "; ".join(parts)
    if thin and verdict == "fault":
        verdict = "suspect"
        reason += "; a fault by the numbers, but the baseline is too thin to confirm one"
    return verdict, reason
