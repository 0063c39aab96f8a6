"""The reader's hover rules find the hovers the flight plan flew, and nothing else."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from app.analysis.hover import hover_windows
from app.logs import read_log
from tests.sim.conftest import Flight

SETTLE_S = 3.0  # the rules' 2 s settle after a mode change, plus the climb's last half second


@pytest.mark.parametrize(
    "options",
    [{"duration_s": 60.0}, {"duration_s": 90.0, "translate": True, "seed": 2},
     {"duration_s": 60.0, "imu_rate_hz": 25, "hover_mode": "poshold", "seed": 4},
     {"duration_s": 70.0, "altitude_m": 14.0, "frame": "hexa", "wind_mps": 2.5, "seed": 5}],
    ids=["loiter", "two-hovers", "poshold-25hz", "hexa-14m"],
)
def test_windows_match_the_planned_hovers(fly: Callable[..., Flight], options: dict[str, Any]) -> None:
    flight = fly(**options)
    windows = hover_windows(read_log(flight.path))
    planned = flight.summary.hovers_s
    assert len(windows) == len(planned)
    for window, (start, end) in zip(windows, planned, strict=True):
        assert abs(window.start_s - start) < SETTLE_S and abs(window.end_s - end) < SETTLE_S
        assert "altitude-holding mode" in window.reason and "not checked" not in window.reason
