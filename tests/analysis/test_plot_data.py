"""The flight page's plot data: envelopes keep every peak, the spectrum finds a line where it is, and real
logs of every format give the plots they can."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.analysis.pipeline import features_for
from app.analysis.plot_data import (
    MAX_BINS,
    MAX_POINTS,
    SPECTROGRAM_BINS,
    envelope,
    plot_data,
    spectrogram,
    spectrum,
)
from app.analysis.segments import Segments
from app.analysis.spectrum import spectrum as engine_spectrum
from app.logs import read_log
from app.logs.model import AccelStream
from tests.conftest import realdata_path


def test_an_envelope_keeps_the_extremes_of_every_bucket() -> None:
    t = np.arange(100_000) / 400.0
    values = np.sin(t)
    values[54_321] = 9.0  # one spike
    times, low, high = envelope(t, values, points=1000)
    assert times.size == low.size == high.size == 1000
    assert high.max() == 9.0 and low.min() == pytest.approx(-1.0, abs=1e-6)
    short_t, short_low, short_high = envelope(t[:500], values[:500], points=1000)
    assert short_t.size == 500 and short_low is short_high  # few samples: all of them, once


def test_the_spectrum_puts_a_line_at_its_frequency() -> None:
    rate = 400.0
    t = np.arange(40 * 800) / rate
    signal = 0.5 * np.sin(2 * np.pi * 96.0 * t) + np.random.default_rng(1).normal(0, 0.05, t.size)
    noise = np.random.default_rng(2).normal(0, 0.05, (3, 40, 800))
    segments = Segments("IMU", 0, rate, {"x": signal.reshape(40, 800), "y": noise[1], "z": noise[2]})
    kept = engine_spectrum(segments)
    assert kept is not None and kept.segments == 40
    freqs, density = spectrum(kept)
    assert freqs.size <= MAX_BINS and density.shape == (3, freqs.size)
    assert freqs[np.argmax(density[0])] == pytest.approx(96.0, abs=1.0)
    assert density[0].max() > 100 * density[1].max()  # the line is on x alone


@pytest.mark.realdata
@pytest.mark.parametrize(("name", "expected"), [
    ("propcut/25_mm_cut_hover_1.BIN", {"accel", "spectrum", "vibe", "motors", "altitude"}),
    ("octo/octo_healthy_02.BIN", {"accel", "spectrum", "vibe"}),
    ("ulog/13.ulg", {"accel", "spectrum"}),
    ("tlog/mission1_2018-09-17_16-44-06.tlog", {"accel", "vibe", "motors", "altitude"}),  # 1 Hz: no spectrum
])
def test_real_logs_give_the_plots_they_hold(name: str, expected: set[str]) -> None:
    log = read_log(realdata_path(name))
    data = plot_data(log, features_for(log, None))
    json.dumps(data, allow_nan=False)  # what the store keeps
    held = {k for k in ("accel", "spectrum", "vibe", "motors", "altitude") if data[k] is not None}
    assert held == expected
    assert (data["spectrogram"] is not None) == name.startswith("ulog")  # the others log 25 Hz or less
    accel = data["accel"]
    assert len(accel["x"]["t"]) <= MAX_POINTS and len(accel["x"]["min"]) == len(accel["x"]["t"])
    z = accel["z"]
    middle = (np.array(z["min"]) + np.array(z.get("max", z["min"]))) / 2
    assert abs(float(np.median(middle))) < 5.0  # about its median: gravity (9.8) left out
    if data["motors"] is not None and name.startswith("propcut"):
        assert data["motors"]["channels"] == ["motor 1", "motor 2", "motor 3", "motor 4"]  # a quad of 14
    assert len(data["params"]) > 10 or name.startswith("tlog")
    messages = data.get("messages")
    assert messages is not None and messages["total"] >= len(messages["rows"]) > 0
    t, first = messages["rows"][0]
    assert t is None or t > -1.0  # a PX4 log may hold a message stamped just before its first sample
    assert first and all(isinstance(text, str) for _, text in messages["rows"])


@pytest.mark.realdata
@pytest.mark.parametrize(("name", "first"), [
    ("propcut/good_prop_hover_1.BIN", "ArduCopter V4.1.3 (2fb939a1)"),
    ("tlog/mission1_2018-09-17_16-44-06.tlog", "APM:Copter V3.5.7 (b11c6af3)"),
    ("ulog/sample_log_small.ulg", "[commander] Takeoff detected"),
])
def test_the_autopilots_messages_are_kept_in_order_with_their_times(name: str, first: str) -> None:
    log = read_log(realdata_path(name))
    assert log.messages and log.messages[0][1] == first
    times = [t for t, _ in log.messages if t is not None]
    assert times == sorted(times) and 0.0 <= times[0] and times[-1] <= log.duration_s + 1.0
    assert not read_log(realdata_path("csv/hexaF550_M1_Hnominal_inertial.csv")).messages


def test_a_spectrogram_shows_a_line_where_and_when_it_is() -> None:
    rate = 400.0
    t = np.arange(0.0, 60.0, 1 / rate)
    rng = np.random.default_rng(3)
    accel = rng.normal(0.0, 0.05, (t.size, 3))
    accel[t >= 30.0, 0] += np.sin(2 * np.pi * 96.0 * t[t >= 30.0])  # a line from 30 s on
    stream = AccelStream("IMU", 0, t, accel.astype(np.float32))
    sg = spectrogram(stream)
    assert sg is not None and sg["window_s"] == pytest.approx(1.0)
    assert len(sg["t"]) == 60 and len(sg["f"]) <= SPECTROGRAM_BINS
    db, f = np.array(sg["db"]), np.array(sg["f"])
    line = int(np.argmin(np.abs(f - 96.0)))
    late, early = np.array(sg["t"]) > 31.0, np.array(sg["t"]) < 29.0
    assert (db[late].argmax(axis=1) == line).all() and db[late, line].min() > db[early, line].max() + 20
    assert spectrogram(AccelStream("IMU", 0, t[::16], accel[::16].astype(np.float32))) is None  # 25 Hz
