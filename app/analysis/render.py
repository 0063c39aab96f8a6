"""PNG snowflakes for people: one axis of a flight beside the baseline's reference and the difference
between them, with its score.

Layout (pixels): a label row of HEADER_PX, then three panels of PANEL_PX (this flight, the baseline,
the difference) with SEPARATOR_PX grey bars between them and their labels: the dots drawn finely, darker
where they fall densely (app.analysis.display). Below, a label row and three GRID_PX panels of the
scoring grid itself, the binary patterns the score compares. Then, when captioned, a FOOTER_PX row with
the axis, the similarity vs the threshold and the axis verdict in the verdict's colour (the web page
prints that line itself, so its pictures go without it). Dots are dark on white; in the difference, dots
both have are grey, dots only this flight has orange, only the baseline's blue. A flight or baseline
without the fine densities (kept by an older engine) shows its scoring grid in the upper row too.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from app.analysis.pipeline import Baseline, FlightResult
from app.errors import AnalysisError

U8 = npt.NDArray[np.uint8]
BGR = tuple[int, int, int]

PANEL_PX = 240  # whole blocks for the usual image sizes: 12, 16, 20, 24, 48, 60 px
GRID_PX = 120
SEPARATOR_PX = 2
HEADER_PX = 22
FOOTER_PX = 26
WIDTH_PX = 3 * PANEL_PX + 2 * SEPARATOR_PX
GRID_TOP_PX = HEADER_PX + PANEL_PX + HEADER_PX  # where the scoring grid's panels start
PAGE_HEIGHT_PX = GRID_TOP_PX + GRID_PX  # without the caption
HEIGHT_PX = PAGE_HEIGHT_PX + FOOTER_PX
LEVELS = 16  # tones of a fine panel
DIFFER = 64  # of 255: densities closer than this count as alike in the fine difference
DOT_GREY = 32
BOTH_BGR: BGR = (150, 150, 150)
ONLY_FLIGHT_BGR: BGR = (0, 120, 245)  # orange
ONLY_BASELINE_BGR: BGR = (200, 110, 20)  # blue
SEPARATOR_BGR: BGR = (170, 170, 170)
LABEL_BGR: BGR = (60, 60, 60)
VERDICT_BGR: dict[str, BGR] = {"healthy": (0, 150, 0), "suspect": (0, 140, 255), "fault": (0, 0, 210)}
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _cells(binary: U8, px: int = PANEL_PX) -> U8:
    scaled: U8 = np.asarray(cv2.resize(binary, (px, px), interpolation=cv2.INTER_NEAREST))
    return scaled


def panel(binary: U8, px: int = PANEL_PX) -> U8:
    """A binary matrix (1 = dot) as a ``px`` square BGR image, each cell a block of equal pixels."""
    grey = np.where(_cells(binary, px) > 0, DOT_GREY, 255).astype(np.uint8)
    return np.repeat(grey[:, :, None], 3, axis=2)


def difference(flight: U8, reference: U8, px: int = PANEL_PX) -> U8:
    """Where this flight's pattern and the baseline's agree (grey) and where they differ (orange: only
    this flight has dots there; blue: only the baseline has)."""
    mine, theirs = _cells(flight, px) > 0, _cells(reference, px) > 0
    image = np.full((px, px, 3), 255, np.uint8)
    image[mine & theirs] = BOTH_BGR
    image[mine & ~theirs] = ONLY_FLIGHT_BGR
    image[~mine & theirs] = ONLY_BASELINE_BGR
    return image


def _smooth(density: U8) -> U8:
    """A density on the panel's pixels, in LEVELS steps: a few flat tones keep the PNG small (a smooth
    gradient would make each picture some 200 KB and its encoding several times slower)."""
    step = 256 // LEVELS
    soft = np.asarray(cv2.GaussianBlur(density, (3, 3), 0), np.uint8)  # the dots' grain, not their pattern
    stepped = (soft // step * step + step // 2).astype(np.uint8)
    stepped[soft == 0] = 0
    scaled: U8 = np.asarray(cv2.resize(stepped, (PANEL_PX, PANEL_PX), interpolation=cv2.INTER_NEAREST))
    return scaled


def fine_panel(density: U8) -> U8:
    """A density (255 = densest) as a PANEL_PX square: dark where the dots fall densely."""
    grey = (255 - (255 - DOT_GREY) * (_smooth(density).astype(np.float64) / 255)).round().astype(np.uint8)
    return np.repeat(grey[:, :, None], 3, axis=2)


def fine_difference(flight: U8, reference: U8) -> U8:
    """The two densities over each other: grey where they are alike, orange where this flight's dots
    fall more densely, blue where the baseline's do; the stronger the difference, the deeper the colour."""
    mine, theirs = _smooth(flight).astype(np.float64), _smooth(reference).astype(np.float64)
    image = np.full((PANEL_PX, PANEL_PX, 3), 255.0)
    alike = np.maximum(mine, theirs) / 255
    image -= (255 - np.array(BOTH_BGR, np.float64)) * alike[:, :, None]
    for mask, colour in ((mine - theirs > DIFFER, ONLY_FLIGHT_BGR),
                         (theirs - mine > DIFFER, ONLY_BASELINE_BGR)):
        strength = np.clip(np.abs(mine - theirs) / 255, 0, 1)[mask][:, None]
        image[mask] = 255 - (255 - np.array(colour, np.float64)) * np.maximum(strength, 0.35)
    return image.round().astype(np.uint8)


def _text(image: U8, text: str, x: int, y: int, colour: BGR, scale: float = 0.45) -> None:
    cv2.putText(image, text, (x, y), _FONT, scale, colour, 1, cv2.LINE_AA)


def render_axis(result: FlightResult, baseline: Baseline, axis: str, caption: bool = True) -> U8:
    """The BGR image (HEIGHT_PX or, without caption, PAGE_HEIGHT_PX, WIDTH_PX, 3) of one axis;
    AnalysisError when the axis was not scored."""
    if axis not in result.binaries or axis not in result.axes or axis not in baseline.axes:
        raise AnalysisError(f"{Path(result.file).name} has no snowflake for axis {axis}: {result.reason}")
    score = result.axes[axis]
    image = np.full((HEIGHT_PX if caption else PAGE_HEIGHT_PX, WIDTH_PX, 3), 255, np.uint8)
    flight, reference = result.binaries[axis], baseline.axes[axis].reference
    fine_flight, fine_reference = result.display.get(axis), baseline.display.get(axis)
    if fine_flight is not None and fine_reference is not None:
        upper = [fine_panel(fine_flight), fine_panel(fine_reference),
                 fine_difference(fine_flight, fine_reference)]
    else:
        upper = [panel(flight), panel(reference), difference(flight, reference)]
    rows = slice(HEADER_PX, HEADER_PX + PANEL_PX)
    for i, (picture, label) in enumerate(zip(upper, ("this flight", "baseline", "difference"), strict=True)):
        left = i * (PANEL_PX + SEPARATOR_PX)
        image[rows, left : left + PANEL_PX] = picture
        if i:
            image[: HEADER_PX + PANEL_PX, left - SEPARATOR_PX : left] = SEPARATOR_BGR
        _text(image, label, left + 6, HEADER_PX - 6, LABEL_BGR)
    px = flight.shape[0]
    _text(image, f"the scoring grid ({px} x {px}): the patterns the similarity compares", 6,
          GRID_TOP_PX - 6, LABEL_BGR, 0.4)
    size = max(1, GRID_PX // px) * px  # whole cells: every cell of the grid the same size
    grid = [panel(flight, size), panel(reference, size), difference(flight, reference, size)]
    for i, picture in enumerate(grid):
        left = i * (PANEL_PX + SEPARATOR_PX)
        image[GRID_TOP_PX : GRID_TOP_PX + size, left : left + size] = picture
    if caption:
        line = (f"axis {axis}: similarity {score.similarity:.3f} vs threshold {score.threshold:.3f} - "
                f"{score.verdict}")
        _text(image, line, 6, PAGE_HEIGHT_PX + 18, VERDICT_BGR.get(score.verdict, LABEL_BGR))
    return image


def render_axis_png(result: FlightResult, baseline: Baseline, axis: str, caption: bool = True) -> bytes:
    """The PNG bytes of render_axis, ready to store or serve."""
    ok, buffer = cv2.imencode(".png", render_axis(result, baseline, axis, caption))
    if not ok:
        raise AnalysisError(f"OpenCV could not encode the {axis} snowflake as PNG")
    return bytes(np.asarray(buffer).tobytes())


def safe_stem(file: str) -> str:
    """A file-name stem safe to join to a directory: no separators, no leading dot, never empty."""
    name = re.split(r"[\\/]", file)[-1]
    stem = name.rsplit(".", 1)[0] if "." in name.lstrip(".") else name
    cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", stem).lstrip(".")[:100]
    return cleaned or "flight"


def write_pngs(result: FlightResult, baseline: Baseline, out_dir: str | Path) -> list[Path]:
    """Write ``<stem>_<axis>.png`` for every scored axis (none for an unscored flight); their paths."""
    if not result.binaries:
        return []
    directory = Path(out_dir)
    directory.mkdir(parents=True, exist_ok=True)
    stem = safe_stem(result.file)
    written = []
    for axis in result.binaries:
        path = directory / f"{stem}_{axis}.png"
        path.write_bytes(render_axis_png(result, baseline, axis))
        written.append(path)
    return written
