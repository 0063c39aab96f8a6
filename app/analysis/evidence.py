"""How much steady flight a score rests on, and why a flight got none, in words a crew acts on."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from app.analysis.hover import HoverReport

MIN_RATE_HZ = 20.0  # below this a 2 s segment holds too few samples to draw a pattern (telemetry logs)


@dataclass(frozen=True)
class Evidence:
    """The steady flight a flight's score was drawn from, and what a score needs."""

    steady_s: float  # in the hover windows
    windows: int
    segments: int  # segments scored, from every window together
    segment_s: float
    needed_segments: int  # one group: a pattern is the mean grey of this many segments

    @property
    def used_s(self) -> float:
        return self.segments * self.segment_s

    @property
    def needed_s(self) -> float:
        return self.needed_segments * self.segment_s

    @property
    def enough(self) -> bool:
        return self.segments >= self.needed_segments

    def as_dict(self) -> dict[str, Any]:
        return {"steady_s": round(self.steady_s, 1), "windows": self.windows, "segments": self.segments,
                "used_s": round(self.used_s, 1), "needed_s": round(self.needed_s, 1)}


def _rule_words(rule: str) -> str:
    """A hover rule's name as the flying it stands for."""
    words = {"altitude-holding mode": "flown in a mode that holds altitude (POSHOLD, LOITER, ALT_HOLD...)",
             "armed": "armed", "|vz|": "without climbing or descending", "horizontal": "without travelling",
             "tilt within": "without manoeuvring", "trim <": "without a steep lean",
             "throttle steady": "on a steady throttle", "thrust steady": "on a steady thrust",
             "altitude >": "above 1 m", "throttle >": "with the motors spinning up",
             "rotors running": "with the rotors running"}
    return next((text for key, text in words.items() if rule.startswith(key)), rule)


def unknown_reason(report: HoverReport, rate_hz: float | None, evidence: Evidence | None) -> str:
    """Why a flight cannot be judged: what is missing, and what flight would give a verdict."""
    if rate_hz is None:
        if report.log_s < 30.0:  # a few seconds and not one accelerometer sample: a log cut off early
            return (f"the log ends {report.log_s:.0f} s in and holds no accelerometer data: it looks cut "
                    "off; upload the whole log of the flight")
        return "the log holds no accelerometer data"
    if rate_hz < MIN_RATE_HZ:
        return (f"the accelerometer is logged at {rate_hz:.1f} Hz, too slow to judge the propellers "
                f"(at least {MIN_RATE_HZ:g} Hz is needed: a telemetry log is not enough, upload the "
                "autopilot's own log)")
    if report.log_s < 30.0 and not report.windows:
        return (f"the log is only {report.log_s:.0f} s long; a verdict needs a flight with at least "
                "16 s of steady hover")
    if evidence is None or evidence.segments == 0:
        obstacle = report.main_obstacle()
        detail = f" (most time was lost to: not {_rule_words(obstacle)})" if obstacle else ""
        short = (f"; {report.too_short_s:.0f} s were steady in stretches shorter than 4 s"
                 if report.too_short_s >= 1.0 else "")
        return f"no steady flight found{detail}{short}; fly a 20 s hover in POSHOLD or LOITER"
    return (f"only {evidence.used_s:.0f} s of steady flight in {evidence.windows} stretch(es); a verdict "
            f"needs {evidence.needed_s:.0f} s: fly a {evidence.needed_s + 4:.0f} s hover in POSHOLD or "
            "LOITER")
