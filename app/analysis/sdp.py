"""Symmetrized dot pattern (SDP), graying, OTSU binarization and Pearson similarity (paper eqs 6-15).

A window of one accelerometer axis becomes a six-armed "snowflake": sample ``a_k`` gives the radius
(eq 6), sample ``a_{k+l}`` the angular offset from each arm, mirrored to both sides (eqs 7-8). The dots
are rasterized into an M x N grey matrix (eq 9), thresholded with OTSU (eqs 10-14), and two binary
matrices are compared with Pearson's r (eq 15). Everything is array code: no loop per point.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
U8 = npt.NDArray[np.uint8]
CANVAS_CHUNK_BYTES = 1 << 20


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
    """(a - low) / (high - low) as in eq 6, along the last axis: each window's own min and max unless
    given (then clipped). A flat window has no span and maps to zeros."""
    x = np.asarray(a, np.float64)
    lo = x.min(axis=-1, keepdims=True) if low is None else np.float64(low)
    hi = x.max(axis=-1, keepdims=True) if high is None else np.float64(high)
    span = hi - lo
    ok = np.isfinite(span) & (span > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        out: F64 = np.where(ok, (x - lo) / np.where(ok, span, 1.0), 0.0)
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


def _arm_directions(params: SdpParams) -> tuple[F64, F64]:
    """cos and sin of each arm's angle theta_i, rounded so that sin(180 deg) is 0, not 1.2e-16: a dot
    on the x axis then has y = 0 exactly and lands on the same row as its mirror image."""
    arms = np.radians(360.0 * np.arange(params.arms, dtype=np.float64) / params.arms)
    cos = np.asarray(np.round(np.cos(arms), 15), np.float64)
    sin = np.asarray(np.round(np.sin(arms), 15), np.float64)
    return cos, sin


def dot_xy(unit: F64, params: SdpParams = SdpParams()) -> tuple[F64, F64]:
    """The dots of ``sdp_points`` in Cartesian form, in the same order, with two trig calls per sample
    instead of two per dot: cos(theta_i +/- o) and sin(theta_i +/- o) expand into products of the arm's
    and the offset's cosines and sines."""
    n = unit.size - params.lag
    if n <= 0:
        return np.zeros(0), np.zeros(0)
    offset = np.radians(unit[params.lag :] * params.delta_deg)
    rc, rs = unit[:n] * np.cos(offset), unit[:n] * np.sin(offset)
    ca, sa = (v[:, None] for v in _arm_directions(params))
    x = np.concatenate([ca * rc - sa * rs, ca * rc + sa * rs]).ravel()
    y = np.concatenate([sa * rc + ca * rs, sa * rc - ca * rs]).ravel()
    return x, y


def _blank(count: int, params: SdpParams) -> U8:
    """Fine canvases (count, side, side) with a dot-radius margin, so that dilating a stack of them
    never spills one canvas into the next."""
    side = params.image_px * params.oversample + 2 * params.dot_px
    return np.zeros((count, side, side), np.uint8)


def _to_grey(canvas: U8, params: SdpParams) -> U8:
    """Dilate the dots (255 = dot) and area-average each fine canvas to image_px x image_px, 0-255."""
    count, side, _ = canvas.shape
    pad, px, fine = params.dot_px, params.image_px, params.image_px * params.oversample
    sheet = canvas.reshape(count * side, side)
    if pad > 0:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * pad + 1, 2 * pad + 1))
        sheet = np.asarray(cv2.dilate(sheet, kernel), np.uint8)
    inner = np.ascontiguousarray(sheet.reshape(count, side, side)[:, pad : pad + fine, pad : pad + fine])
    # One INTER_AREA over the stacked canvases: each is a whole number of averaging blocks tall.
    grey = cv2.resize(inner.reshape(count * fine, fine), (px, count * px), interpolation=cv2.INTER_AREA)
    out: U8 = np.asarray(grey, np.uint8).reshape(count, px, px)
    return out


def _pixel(coordinate: npt.NDArray[np.floating[Any]], fine: int) -> npt.NDArray[np.int32]:
    """Fine-canvas index of coordinates in [-1, 1]; 1 itself falls in the last pixel."""
    scale = coordinate.dtype.type(0.5 * fine)
    index: npt.NDArray[np.int32] = np.minimum(((coordinate + 1) * scale).astype(np.int32), fine - 1)
    return index


def rasterize(x: F64, y: F64, params: SdpParams = SdpParams()) -> U8:
    """Eq 9: the dots drawn on a fine canvas, dilated to dots, area-averaged to image_px x image_px.

    The canvas covers the unit disc; 255 means the pixel is fully covered by dots.
    """
    canvas = _blank(1, params)
    fine, pad = params.image_px * params.oversample, params.dot_px
    if x.size:
        canvas[0, _pixel(-y, fine) + pad, _pixel(x, fine) + pad] = 255
    grey: U8 = _to_grey(canvas, params)[0]
    return grey


def window_greys(windows: F64, params: SdpParams = SdpParams(), low: float | None = None,
                 high: float | None = None) -> U8:
    """Grey matrices (windows, px, px) of a stack of equal-length windows (windows, samples).

    Equal to ``rasterize(*dot_xy(normalize(w)))`` for each window, with half the trigonometry: the
    - dots of arm i are the + dots of arm m - i mirrored about the x axis, (x, -y), so each + dot
    is drawn twice, at its own row and at its mirror's. Dots are placed in float32, the precision of
    the logged samples: only a dot within 1e-5 px of a pixel edge can land differently.
    """
    unit = normalize(np.atleast_2d(windows), low, high)
    count, n = unit.shape[0], unit.shape[1] - params.lag
    if n <= 0:
        return _to_grey(_blank(count, params), params)
    offset = np.radians(unit[:, params.lag :] * params.delta_deg).astype(np.float32)
    radius = unit[:, :n].astype(np.float32)
    rc, rs = radius * np.cos(offset), radius * np.sin(offset)
    side = params.image_px * params.oversample + 2 * params.dot_px
    # a few windows at a time: their canvases stay in the cache through drawing, dilating and averaging
    step = max(1, CANVAS_CHUNK_BYTES // (side * side))
    out = np.empty((count, params.image_px, params.image_px), np.uint8)
    for start in range(0, count, step):
        stop = min(start + step, count)
        out[start:stop] = _draw(rc[start:stop], rs[start:stop], params)
    return out


def _draw(rc: npt.NDArray[np.float32], rs: npt.NDArray[np.float32], params: SdpParams) -> U8:
    """Grey matrices of windows given as r*cos(offset) and r*sin(offset) per sample.

    Each + dot (x, y) is drawn with its mirror (x, -y), the - dot of another arm; with an even number
    of arms, arm i + m/2 is arm i turned by 180 degrees, (-x, -y), so its dots come from the same x, y.
    """
    fine, pad = params.image_px * params.oversample, params.dot_px
    canvas = _blank(rc.shape[0], params)
    side = canvas.shape[1]
    # int32 indices: a chunk of canvases is far below 2**31 pixels, and half the bytes to move
    first = np.arange(rc.shape[0], dtype=np.int32)[:, None] * np.int32(side * side)
    first += np.int32(pad * side + pad)
    flat = canvas.reshape(-1)
    cos, sin = _arm_directions(params)
    turned = params.arms % 2 == 0
    drawn = params.arms // 2 if turned else params.arms
    for ca64, sa64 in zip(cos[:drawn], sin[:drawn], strict=True):
        ca, sa = np.float32(ca64), np.float32(sa64)
        x, y = ca * rc - sa * rs, sa * rc + ca * rs
        rows = (_pixel(-y, fine) * np.int32(side), _pixel(y, fine) * np.int32(side))
        columns = [first + _pixel(x, fine)] + ([first + _pixel(-x, fine)] if turned else [])
        for column in columns:
            flat[column + rows[0]] = 255
            flat[column + rows[1]] = 255
    return _to_grey(canvas, params)


def window_grey(signal: F64, params: SdpParams = SdpParams(), low: float | None = None,
                high: float | None = None) -> U8:
    """The grey matrix of one window of samples: normalize (eq 6), place the dots (eqs 7-8), gray."""
    grey: U8 = window_greys(np.asarray(signal)[None, :], params, low, high)[0]
    return grey


def otsu_thresholds(greys: U8) -> npt.NDArray[np.intp]:
    """Eqs 10-12 for a stack of grey matrices (count, ...): per matrix, the grey level tau that
    maximizes w0 * w1 * (h0 - h1)^2 between the two classes.

    Class 0 is every pixel below tau, class 1 every pixel at or above it (eq 13). With a single grey
    level in a matrix there is nothing to separate, and tau is that level.
    """
    flat = np.asarray(greys, np.uint8).reshape(greys.shape[0], -1)
    count, pixels = flat.shape
    if count == 0 or pixels == 0:
        return np.zeros(count, np.intp)
    rows = np.arange(count, dtype=np.intp)[:, None] * 256
    hist = np.bincount((rows + flat).ravel(), minlength=256 * count).reshape(count, 256)
    hist = hist.astype(np.float64)
    levels = np.arange(256, dtype=np.float64)
    w0 = np.cumsum(hist, axis=1)[:, :-1] / pixels  # pixels below tau = 1..255
    sum0 = np.cumsum(hist * levels, axis=1)[:, :-1]
    w1 = 1.0 - w0
    with np.errstate(divide="ignore", invalid="ignore"):
        h0 = sum0 / (w0 * pixels)
        h1 = (sum0[:, -1:] + hist[:, -1:] * 255.0 - sum0) / (w1 * pixels)
        g = w0 * w1 * (h0 - h1) ** 2
    g = np.where((w0 > 0) & (w1 > 0), g, -1.0)
    tau = np.argmax(g, axis=1) + 1
    single = g.max(axis=1) < 0
    tau[single] = flat[single, 0]
    out: npt.NDArray[np.intp] = tau.astype(np.intp)
    return out


def otsu_threshold(grey: U8) -> int:
    """Eqs 10-12 for one grey matrix (see ``otsu_thresholds``)."""
    return int(otsu_thresholds(np.asarray(grey)[None])[0])


def binary_matrices(greys: U8) -> U8:
    """Eqs 13-14 for a stack (count, ...): 1 where a matrix reaches its own OTSU threshold, else 0."""
    tau = otsu_thresholds(greys).reshape((-1,) + (1,) * (greys.ndim - 1))
    out: U8 = (greys >= tau).astype(np.uint8)
    return out


def binary_matrix(grey: U8, tau: int | None = None) -> U8:
    """Eqs 13-14: 1 where the grey level reaches the OTSU threshold, else 0."""
    threshold = otsu_threshold(grey) if tau is None else tau
    return (grey >= threshold).astype(np.uint8)


def pearson(a: npt.ArrayLike, b: npt.ArrayLike) -> float:
    """Eq 15 between two matrices of equal shape; 1.0 for two identical constant matrices."""
    return float(pearson_many(np.asarray(a)[None], b)[0])


def pearson_many(stack: npt.ArrayLike, b: npt.ArrayLike) -> F64:
    """Eq 15 of every matrix in ``stack`` (count, ...) against ``b``: one matrix of the same shape, or
    a stack of ``count`` of them, pair by pair. 1.0 where both are the same constant matrix, 0.0
    where only one of them is constant."""
    first, second = np.asarray(stack), np.asarray(b)
    count = first.shape[0]
    raw_x = first.reshape(count, -1)
    raw_y = second.reshape(-1, raw_x.shape[1])
    x = raw_x - raw_x.mean(axis=1, keepdims=True)
    y = raw_y - raw_y.mean(axis=1, keepdims=True)
    denominator = np.sqrt((x * x).sum(axis=1) * (y * y).sum(axis=1))
    numerator = (x * y).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = numerator / denominator
    if np.any(denominator == 0.0):
        same = np.all(raw_x == raw_y, axis=1)
        r = np.where(denominator == 0.0, np.where(same, 1.0, 0.0), r)
    out: F64 = np.asarray(r, np.float64)
    return out
