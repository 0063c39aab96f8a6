"""A flight's verdict as what a crew does next: a headline, an action, how sure it is and why not surer.
Built from what the analysis stored (verdict, rotor, evidence, baseline strength, second opinion); the
engine's own reason stays on the page for the engineer, below this."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from app.db.models import Analysis, Baseline

SLOW_HZ = 100.0  # below this a logged accelerometer sees the rotors' vibration only aliased and damped
_RATE = re.compile(r" at (\d+(?:\.\d+)?) Hz")
_SIGNAL_WORDS = {"motor_outputs": "the motor outputs", "rotor_line": "the vibration spectrum",
                 "vibe": "the autopilot's vibration level", "accel_level": "the accelerometer level"}


@dataclass(frozen=True)
class Advice:
    verdict: str
    headline: str
    action: str
    sureness: str  # "high", "moderate" or "low": fewer caveats, surer
    # (what, text): thin-baseline, slow-log, little-flight, unconfirmed, configuration
    caveats: tuple[tuple[str, str], ...]


def _motor(rotor: Any) -> str:
    return f", motor {rotor} first" if rotor else ""


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:].rstrip(".") + "."


def _caveats(analysis: Analysis, baseline: Baseline | None) -> list[tuple[str, str]]:
    details = analysis.details or {}
    found = []
    strength = (baseline.details or {}).get("strength") if baseline is not None else None
    if strength and strength.get("thin") and strength.get("advice"):
        found.append(("thin-baseline", "Thin baseline. " + _sentence(strength["advice"])))
    rate = _RATE.search(analysis.stream or "")
    if rate and float(rate.group(1)) < SLOW_HZ:
        found.append(("slow-log", f"The accelerometer is logged at {float(rate.group(1)):.0f} Hz: slow "
                      "logging hides part of the vibration; a log at 100 Hz or more makes the check surer."))
    evidence = details.get("evidence")
    if evidence and evidence.get("used_s", 0) < 2 * evidence.get("needed_s", 0):
        found.append(("little-flight", f"Only {evidence['used_s']:.0f} s of steady flight: a longer hover "
                      "(30 s or more) makes the verdict surer."))
    signals = (details.get("second_opinion") or {}).get("signals", [])
    damaged = analysis.verdict in ("suspect", "fault")
    differ = [_SIGNAL_WORDS.get(s["name"], s["name"]) for s in signals
              if s.get("says") in ("damage", "healthy") and (s["says"] == "damage") != damaged]
    if differ:
        found.append(("unconfirmed", ("Not confirmed by " if damaged else "Questioned by ")
                      + " and ".join(differ) + "."))
    if damaged and any(s["name"] == "rotor_line" and s.get("says") == "damage" for s in signals):
        found.append(("configuration", "A new vibration can also come from a new payload, battery or "
                      "propeller type: if the drone flew loaded differently than in its baseline flights, "
                      "make a baseline for this configuration."))
    return found


def advise(analysis: Analysis | None, baseline: Baseline | None) -> Advice | None:
    """What to do after this analysis; None before there is one, and for a flight without a verdict
    (its reason already says what is missing)."""
    if analysis is None or analysis.verdict not in ("healthy", "suspect", "fault"):
        return None
    rotor = (analysis.details or {}).get("suspect_rotor")
    if analysis.verdict == "fault":
        headline = "Propeller damage found."
        action = (f"Do not fly until the propellers are checked. Inspect every propeller{_motor(rotor)}; "
                  "replace any that is chipped, cracked or bent, then fly a 30 s hover and upload its log "
                  "to confirm the repair.")
    elif analysis.verdict == "suspect":
        headline, action = ("Possible propeller damage.",
                            f"Inspect the propellers before the next flight{_motor(rotor)}. If they look "
                            "fine, fly a 30 s steady hover and upload its log: a second flight confirms or "
                            "clears this.")
    else:
        headline, action = "No sign of propeller damage.", "No action needed."
    caveats = tuple(_caveats(analysis, baseline))
    sureness = "high" if not caveats else "moderate" if len(caveats) == 1 else "low"
    return Advice(analysis.verdict, headline, action, sureness, caveats)
