"""Snowflakes for people to read: the same dots as the scored pattern, drawn on a finer grid and kept as
how densely they fall (not thresholded), so that the six arms and their spread show. Only the pictures
use them; the score compares the coarse binary patterns.
"""

from __future__ import annotations

import base64
from dataclasses import replace

import cv2
import numpy as np
import numpy.typing as npt

from app.analysis.baseline import Range, greys
from app.analysis.sdp import SdpParams

F64 = npt.NDArray[np.float64]
U8 = npt.NDArray[np.uint8]
DISPLAY_PX = 120
# samples drawn, from segments evenly spread over the flight: 16 segments at 400 Hz (a few ms per axis),
# all of them (up to 64) at 25 Hz, where each holds few dots
DISPLAY_SAMPLES = 12_800
MAX_SEGMENTS = 64
_CONTRAST_PERCENTILE = 99.5  # of the covered pixels: a few very dense ones do not wash the rest out


def display_params(sdp: SdpParams) -> SdpParams:
    return replace(sdp, image_px=DISPLAY_PX, oversample=2)


def density(segments: F64, sdp: SdpParams, value_range: Range) -> U8:
    """How densely the dots of (some ``DISPLAY_SAMPLES`` samples of) the segments fall, 0-255."""
    wanted = min(MAX_SEGMENTS, max(1, -(-DISPLAY_SAMPLES // max(segments.shape[1], 1))))
    if segments.shape[0] > wanted:
        segments = segments[np.linspace(0, segments.shape[0] - 1, wanted).round().astype(np.intp)]
    params = display_params(sdp)
    if not segments.shape[0]:
        return np.zeros((params.image_px, params.image_px), np.uint8)
    mean = greys(segments, params, value_range).mean(axis=0)
    covered = mean[mean > 0]
    top = float(np.percentile(covered, _CONTRAST_PERCENTILE)) if covered.size else 1.0
    out: U8 = np.round(np.clip(mean / max(top, 1e-9), 0.0, 1.0) * 255).astype(np.uint8)
    return out


def to_text(image: U8) -> str:
    """A density as base64 PNG, to keep in a baseline's JSON."""
    ok, buffer = cv2.imencode(".png", image)
    if not ok:
        raise ValueError("OpenCV could not encode the density as PNG")
    return base64.b64encode(np.asarray(buffer).tobytes()).decode("ascii")


def from_text(text: str) -> U8:
    """A density kept by ``to_text``; ValueError for anything else (empty, not base64, not a PNG)."""
    data = base64.b64decode(text, validate=True)
    try:
        image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE) if data else None
    except cv2.error:
        image = None
    if image is None:
        raise ValueError("the kept density is not a PNG")
    return np.asarray(image, np.uint8)
