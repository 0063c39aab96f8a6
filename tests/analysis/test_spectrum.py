"""The vibration spectrum of the steady segments: a line a damaged rotor adds stands out against the
baseline; a healthy line that moved with rotor speed, or broadband noise that grew a little, does not."""

from __future__ import annotations

import json
from functools import cache

import numpy as np
import pytest

from app.analysis.pipeline import analyze_flight, build_baseline
from app.analysis.rotors import LINE_DAMAGE_RATIO, RotorSummary, second_opinion
from app.analysis.segments import AXES, Segments, cut_segments, segment_length
from app.analysis.spectrum import MAX_BINS, Spectrum, combine, spectrum, strongest_line
from app.logs import read_log
from app.logs.model import AccelStream
from tests.conftest import realdata_path

RATE = 400.0


def _segments(lines: dict[str, tuple[float, float]], noise: float = 0.3, count: int = 30, seed: int = 0,
              rate: float = RATE, seconds: float = 2.0) -> Segments:
    """``lines[axis] = (frequency, amplitude)``: a sinusoid over white noise on that axis."""
    rng = np.random.default_rng(seed)
    samples = int(seconds * rate)
    t = (np.arange(count * samples) / rate).reshape(count, samples)
    axes = {}
    for axis in AXES:
        data = rng.normal(0.0, noise, (count, samples))
        if axis in lines:
            freq, amp = lines[axis]
            data += amp * np.sin(2 * np.pi * freq * t + rng.uniform(0, 2 * np.pi))
        axes[axis] = data
    return Segments("IMU", 0, rate, axes)


def _spec(segments: Segments) -> Spectrum:
    out = spectrum(segments)
    assert out is not None
    return out


def test_the_density_of_white_noise_is_its_variance_over_the_band() -> None:
    spec = _spec(_segments({}, noise=0.5, count=60))
    inner = spec.array()[:, 5:-5]
    assert np.median(inner) == pytest.approx(0.25 / (RATE / 2), rel=0.1)
    assert spec.step_hz == pytest.approx(0.5) and spec.segments == 60


def test_a_line_the_baseline_lacks_stands_out_on_its_axis_and_frequency() -> None:
    base = _spec(_segments({"x": (96.0, 0.05)}, seed=1))
    flight = _spec(_segments({"x": (96.0, 0.05), "y": (71.0, 0.4)}, seed=2))
    line = strongest_line(flight, base)
    assert line is not None
    assert line.axis == "y" and line.freq_hz == pytest.approx(71.0, abs=1.0)
    assert line.ratio > 2 * LINE_DAMAGE_RATIO and line.level > line.baseline


def test_a_healthy_line_that_moved_with_rotor_speed_is_matched() -> None:
    base = _spec(_segments({"x": (90.0, 0.4), "y": (90.0, 0.4)}, seed=3))
    moved = _spec(_segments({"x": (98.0, 0.4), "y": (98.0, 0.4)}, seed=4))  # +9 %: a heavier battery
    line = strongest_line(moved, base)
    assert line is not None and line.ratio < LINE_DAMAGE_RATIO


def test_broadband_vibration_a_third_stronger_is_not_a_line() -> None:
    base = _spec(_segments({}, noise=0.3, seed=5))
    flight = _spec(_segments({}, noise=0.4, seed=6))
    line = strongest_line(flight, base)
    assert line is not None and 1.1 < line.ratio < LINE_DAMAGE_RATIO


def test_baselines_of_other_bins_compare_and_combine_by_steady_seconds() -> None:
    a = _spec(_segments({"z": (50.0, 0.2)}, seed=7))
    b = _spec(_segments({"z": (50.0, 0.2)}, seed=8, rate=401.0, seconds=1.9))  # another stream: other bins
    assert a.step_hz != b.step_hz
    both = combine([(a, 30.0), (b, 10.0)])
    assert both is not None and both.step_hz == a.step_hz and both.segments == a.segments + b.segments
    expected = 0.75 * a.array() + 0.25 * np.array([np.interp(a.freq_hz, b.freq_hz, r) for r in b.array()])
    assert np.allclose(both.array(), expected)
    line = strongest_line(b, a)
    assert line is not None and line.ratio < LINE_DAMAGE_RATIO
    assert combine([]) is None


def test_a_fast_batch_stream_is_kept_at_a_bounded_size_and_round_trips() -> None:
    spec = _spec(_segments({"x": (300.0, 0.3)}, rate=2000.0, count=4))
    assert len(spec.power[0]) <= MAX_BINS
    assert spec.freq_hz[int(np.argmax(spec.power[0]))] == pytest.approx(300.0, abs=2 * spec.step_hz)
    assert Spectrum.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec


def test_no_segments_no_spectrum_and_an_old_baseline_says_so() -> None:
    assert spectrum(_segments({}, count=0)) is None
    flight = RotorSummary(40.0, None, None, (0.2, 0.2, 0.2), _spec(_segments({}, seed=9)))
    base = RotorSummary(40.0, None, None, (0.2, 0.2, 0.2))  # built by engine 0.4: no spectrum
    line = next(s for s in second_opinion(flight, base, 4).signals if s.name == "rotor_line")
    assert line.says == "no_data" and "build it again" in line.text


def test_a_slow_stream_compares_the_upper_half_of_its_band() -> None:
    base = _spec(_segments({}, rate=25.0, seed=10))
    flight = _spec(_segments({"x": (8.0, 0.5)}, rate=25.0, seed=11))  # an alias of a rotor line
    line = strongest_line(flight, base)
    assert line is not None and line.freq_hz == pytest.approx(8.0, abs=1.0) and line.ratio > LINE_DAMAGE_RATIO
    low = _spec(_segments({"x": (3.0, 0.5)}, rate=25.0, seed=12))  # flight motion, not a rotor
    line = strongest_line(low, base)
    assert line is not None and line.ratio < LINE_DAMAGE_RATIO


def test_a_few_dropped_samples_do_not_shorten_every_segment() -> None:
    t = np.arange(0.0, 60.0, 1 / 200)
    t = np.delete(t, [1000, 1018, 1036, 1054, 1072, 1090])  # six gaps close together, as a real CSV has
    stream = AccelStream("CSV", 0, t, np.zeros((t.size, 3), np.float32))
    assert segment_length(stream, 2.0) == 400


# Real flights: the CSV airframes at about 200 Hz, where the rotors' lines lie inside the logged band.

@cache
def _csv(name: str):  # type: ignore[no-untyped-def]
    return read_log(realdata_path(f"csv/{name}.csv"))


@pytest.mark.realdata
@pytest.mark.parametrize(("healthy", "damaged"), [
    ("hexaF550_M1_Hnominal_inertial", "hexaF550_M1_Hasymm10_inertial"),
    ("quadcarbono_M1_Hnominal_corto_inertial", "quadcarbono_M1_Hasymm164_inertial"),
])
def test_a_chipped_prop_raises_the_flight_through_its_vibration_line(healthy: str, damaged: str) -> None:
    result = analyze_flight(_csv(damaged), build_baseline([_csv(healthy)]))
    assert result.second is not None
    line = next(s for s in result.second.signals if s.name == "rotor_line")
    assert line.says == "damage" and line.value is not None and line.value > LINE_DAMAGE_RATIO, line.text
    assert result.verdict == "suspect", result.reason  # a one-flight baseline: never a fault
    assert "vibration spectrum" in result.reason


@pytest.mark.realdata
@pytest.mark.parametrize("name", ["hexaF550_M1_Hnominal_inertial", "quadcarbono_M1_Hnominal_corto_inertial"])
def test_one_half_of_a_healthy_flight_has_no_line_the_other_lacks(name: str) -> None:
    log = _csv(name)
    stream = log.best_accel()
    assert stream is not None
    from app.analysis.hover import hover_windows

    windows = hover_windows(log)
    segs = cut_segments(stream, windows, segment_length(stream, 2.0))
    half = len(segs) // 2
    first, second = (Segments(segs.source, segs.instance, segs.rate_hz,
                              {a: d[sl] for a, d in segs.axes.items()})
                     for sl in (slice(0, half), slice(half, None)))
    for a, b in ((first, second), (second, first)):
        line = strongest_line(_spec(a), _spec(b))
        assert line is not None and line.ratio < LINE_DAMAGE_RATIO, line


def test_spectra_logged_at_other_rates_are_not_compared() -> None:
    base = _spec(_segments({"x": (96.0, 0.05)}, seed=13))
    faster = _spec(_segments({"x": (96.0, 0.05)}, seed=14, rate=1000.0, seconds=0.8))  # 800 samples too
    assert strongest_line(faster, base) is None and combine([(base, 10.0), (faster, 10.0)]) is None
    flight = RotorSummary(40.0, None, None, (0.2, 0.2, 0.2), faster)
    line = next(s for s in second_opinion(flight, RotorSummary(40.0, None, None, (0.2,) * 3, base), 4).signals
                if s.name == "rotor_line")
    assert line.says == "no_data" and "another rate" in line.text


def test_a_silent_baseline_gives_a_finite_ratio() -> None:
    silent = Segments("IMU", 0, RATE, {a: np.zeros((20, 800)) for a in AXES})
    line = strongest_line(_spec(_segments({}, seed=15)), _spec(silent))
    assert line is not None and np.isfinite(line.ratio) and line.ratio > LINE_DAMAGE_RATIO
    again = strongest_line(_spec(silent), _spec(silent))
    assert again is not None and again.ratio == 1.0


def test_averaged_bins_are_labelled_at_their_centres() -> None:
    spec = _spec(_segments({"x": (300.0, 0.3)}, rate=4000.0, count=4))
    factor = round(spec.step_hz / (4000.0 / 8000))
    assert factor > 1 and spec.first_hz == pytest.approx((factor - 1) / 2 * 0.5)
    assert spec.freq_hz[int(np.argmax(spec.power[0]))] == pytest.approx(300.0, abs=spec.step_hz / 2)


def test_in_a_slow_stream_an_alias_that_moved_across_the_band_is_matched() -> None:
    base = _spec(_segments({"x": (7.0, 0.5)}, rate=25.0, seed=16))
    moved = _spec(_segments({"x": (11.0, 0.5)}, rate=25.0, seed=17))  # the rotor a few % faster
    line = strongest_line(moved, base)
    assert line is not None and line.ratio < LINE_DAMAGE_RATIO
    grown = _spec(_segments({"x": (11.0, 1.5)}, rate=25.0, seed=18))  # three times the amplitude
    line = strongest_line(grown, base)
    assert line is not None and line.ratio > LINE_DAMAGE_RATIO
    # a rotor line itself (a 400 Hz stream) moving that far is a new line: not the baseline's
    fast_base = _spec(_segments({"x": (60.0, 0.5)}, seed=19))
    fast_moved = _spec(_segments({"x": (95.0, 0.5)}, seed=20))
    line = strongest_line(fast_moved, fast_base)
    assert line is not None and line.ratio > LINE_DAMAGE_RATIO
