"""The vibration spectrum of a flight's steady segments, and the line a damaged rotor adds to it.

A chipped or cut propeller is an imbalance that turns with its rotor: it shakes the frame at the rotor's
frequency (or, in a slowly logged stream, at that frequency's alias), so the spectrum grows a line there
that the healthy baseline does not have. Rotor speed moves with payload, battery and air density, and a
healthy propeller has a small line of its own, so the flight's spectrum is compared with the strongest
baseline power within ``LINE_TOLERANCE`` of each frequency: a healthy line that moved is matched, a line
that grew is not.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from app.analysis.segments import AXES, Segments, evenly

F64 = npt.NDArray[np.float64]
# Rotor speed scales with the root of the thrust: a payload of +25 % moves it by 12 %.
LINE_TOLERANCE = 0.12
# Below this the spectrum holds the flight's own motion (control, wind), not the rotors' vibration.
LINE_MIN_HZ = 20.0
SMOOTH_BINS = 3  # 1.5 Hz with 2 s segments: a rotor line wanders by about that within a hover
MAX_BINS = 1024  # kept per axis; batch-sampled kHz streams are averaged down to this
MAX_SEGMENTS = 128  # averaged, evenly spread over the flight, as many as a flight is scored on
SAME_RATE = 0.02  # spectra whose bands end further apart than this were logged at other rates: the
# rotors' aliases fall elsewhere, so they are not compared
# Below this Nyquist frequency (a stream under 160 Hz) a multirotor's rotor lines (50-200 Hz) reach the
# log only as aliases, which a change of rotor speed of a few percent moves across the whole band: the
# flight is compared with the baseline's strongest power anywhere in the band, not near each frequency.
ALIASED_BELOW_HZ = 80.0
TINY = 1e-12  # (m/s^2)^2/Hz: the least background a ratio is taken against


@dataclass(frozen=True)
class Spectrum:
    """Power spectral density per axis ((m/s^2)^2/Hz), bins ``step_hz`` apart from ``first_hz``."""

    step_hz: float
    power: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]
    segments: int
    first_hz: float = 0.0  # the first bin's centre: above 0 where bins were averaged together

    @property
    def freq_hz(self) -> F64:
        return self.first_hz + np.arange(len(self.power[0]), dtype=np.float64) * self.step_hz

    @property
    def top_hz(self) -> float:
        return self.first_hz + (len(self.power[0]) - 1) * self.step_hz

    def array(self) -> F64:
        return np.asarray(self.power, np.float64)

    def to_dict(self) -> dict[str, Any]:
        return {"step_hz": self.step_hz, "first_hz": self.first_hz, "segments": self.segments,
                "power": [list(axis) for axis in self.power]}

    @staticmethod
    def from_dict(d: dict[str, Any]) -> Spectrum:
        x, y, z = (tuple(float(p) for p in axis) for axis in d["power"])
        return Spectrum(float(d["step_hz"]), (x, y, z), int(d["segments"]), float(d.get("first_hz", 0.0)))


def _of(step_hz: float, power: F64, segments: int, first_hz: float = 0.0) -> Spectrum:
    x, y, z = (tuple(row.tolist()) for row in power)
    return Spectrum(step_hz, (x, y, z), segments, first_hz)


def same_rate(a: Spectrum, b: Spectrum) -> bool:
    return abs(a.top_hz - b.top_hz) <= SAME_RATE * max(a.top_hz, b.top_hz)


def spectrum(segments: Segments) -> Spectrum | None:
    """Welch's estimate over the segments (each its own mean removed, a Hann window); None without any."""
    segments = evenly(segments, MAX_SEGMENTS)
    count, samples = segments.axes["z"].shape
    if not count or samples < 8:
        return None
    window = np.hanning(samples)
    scale = 2.0 / (segments.rate_hz * float(window @ window))  # one-sided density
    power = np.empty((len(AXES), samples // 2 + 1))
    for k, axis in enumerate(AXES):
        data = segments.axes[axis]
        spec = np.fft.rfft((data - data.mean(axis=1, keepdims=True)) * window, axis=1)
        power[k] = (spec.real**2 + spec.imag**2).mean(axis=0) * scale
    step, first = segments.rate_hz / samples, 0.0
    factor = -(-power.shape[1] // MAX_BINS)
    if factor > 1:
        usable = power.shape[1] // factor * factor
        power = power[:, :usable].reshape(len(AXES), -1, factor).mean(axis=2)
        first, step = (factor - 1) / 2 * step, step * factor  # each bin at the centre of those it averages
    return _of(step, power, count, first)


def _on(spec: Spectrum, freq: F64) -> F64:
    return np.array([np.interp(freq, spec.freq_hz, row) for row in spec.array()])


def combine(spectra: list[tuple[Spectrum, float]]) -> Spectrum | None:
    """A baseline's spectrum: its flights' densities weighted by their steady seconds, on the first's bins;
    None when the flights were logged at other rates."""
    if not spectra or not all(same_rate(s, spectra[0][0]) for s, _ in spectra):
        return None
    first = spectra[0][0]
    freq = first.freq_hz
    weights = np.array([w for _, w in spectra]) if sum(w for _, w in spectra) > 0 else None
    power = np.average([_on(s, freq) for s, _ in spectra], axis=0, weights=weights)
    return _of(first.step_hz, power, sum(s.segments for s, _ in spectra), first.first_hz)


@dataclass(frozen=True)
class Line:
    ratio: float  # level / baseline
    axis: str
    freq_hz: float
    # amplitude densities (m/s^2/sqrt(Hz)), each with the baseline's median background over the band
    # added: the flight's there, the baseline's strongest within the tolerance
    level: float
    baseline: float


def _smooth(power: F64) -> F64:
    kernel = np.ones(SMOOTH_BINS) / SMOOTH_BINS
    return np.array([np.convolve(row, kernel, mode="same") for row in power])


def strongest_line(flight: Spectrum, baseline: Spectrum) -> Line | None:
    """Where the flight's spectrum rises most above the baseline's, over the rotors' band.

    Each density gets the baseline's median over the band added, so that a bin where the baseline is
    nearly silent does not turn noise into a large ratio. None when the two were logged at other rates
    (a rotor's alias falls elsewhere in each), or the numbers are not finite."""
    if not same_rate(flight, baseline):
        return None
    freq = flight.freq_hz
    band = freq >= min(LINE_MIN_HZ, flight.top_hz / 2)
    mine, ref = _smooth(flight.array()), _smooth(_on(baseline, freq))
    lo = np.searchsorted(freq, freq * (1 - LINE_TOLERANCE) - flight.step_hz, side="left")
    hi = np.searchsorted(freq, freq * (1 + LINE_TOLERANCE) + flight.step_hz, side="right")
    spans = list(zip(lo.tolist(), hi.tolist(), strict=True))
    if flight.top_hz < ALIASED_BELOW_HZ:  # a rotor's line is an alias: it moves anywhere in the band
        spans = [(int(np.flatnonzero(band)[0]), freq.size)] * freq.size
    nearby = np.array([[row[a:b].max() for a, b in spans] for row in ref])
    floor = np.maximum(np.median(ref[:, band], axis=1, keepdims=True), TINY)
    level, base = np.sqrt(mine[:, band] + floor), np.sqrt(nearby[:, band] + floor)
    if not (np.isfinite(level).all() and np.isfinite(base).all()):
        return None
    ratio = level / base
    k, i = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    at = int(np.flatnonzero(band)[i])
    return Line(float(ratio[k, i]), AXES[k], float(freq[at]), float(level[k, i]), float(base[k, i]))
