"""The verdict as an action (app.web.advice), from what an analysis stores."""

from __future__ import annotations

from typing import Any

from app.db.models import Analysis, Baseline
from app.web.advice import advise

EVIDENCE = {"steady_s": 60.0, "windows": 1, "segments": 30, "used_s": 60.0, "needed_s": 16.0}


def _analysis(verdict: str, stream: str = "IMU[0] at 400 Hz", **details: Any) -> Analysis:
    return Analysis(verdict=verdict, reason="engine words", stream=stream,
                    details={"evidence": EVIDENCE, "second_opinion": None, "suspect_rotor": None} | details)


def _baseline(flights: int) -> Baseline:
    advice = "add two more healthy flights" if flights < 3 else None
    return Baseline(details={"strength": {"flights": flights, "thin": flights < 3, "advice": advice}})


def test_a_fault_grounds_the_drone_and_names_the_motor_to_inspect_first() -> None:
    told = advise(_analysis("fault", suspect_rotor=3), _baseline(3))
    assert told is not None and told.headline == "Propeller damage found."
    assert told.action.startswith("Do not fly until the propellers are checked. Inspect every propeller, "
                                  "motor 3 first;")
    assert (told.sureness, told.caveats) == ("high", ())


def test_each_caveat_lowers_how_sure_it_is_and_says_what_would_help() -> None:
    signals = [{"name": "motor_outputs", "says": "healthy"}, {"name": "vibe", "says": "damage"},
               {"name": "accel_level", "says": "no_data"}]
    told = advise(_analysis("suspect", stream="IMU[0] at 25 Hz", second_opinion={"signals": signals},
                            evidence=EVIDENCE | {"used_s": 20.0}), _baseline(1))
    assert told is not None and told.sureness == "low"
    caveats = dict(told.caveats)
    assert list(caveats) == ["thin-baseline", "slow-log", "little-flight", "unconfirmed"]
    assert caveats["thin-baseline"] == "Thin baseline. Add two more healthy flights."
    assert caveats["slow-log"].startswith("The accelerometer is logged at 25 Hz")
    assert caveats["little-flight"].startswith("Only 20 s of steady flight")
    # VIBE agrees with the suspicion; a signal without data says nothing
    assert caveats["unconfirmed"] == "Not confirmed by the motor outputs."
    one = advise(_analysis("healthy", second_opinion={"signals": signals}), _baseline(3))
    assert one is not None and (one.sureness, dict(one.caveats)) == (
        "moderate", {"unconfirmed": "Questioned by the autopilot's vibration level."})


def test_no_advice_without_a_verdict() -> None:
    assert advise(None, None) is None
    assert advise(_analysis("unknown"), None) is None


def test_a_vibration_line_the_baseline_lacks_asks_whether_the_load_changed() -> None:
    signals = [{"name": "rotor_line", "says": "damage"}, {"name": "motor_outputs", "says": "no_data"}]
    told = advise(_analysis("suspect", second_opinion={"signals": signals}), _baseline(3))
    assert told is not None and told.sureness == "moderate"
    (what, words), = told.caveats
    assert what == "configuration" and "payload, battery or propeller type" in words
    healthy = advise(_analysis("healthy", second_opinion={"signals": signals}), _baseline(3))
    assert healthy is not None and "configuration" not in dict(healthy.caveats)
