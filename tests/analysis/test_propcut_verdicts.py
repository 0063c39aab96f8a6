"""The acceptance of the shipped defaults on the labelled real flights (realdata/propcut).

Baseline good_prop_hover_1: the second healthy flight must not be a fault and every cut propeller must
be at least suspect. The other way round (baseline good_prop_hover_2) must hold too, so the defaults do
not depend on which healthy flight happens to be the baseline.
"""

from __future__ import annotations

import pytest

from app.analysis.pipeline import Baseline, analyze_flight, build_baseline
from app.logs import read_log
from tests.conftest import realdata_path

CUTS = ("5_mm_cut_hover_1", "10_mm_cut_hover_1", "20_mm_cut_hover_1", "25_mm_cut_hover_1")


def _baseline(name: str) -> Baseline:
    return build_baseline([read_log(realdata_path(f"propcut/{name}.BIN"))])


@pytest.fixture(scope="module", params=[("good_prop_hover_1", "good_prop_hover_2"),
                                        ("good_prop_hover_2", "good_prop_hover_1")], ids=["base1", "base2"])
def pair(request: pytest.FixtureRequest) -> tuple[Baseline, str]:
    base, other = request.param
    return _baseline(base), other


def test_the_other_healthy_flight_is_not_a_fault(pair: tuple[Baseline, str]) -> None:
    baseline, other = pair
    result = analyze_flight(read_log(realdata_path(f"propcut/{other}.BIN")), baseline)
    assert result.verdict in {"healthy", "suspect"}, result.reason


@pytest.mark.parametrize("cut", CUTS)
def test_every_cut_propeller_is_suspect_or_fault(pair: tuple[Baseline, str], cut: str) -> None:
    baseline, _ = pair
    result = analyze_flight(read_log(realdata_path(f"propcut/{cut}.BIN")), baseline)
    assert result.verdict in {"suspect", "fault"}, result.reason
    assert result.axes["z"].similarity < result.axes["z"].suspect_below, result.reason
