"""Random processes with a given spectrum, and linear filters, applied in the frequency domain: no loop
over samples. Transforms run on lengths with small prime factors only, which keeps them fast."""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
C128 = npt.NDArray[np.complex128]
Psd = Callable[[F64], F64]  # one-sided power spectral density, units^2/Hz, of frequency in Hz


@lru_cache(maxsize=64)
def fast_length(n: int) -> int:
    """The smallest 2^a 3^b 5^c >= n."""
    best, p5 = 2 * max(n, 1), 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            p = p35
            while p < n:
                p *= 2
            best = min(best, p)
            p35 *= 3
        p5 *= 5
    return best


def colored(rng: np.random.Generator, n: int, rate_hz: float, psd: Psd, channels: int = 1,
            dtype: type[np.floating] = np.float64) -> F64:
    """(n, channels) stationary Gaussian samples at ``rate_hz`` whose spectrum is ``psd``.

    Drawn directly in the frequency domain (the transform of white noise is complex Gaussian) on a
    longer, fast length and cut to ``n``, so the process does not wrap around. ``np.float32`` halves the
    cost where noise needs no more digits.
    """
    m = fast_length(n)
    freq = np.asarray(np.fft.rfftfreq(m, 1.0 / rate_hz), np.float64)
    scale = np.full(freq.size, np.sqrt(m / 2))
    scale[0] = np.sqrt(m)
    if m % 2 == 0:
        scale[-1] = np.sqrt(m)
    gain = (scale * np.sqrt(np.maximum(psd(freq), 0.0) * rate_hz / 2.0)).astype(dtype)
    spectrum = np.empty((channels, freq.size), np.complex64 if dtype == np.float32 else np.complex128)
    spectrum.real = rng.standard_normal((channels, freq.size), dtype=dtype)
    spectrum.imag = rng.standard_normal((channels, freq.size), dtype=dtype)
    spectrum.imag[:, 0] = 0.0
    if m % 2 == 0:
        spectrum.imag[:, -1] = 0.0
    spectrum *= gain
    out = np.fft.irfft(spectrum, n=m, axis=1)[:, :n]
    return np.ascontiguousarray(out.T, np.float64)


def lowpass_psd(sigma: float, corner_hz: float, order: int = 1) -> Psd:
    """Spectrum of a Butterworth-shaped low-pass process whose standard deviation is ``sigma``."""
    # integral of 1 / (1 + (f/fc)^(2 order)) over f >= 0 is fc * (pi / (2 order)) / sin(pi / (2 order))
    k = np.pi / (2 * order)
    level = sigma**2 / (corner_hz * k / np.sin(k))

    def psd(f: F64) -> F64:
        out: F64 = level / (1.0 + (f / corner_hz) ** (2 * order))
        return out

    return psd


def through(signal: F64, rate_hz: float, response: Callable[[F64], C128]) -> F64:
    """``signal`` (n, channels) passed through a linear filter given by its frequency response.

    The ends are padded with their edge values (a second or more) so that the circular transform does
    not wrap the last samples onto the first.
    """
    n = signal.shape[0]
    pad = min(int(rate_hz), n)
    m = fast_length(n + 2 * pad)
    padded = np.pad(signal, ((pad, m - n - pad), (0, 0)), mode="edge")
    gain = response(np.asarray(np.fft.rfftfreq(m, 1.0 / rate_hz), np.float64))
    spectrum = np.multiply(np.fft.rfft(padded, axis=0), gain[:, None])
    out: F64 = np.fft.irfft(spectrum, n=m, axis=0)[pad : pad + n]
    return out
