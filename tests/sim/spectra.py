"""Line amplitudes in accelerometer streams, for the sim tests: Hann-windowed spectra averaged over
segments, a line's amplitude from the power in a band around it (robust to the rotor speed wandering a
little within a segment), and the noise floor of the same estimator."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from app.logs import AccelStream

F64 = npt.NDArray[np.float64]
HANN_ENBW_BINS = 1.5


def segments(stream: AccelStream, start_s: float, end_s: float, length: int) -> F64:
    """(k, length, 3) runs of contiguous samples (no gap) lying inside [start_s, end_s]."""
    t, a = stream.t_s, stream.accel_mps2
    step = 1.0 / stream.rate_hz
    breaks = np.flatnonzero(np.diff(t) > 1.5 * step) + 1
    out = []
    for seg_t, seg_a in zip(np.split(t, breaks), np.split(a, breaks), strict=True):
        inside = (seg_t >= start_s) & (seg_t <= end_s)
        seg = seg_a[inside]
        out += [seg[i : i + length] for i in range(0, seg.shape[0] - length + 1, length)]
    return np.array(out)


def power_spectrum(segs: F64, rate_hz: float) -> tuple[F64, F64]:
    """Frequencies and the mean squared amplitude per bin (a sinusoid of amplitude A peaks near A^2)."""
    window = np.hanning(segs.shape[1])
    x = (segs - segs.mean(axis=1, keepdims=True)) * window[None, :, None]
    amp = np.abs(np.fft.rfft(x, axis=1)) * 2 / window.sum()
    freq = np.asarray(np.fft.rfftfreq(segs.shape[1], 1.0 / rate_hz), np.float64)
    return freq, np.asarray((amp**2).mean(axis=0), np.float64)


def line(freq: F64, power: F64, f_hz: float, band_hz: float = 3.0) -> F64:
    """Per-axis amplitude of a line at ``f_hz`` from the power within +-band_hz."""
    near = np.abs(freq - f_hz) <= band_hz
    out: F64 = np.sqrt(power[near].sum(axis=0) / HANN_ENBW_BINS)
    return out


def floor(freq: F64, power: F64, f_hz: float, band_hz: float = 3.0, low: float = 30, high: float = 70) -> F64:
    """What ``line`` gives on noise alone: the mean power per bin in [low, high] Hz over the same band."""
    bins = int((np.abs(freq - f_hz) <= band_hz).sum())
    quiet = (freq >= low) & (freq <= high)
    out: F64 = np.sqrt(power[quiet].mean(axis=0) * bins / HANN_ENBW_BINS)
    return out
