"""Symmetrized dot pattern (SDP), graying, OTSU binarization and Pearson similarity (paper eqs 6-15).

A window of one accelerometer axis becomes a six-armed "snowflake": sample ``a_k`` gives the radius
(eq 6), sample ``a_{k+l}`` the angular offset from each arm, mirrored to both sides (eqs 7-8). The dots
are rasterized into an M x N grey matrix (eq 9), thresholded with OTSU (eqs 10-14), and two binary
matrices are compared with Pearson's r (eq 15). Everything is array code: no loop per point.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
U8 = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class SdpParams:
    """Every parameter that shapes a snowflake; stored with each result so it can be redrawn."""

    lag: int = 2
    delta_deg: float = 35.0
    arms: int = 6
    image_px: int = 64
    oversample: int = 4  # dots are drawn on a canvas this many times finer, then area-averaged
    dot_px: int = 1  # dot radius on the fine canvas

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)


def normalize(a: F64, low: float | None = None, high: float | None = None) -> F64:
    """(a - low) / (high - low) as in eq 6; the window's own min and max unless given (then clipped)."""
    lo = float(np.min(a)) if low is None else low
    hi = float(np.max(a)) if high is None else high
    span = hi - lo
    if not np.isfinite(span) or span <= 0:
        return np.zeros_like(a, dtype=np.float64)
    out = (np.asarray(a, np.float64) - lo) / span
    return out if low is None and high is None else np.clip(out, 0.0, 1.0)


def sdp_points(unit: F64, params: SdpParams = SdpParams()) -> tuple[F64, F64]:
    """Polar radius and angle (degrees) of every dot, for a signal already normalized to [0, 1].

    For k = 0 .. n-1-lag (no wrap-around), arm i at theta_i = 360 i / m, and both mirror signs:
    R = unit[k], phi = theta_i +/- unit[k + lag] * delta. Returns arrays of 2 * m * (n - lag) dots.
    """
    n = unit.size - params.lag
    if n <= 0:
        return np.zeros(0), np.zeros(0)
    radius = unit[:n]
    offset = unit[params.lag :] * params.delta_deg
    arms = 360.0 * np.arange(params.arms) / params.arms
    phi = np.concatenate([arms[:, None] + offset[None, :], arms[:, None] - offset[None, :]]).ravel()
    return np.tile(radius, 2 * params.arms), phi


def dot_xy(unit: F64, params: SdpParams = SdpParams()) -> tuple[F64, F64]:
    """The dots of ``sdp_points`` in Cartesian form, in the same order, with two trig calls per sample
    instead of two per dot: cos(theta_i +/- o) and sin(theta_i +/- o) expand into products of the arm's
    and the offset's cosines and sines."""
    n = unit.size - params.lag
    if n <= 0:
        return np.zeros(0), np.zeros(0)
    offset = np.radians(unit[params.lag :] * params.delta_deg)
    rc, rs = unit[:n] * np.cos(offset), unit[:n] * np.sin(offset)
    arms = np.radians(360.0 * np.arange(params.arms) / params.arms)
    ca, sa = np.cos(arms)[:, None], np.sin(arms)[:, None]
    x = np.concatenate([ca * rc - sa * rs, ca * rc + sa * rs]).ravel()
    y = np.concatenate([sa * rc + ca * rs, sa * rc - ca * rs]).ravel()
    return x, y


def rasterize(x: F64, y: F64, params: SdpParams = SdpParams()) -> U8:
    """Eq 9: the dots drawn on a fine canvas, dilated to dots, area-averaged to image_px x image_px.

    The canvas covers the unit disc; 255 means the pixel is fully covered by dots.
    """
    fine = params.image_px * params.oversample
    canvas = np.zeros(fine * fine, np.uint8)
    if x.size:
        col = np.clip(((x + 1.0) * (0.5 * fine)).astype(np.int64), 0, fine - 1)
        row = np.clip(((1.0 - y) * (0.5 * fine)).astype(np.int64), 0, fine - 1)
        canvas[row * fine + col] = 255
    image: npt.NDArray[np.uint8] = canvas.reshape(fine, fine)
    if params.dot_px > 0:
        size = 2 * params.dot_px + 1
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
        image = np.asarray(cv2.dilate(image, kernel), dtype=np.uint8)
    grey = cv2.resize(image, (params.image_px, params.image_px), interpolation=cv2.INTER_AREA)
    return np.asarray(grey, dtype=np.uint8)


def window_grey(signal: F64, params: SdpParams = SdpParams(), low: float | None = None,
                high: float | None = None) -> U8:
    """The grey matrix of one window of samples: normalize (eq 6), place the dots (eqs 7-8), gray."""
    return rasterize(*dot_xy(normalize(signal, low, high), params), params)


def otsu_threshold(grey: U8) -> int:
    """Eqs 10-12: the grey level tau that maximizes w0 * w1 * (h0 - h1)^2 between the two classes.

    Class 0 is every pixel below tau, class 1 every pixel at or above it (eq 13). With a single grey
    level in the image there is nothing to separate, and tau is that level.
    """
    hist = np.bincount(grey.ravel(), minlength=256).astype(np.float64)
    total = hist.sum()
    if total == 0:
        return 0
    levels = np.arange(256, dtype=np.float64)
    w0 = np.cumsum(hist)[:-1] / total  # pixels below tau = 1..255
    sum0 = np.cumsum(hist * levels)[:-1]
    w1 = 1.0 - w0
    with np.errstate(divide="ignore", invalid="ignore"):
        h0 = sum0 / (w0 * total)
        h1 = (sum0[-1] + hist[-1] * 255.0 - sum0) / (w1 * total)
        g = w0 * w1 * (h0 - h1) ** 2
    g = np.where((w0 > 0) & (w1 > 0), g, -1.0)
    if g.max() < 0:
        return int(grey.ravel()[0])
    return int(np.argmax(g)) + 1


def binary_matrix(grey: U8, tau: int | None = None) -> U8:
    """Eqs 13-14: 1 where the grey level reaches the OTSU threshold, else 0."""
    threshold = otsu_threshold(grey) if tau is None else tau
    return (grey >= threshold).astype(np.uint8)


def pearson(a: npt.ArrayLike, b: npt.ArrayLike) -> float:
    """Eq 15 between two matrices of equal shape; 1.0 for two identical constant matrices."""
    x = np.asarray(a, np.float64).ravel()
    y = np.asarray(b, np.float64).ravel()
    x = x - x.mean()
    y = y - y.mean()
    denominator = float(np.sqrt(np.dot(x, x) * np.dot(y, y)))
    if denominator == 0.0:
        return 1.0 if np.array_equal(a, b) else 0.0
    return float(np.dot(x, y) / denominator)
