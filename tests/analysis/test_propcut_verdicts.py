"""The shipped defaults on the labelled real quad (realdata/propcut), with every baseline of one or two
of its healthy flights, as bench/evaluation.py scores them.

What holds: no healthy flight is ever a fault, at most one healthy scoring in nine is suspect, against
good_prop_hover_2 and against both hovers every cut propeller is flagged, and both 25 mm flights are
flagged against every baseline. What does not: the healthy straight-line flight looks like the cut
flights to the accelerometer (less vibration, more throttle), so against baselines that hold it the
snowflakes miss the cuts; the motor outputs then catch the 5, 10 and 25 mm cuts against most of them,
the 20 mm cut not (docs/method.md has the numbers).
"""

from __future__ import annotations

import itertools
from functools import cache

import pytest

from app.analysis.pipeline import Baseline, FlightResult, analyze_flight, build_baseline
from app.logs import FlightLog, read_log
from tests.conftest import realdata_path

HEALTHY = ("good_prop_hover_1", "good_prop_hover_2", "good_prop_straight_line_1")
CUTS = ("5_mm_cut_hover_1", "10_mm_cut_hover_1", "20_mm_cut_hover_1", "25_mm_cut_hover_1",
        "25_mm_cut_straight_line_1")
BASELINES = [c for k in (1, 2) for c in itertools.combinations(HEALTHY, k)]


@cache
def _log(name: str) -> FlightLog:
    return read_log(realdata_path(f"propcut/{name}.BIN"))


@cache
def _baseline(names: tuple[str, ...]) -> Baseline:
    return build_baseline([_log(n) for n in names])


def _score(names: tuple[str, ...], flight: str) -> FlightResult:
    return analyze_flight(_log(flight), _baseline(names))


@pytest.mark.realdata
def test_no_healthy_flight_is_a_fault_with_any_baseline_of_one_or_two_flights() -> None:
    verdicts = {(b, h): _score(b, h).verdict for b in BASELINES for h in HEALTHY if h not in b}
    assert len(verdicts) == 9
    assert "fault" not in verdicts.values(), verdicts
    assert sum(v == "suspect" for v in verdicts.values()) <= 1, verdicts
    assert "unknown" not in verdicts.values(), verdicts


@pytest.mark.realdata
@pytest.mark.parametrize(("names", "cuts"), [(("good_prop_hover_2",), CUTS),
                                             (("good_prop_hover_1", "good_prop_hover_2"), CUTS)],
                         ids=["hover2", "both_hovers"])
def test_the_cut_propellers_are_flagged_against_a_baseline_of_hovers(names: tuple[str, ...],
                                                                       cuts: tuple[str, ...]) -> None:
    for cut in cuts:
        result = _score(names, cut)
        # a baseline of fewer than three flights is thin: suspect at most, and the reason says why
        assert result.verdict == "suspect", (cut, result.reason)
        assert _baseline(names).thin and "add" in str(_baseline(names).strength()["advice"])


@pytest.mark.realdata
@pytest.mark.parametrize("names", BASELINES, ids=lambda b: "+".join(n.removeprefix("good_prop_") for n in b))
def test_both_25_mm_flights_are_flagged_against_every_baseline(names: tuple[str, ...]) -> None:
    for cut in CUTS[3:]:
        assert _score(names, cut).verdict == "suspect", (cut, _score(names, cut).reason)


@pytest.mark.realdata
def test_the_motor_outputs_alone_raise_the_small_cuts_the_snowflakes_miss() -> None:
    """Against the straight-line flight the snowflakes call the 5 and 10 mm cuts healthy; motor 4 works
    4.3-4.4 % harder than in that baseline, and the reason says the motor outputs raised the verdict."""
    for cut in CUTS[:2]:
        result = _score(("good_prop_straight_line_1",), cut)
        assert result.verdict == "suspect" and "raised to suspect by the motor outputs alone" in result.reason
        assert result.second is not None and result.second.suspect_rotor == 4


@pytest.mark.realdata
@pytest.mark.parametrize("names", BASELINES, ids=lambda b: "+".join(n.removeprefix("good_prop_") for n in b))
def test_the_rotor_named_on_the_20_and_25_mm_flights_is_the_same(names: tuple[str, ...]) -> None:
    rotors = {cut: _score(names, cut).second for cut in CUTS[2:]}
    assert all(r is not None for r in rotors.values())
    assert {r.suspect_rotor for r in rotors.values() if r is not None} == {1}, rotors
