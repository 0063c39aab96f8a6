"""Axis and flight verdicts from similarities and thresholds."""

from __future__ import annotations

from app.analysis.pipeline import with_second_opinion
from app.analysis.rotors import SecondOpinion, Signal
from app.analysis.verdict import AxisScore, flight_verdict


def _axis(similarity: float) -> AxisScore:
    return AxisScore(similarity, threshold=0.5, suspect_below=0.6, group_similarities=(similarity,) * 4,
                     segments=8)


def test_axis_bands() -> None:
    assert _axis(0.49).verdict == "fault"
    assert _axis(0.5).verdict == "suspect"
    assert _axis(0.6).verdict == "healthy"


def test_z_weighs_twice_as_much_as_x_or_y() -> None:
    healthy, fault = _axis(0.9), _axis(0.1)
    suspect = _axis(0.55)
    assert flight_verdict({"x": healthy, "y": healthy, "z": fault})[0] == "fault"
    assert flight_verdict({"x": fault, "y": fault, "z": healthy})[0] == "fault"
    assert flight_verdict({"x": fault, "y": suspect, "z": healthy})[0] == "suspect"
    assert flight_verdict({"x": fault, "y": healthy, "z": healthy})[0] == "suspect"
    assert flight_verdict({"x": healthy, "y": healthy, "z": suspect})[0] == "suspect"
    assert flight_verdict({"x": suspect, "y": suspect, "z": healthy})[0] == "suspect"
    assert flight_verdict({"x": suspect, "y": healthy, "z": healthy})[0] == "healthy"
    verdict, reason = flight_verdict({"x": healthy, "y": healthy, "z": healthy})
    assert verdict == "healthy" and "z: 0.900 vs threshold 0.500 (healthy)" in reason


def test_nothing_scored_is_unknown() -> None:
    assert flight_verdict({})[0] == "unknown"


def _opinion(motor_pct: float | None) -> SecondOpinion:
    says = "no_data" if motor_pct is None else "damage" if motor_pct > 3.5 else "healthy"
    motors = Signal("motor_outputs", motor_pct, 1.0, says, "motor 2 works harder")
    return SecondOpinion((motors, Signal("vibe", None, None, "no_data", "no VIBE")), 2, "motor 2")


def test_only_a_strong_motor_signal_raises_a_healthy_verdict_and_nothing_lowers_one() -> None:
    assert with_second_opinion("healthy", "r", _opinion(4.5)) == (
        "suspect", "r; raised to suspect by the motor outputs alone: motor 2 works harder")
    assert with_second_opinion("healthy", "r", _opinion(3.9)) == ("healthy", "r")  # damage, not enough
    assert with_second_opinion("healthy", "r", _opinion(None)) == ("healthy", "r")
    assert with_second_opinion("suspect", "r", _opinion(9.0)) == ("suspect", "r")  # never to fault
    assert with_second_opinion("fault", "r", _opinion(0.0)) == ("fault", "r")
