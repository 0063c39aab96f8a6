"""What a flight's page plots, made by the worker while it has the log (the web server reads no logs):
the accelerometer per axis, its vibration spectrum over the steady stretches, VIBE and clipping, motor
outputs, altitude, the flight modes and the parameters. Long series are cut to min/max envelopes of
``MAX_POINTS`` buckets, so a page stays small and quick on a phone and zooming still shows every peak."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from app.analysis.features import FlightFeatures
from app.analysis.segments import AXES, contiguous_runs, segment_length
from app.analysis.spectrum import Spectrum
from app.logs.model import AccelStream, FlightLog, Series

F64 = npt.NDArray[np.float64]
FORMAT = 1
MAX_POINTS = 1500  # buckets per series
MAX_BINS = 256  # spectrum bins
# A spectrogram needs the rotors' band, or a fair part of its aliases: not telemetry's few hertz.
MIN_SPECTROGRAM_HZ = 50.0
SPECTROGRAM_COLUMNS = 480  # at most, evenly spread over the flight
SPECTROGRAM_BINS = 128
SPECTROGRAM_CHUNK = 32  # windows transformed at a time
MAX_MESSAGES = 1000  # the first ones: boot, arming and the first failsafes are what a crew looks for


def _rounded(values: F64, decimals: int) -> list[float | None]:
    """JSON numbers to ``decimals`` places, plenty for a plot; NaN becomes a gap."""
    rounded = np.round(values, decimals)
    finite = np.isfinite(rounded)
    if finite.all():
        out: list[float | None] = rounded.tolist()
        return out
    return [v if ok else None for v, ok in zip(rounded.tolist(), finite.tolist(), strict=True)]


def envelope(t: F64, values: F64, points: int = MAX_POINTS) -> tuple[F64, F64, F64]:
    """Bucket start times and each bucket's min and max (all samples when there are no more than
    ``points``); ``values`` is (n,)."""
    if t.size <= points:
        return t, values, values
    edges = np.linspace(0, t.size, points + 1).astype(np.intp)
    starts = edges[:-1]
    return t[starts], np.minimum.reduceat(values, starts), np.maximum.reduceat(values, starts)


def _series(t: F64, values: F64, decimals: int) -> dict[str, Any]:
    times, low, high = envelope(t, values)
    out: dict[str, Any] = {"t": _rounded(times, 3), "min": _rounded(low, decimals)}
    if high is not low:
        out["max"] = _rounded(high, decimals)
    return out


def spectrum(spec: Spectrum) -> tuple[F64, F64]:
    """The spectrum the features keep (the one the vibration-line signal compares), merged into at most
    ``MAX_BINS`` bins: frequencies (Hz) and power density per axis ((m/s^2)^2/Hz, shape (3, bins))."""
    freqs, power = spec.freq_hz, spec.array()
    merge = int(np.ceil(freqs.size / MAX_BINS))
    if merge > 1:
        usable = freqs.size // merge * merge
        freqs = freqs[:usable].reshape(-1, merge).mean(axis=1)
        power = power[:, :usable].reshape(len(AXES), -1, merge).mean(axis=2)
    return freqs, power


def spectrogram(stream: AccelStream) -> dict[str, Any] | None:
    """The vibration over the whole log: power of the three axes together (dB re 1 (m/s^2)^2/Hz) in
    1 s Hann windows (a batch's length where batches are shorter), at most ``SPECTROGRAM_COLUMNS`` of
    them evenly spread, none across a gap. None for a stream too slow or too short."""
    rate = stream.rate_hz
    length = segment_length(stream, 1.0) if rate >= MIN_SPECTROGRAM_HZ else 0
    if length < 16:
        return None
    starts, ends = contiguous_runs(stream.t_s, rate)
    first = np.concatenate([np.arange(a, b - length + 1, length) for a, b in zip(starts, ends, strict=True)])
    if not first.size:
        return None
    if first.size > SPECTROGRAM_COLUMNS:
        first = first[np.linspace(0, first.size - 1, SPECTROGRAM_COLUMNS).round().astype(np.intp)]
    window = np.hanning(length)
    power = np.empty((first.size, length // 2 + 1))
    for lo in range(0, first.size, SPECTROGRAM_CHUNK):  # a few at a time: kHz windows are large
        chunk = first[lo : lo + SPECTROGRAM_CHUNK]
        pieces = stream.accel_mps2[chunk[:, None] + np.arange(length)].astype(np.float64)  # (n, samples, 3)
        pieces -= pieces.mean(axis=1, keepdims=True)
        spec = np.fft.rfft(pieces * window[None, :, None], axis=1)
        power[lo : lo + chunk.size] = (spec.real**2 + spec.imag**2).sum(axis=2)
    power *= 2.0 / (rate * float(window @ window))
    freqs = np.asarray(np.fft.rfftfreq(length, 1.0 / rate), np.float64)
    merge = int(np.ceil(freqs.size / SPECTROGRAM_BINS))
    if merge > 1:
        usable = freqs.size // merge * merge
        freqs = freqs[:usable].reshape(-1, merge).mean(axis=1)
        power = power[:, :usable].reshape(power.shape[0], -1, merge).mean(axis=2)
    db = np.round(10 * np.log10(np.maximum(power, 1e-12))).astype(int)
    centres = stream.t_s[first] + (length / 2) / rate
    return {"name": f"{stream.source}[{stream.instance}]", "rate_hz": round(rate, 2),
            "window_s": round(length / rate, 4), "t": _rounded(centres, 3), "f": _rounded(freqs, 2),
            "db": db.tolist()}


def _accel(stream: AccelStream) -> dict[str, Any]:
    """Each axis about its median: gravity would put z 10 m/s^2 away and squash the vibration."""
    values = stream.accel_mps2.astype(np.float64)
    values -= np.median(values, axis=0)
    return {"name": f"{stream.source}[{stream.instance}]", "rate_hz": round(stream.rate_hz, 2),
            **{axis: _series(stream.t_s, values[:, i], 3) for i, axis in enumerate(AXES)}}


def _channels(series: Series, names: tuple[str, ...], decimals: int) -> dict[str, Any]:
    values = series.values if series.values.ndim == 2 else series.values[:, None]
    return {name: _series(series.t_s, values[:, i].astype(np.float64), decimals)
            for i, name in enumerate(names) if i < values.shape[1]}


def _motors(pwm: Series, motors: int | None) -> dict[str, Any] | None:
    """The frame's motors (the first ``motors`` outputs; without a frame, the outputs that move)."""
    values = pwm.values if pwm.values.ndim == 2 else pwm.values[:, None]
    count = values.shape[1]
    used = list(range(min(motors, count))) if motors else [
        i for i in range(count) if np.nanmax(values[:, i]) - np.nanmin(values[:, i]) > 1.0]
    if not used:
        return None
    names = tuple(f"motor {i + 1}" for i in used)
    picked = Series(pwm.name, pwm.t_s, values[:, used], pwm.unit, names)
    return {"unit": pwm.unit, "channels": list(names), **_channels(picked, names, 1)}


def plot_data(log: FlightLog, features: FlightFeatures) -> dict[str, Any]:
    """The flight page's plots as JSON-ready data."""
    used = next((s for s in log.accel if (s.source, s.instance) == features.stream), log.best_accel())
    out: dict[str, Any] = {"format": FORMAT, "duration_s": round(log.duration_s, 3),
                           "accel": _accel(used) if used is not None and len(used) else None,
                           "modes": [[round(m.start_s, 3), round(m.end_s, 3), m.name] for m in log.modes],
                           "spectrum": None, "vibe": None, "motors": None, "altitude": None,
                           "spectrogram": spectrogram(used) if used is not None and len(used) > 1 else None}
    segments = features.segments
    kept = features.rotors.spectrum if features.rotors is not None else None
    if segments is not None and kept is not None:
        freqs, power = spectrum(kept)
        # in dB re 1 (m/s^2)^2/Hz: a line stands out of the floor whatever its size
        out["spectrum"] = {"name": f"{segments.source}[{segments.instance}]", "rate_hz": segments.rate_hz,
                           "segments": kept.segments, "f": _rounded(freqs, 3),
                           **{axis: _rounded(10 * np.log10(np.maximum(power[k], 1e-12)), 1)
                              for k, axis in enumerate(AXES)}}
    if log.vibration:
        vibe = log.vibration[0]
        out["vibe"] = {"name": vibe.name, **_channels(vibe, ("x", "y", "z", "clip"), 3)}
    if log.motors_pwm is not None:
        out["motors"] = _motors(log.motors_pwm, features.motors)
    if log.messages:
        out["messages"] = {"total": len(log.messages),
                           "rows": [[t, text] for t, text in log.messages[:MAX_MESSAGES]]}
    out["params"] = {name: float(f"{value:.6g}") for name, value in sorted(log.params.items())
                     if np.isfinite(value)}
    if log.altitude_m is not None:
        out["altitude"] = _series(log.altitude_m.t_s, log.altitude_m.values.astype(np.float64).reshape(-1), 2)
    return out
