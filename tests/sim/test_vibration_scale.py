"""``vibration_scale`` scales the broadband frame vibration and nothing else, so that detection can be
swept over imbalance against noise (bench/detection_sim.py)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from app.errors import SimulationError
from app.logs import read_log
from app.sim.simulator import FlightOptions, simulate_flight
from tests.sim.conftest import Flight

BASE = {"duration_s": 60.0, "seed": 21, "imu_rate_hz": 25}


def _hover_accel(flight: Flight) -> np.ndarray:
    """IMU 0 accelerometer samples of the first hover, a second in from each end."""
    start, end = flight.summary.hovers_s[0]
    stream = next(s for s in read_log(flight.path).accel if s.source == "IMU" and s.instance == 0)
    inside = (stream.t_s > start + 1.0) & (stream.t_s < end - 1.0)
    return stream.accel_mps2[inside].astype(np.float64)


def test_frame_vibration_scales_linearly_and_dominates_healthy_z(fly: Callable[..., Flight]) -> None:
    quiet, one, two = (_hover_accel(fly(**BASE, vibration_scale=k)) for k in (0.0, 1.0, 2.0))
    # The same draws at every scale: only the frame vibration term changes, in proportion.
    np.testing.assert_allclose(two - quiet, 2.0 * (one - quiet), atol=1e-5)
    ratio = two.std(axis=0) / one.std(axis=0)
    assert ratio[2] == pytest.approx(2.0, rel=0.03)  # z is almost all frame vibration in a healthy hover
    assert np.all((ratio[:2] > 1.5) & (ratio[:2] < 2.0))  # x and y also carry flight motion and rotor lines


def test_scale_out_of_range_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SimulationError, match="vibration_scale"):
        simulate_flight(tmp_path / "bad.bin", FlightOptions(**BASE, vibration_scale=-1.0))
