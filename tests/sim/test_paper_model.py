"""The paper's eq 17 model: Table 1 values, bounded noise with the 100th-step excursion, a fault that only
scales the noise, and no rotor frequency anywhere in its accelerometer signal."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from app.logs import read_log
from app.sim.paper_model import BOUNDED_VARIANCE, MASS_KG, SPIKE_STEP, PaperModel, bounded_normal
from tests.sim.conftest import Flight
from tests.sim.spectra import floor, line, power_spectrum, segments


def test_bounded_normal_stays_within_its_limit() -> None:
    x = bounded_normal(np.random.default_rng(1), (200_000,), 1.0, 2.0)
    assert np.abs(x).max() <= 2.0 and np.abs(x).max() > 1.99
    assert x.var() == pytest.approx(BOUNDED_VARIANCE, rel=0.02)


def test_eq_17_with_table_1() -> None:
    t = np.arange(50_000) / 400.0
    thrust = np.full(t.size, MASS_KG * 9.80665)
    healthy = PaperModel(False).accel(np.random.default_rng(2), t, thrust, (0.0,))
    faulty = PaperModel(True).accel(np.random.default_rng(2), t, thrust, (0.0,))
    assert healthy[:, 2].mean() == pytest.approx(-9.80665, abs=0.005)  # sum K_f omega^2 / m in hover: 1 g
    np.testing.assert_allclose(healthy.std(axis=0), np.sqrt(PaperModel(False).variance()), rtol=0.03)
    ratio = faulty.std(axis=0) / healthy.std(axis=0)
    np.testing.assert_allclose(ratio, [1.5, 1.5, 1.5], rtol=0.03)  # alpha 0.02 -> 0.03, 0.08 -> 0.12
    spike = SPIKE_STEP - 1  # the 100th step of the hover may reach +-5 instead of +-2
    others = np.delete(healthy, spike, axis=0)
    bound = np.array([0.02, 0.02, 0.08]) * 2 / MASS_KG + 0.0039 * 2
    assert (np.abs(others - others.mean(axis=0)) <= bound + 1e-12).all()


def test_paper_flight_has_no_rotor_line(fly: Callable[..., Flight]) -> None:
    """A fault only scales the noise: the accelerometer shows no line at the rotor frequency."""
    flight = fly(duration_s=90.0, seed=3, model="paper", imbalance_gmm=1.0, batch=True)
    start, end = flight.summary.hovers_s[0]
    stream = next(s for s in read_log(flight.path).accel if s.source == "ISBD")
    freq, power = power_spectrum(segments(stream, start + 1, end - 1, 1024), stream.rate_hz)
    f_hz = flight.summary.hover_rotor_hz[0]
    assert f_hz == pytest.approx(np.sqrt(MASS_KG * 9.80665 / 4 / 1e-6) / (2 * np.pi), rel=0.05)
    assert (line(freq, power, f_hz, 6.0) < 1.5 * floor(freq, power, f_hz, 6.0, 100, 250)).all()
