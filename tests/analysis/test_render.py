"""PNG snowflakes: a synthetic flight beside a real baseline, decoded back and checked pixel by pixel."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt
import pytest

from app.analysis.display import DISPLAY_PX
from app.analysis.pipeline import Baseline, FlightResult, build_baseline
from app.analysis.render import (
    BOTH_BGR,
    DOT_GREY,
    GRID_PX,
    GRID_TOP_PX,
    HEADER_PX,
    HEIGHT_PX,
    LEVELS,
    ONLY_BASELINE_BGR,
    ONLY_FLIGHT_BGR,
    PAGE_HEIGHT_PX,
    PANEL_PX,
    SEPARATOR_PX,
    WIDTH_PX,
    difference,
    render_axis_png,
    safe_stem,
    write_pngs,
)
from app.analysis.verdict import AxisScore
from app.errors import AnalysisError
from app.logs import read_log
from tests.conftest import realdata_path

U8 = npt.NDArray[np.uint8]


@pytest.fixture(scope="module")
def baseline() -> Baseline:
    return build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))])


def _flight(px: int, file: str = "flight.bin", similarity: float = 0.1) -> FlightResult:
    binary = np.zeros((px, px), np.uint8)
    binary[: px // 4, : px // 2] = 1  # a block in the top-left quarter, unlike any snowflake
    binary[px - 1, px - 1] = 1
    score = AxisScore(similarity=similarity, threshold=0.3, suspect_below=0.4,
                      group_similarities=(similarity,) * 5, segments=12)
    return FlightResult(file=file, windows=[], verdict="fault", reason="synthetic", axes={"z": score},
                        binaries={"z": binary}, stream="IMU[0] at 25 Hz")


def _decode(png: bytes) -> U8:
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    image = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None
    return np.asarray(image, np.uint8)


def _expected_panel(binary: U8) -> U8:
    scale = PANEL_PX // binary.shape[0]
    return np.where(np.kron(binary, np.ones((scale, scale), np.uint8)) > 0, DOT_GREY, 255).astype(np.uint8)


def test_png_shows_the_flight_the_baseline_and_their_difference(baseline: Baseline) -> None:
    px = baseline.config.sdp.image_px
    flight = _flight(px)
    image = _decode(render_axis_png(flight, baseline, "z"))
    assert image.shape == (HEIGHT_PX, WIDTH_PX, 3) and WIDTH_PX == 3 * PANEL_PX + 2 * SEPARATOR_PX
    rows = slice(HEADER_PX, HEADER_PX + PANEL_PX)
    step = PANEL_PX + SEPARATOR_PX
    left, middle, right = (image[rows, i * step : i * step + PANEL_PX] for i in range(3))
    mine, theirs = _expected_panel(flight.binaries["z"]), _expected_panel(baseline.axes["z"].reference)
    assert np.array_equal(left, np.repeat(mine[:, :, None], 3, axis=2))
    assert np.array_equal(middle[:, :, 0], theirs)
    dot_mine, dot_theirs = mine == DOT_GREY, theirs == DOT_GREY
    expected = np.full((PANEL_PX, PANEL_PX, 3), 255, np.uint8)
    expected[dot_mine & dot_theirs] = BOTH_BGR
    expected[dot_mine & ~dot_theirs] = ONLY_FLIGHT_BGR
    expected[~dot_mine & dot_theirs] = ONLY_BASELINE_BGR
    assert np.array_equal(right, expected)
    assert (dot_mine & ~dot_theirs).any() and (~dot_mine & dot_theirs).any()  # both kinds are shown
    for i in (1, 2):
        separator = image[rows, i * step - SEPARATOR_PX : i * step]
        assert np.all(separator < 255) and np.all(separator > DOT_GREY)
    # the scoring grid below, smaller: the same patterns
    grid = image[GRID_TOP_PX : GRID_TOP_PX + GRID_PX]
    cells = cv2.resize(flight.binaries["z"], (GRID_PX, GRID_PX), interpolation=cv2.INTER_NEAREST)
    small = np.where(cells > 0, DOT_GREY, 255)
    assert np.array_equal(grid[:, :GRID_PX, 0], small)
    assert np.array_equal(grid[:, 2 * step : 2 * step + GRID_PX], difference(flight.binaries["z"],
                                                                     baseline.axes["z"].reference, GRID_PX))


def test_the_upper_row_draws_the_dots_finely_where_both_densities_are_kept(baseline: Baseline) -> None:
    px = baseline.config.sdp.image_px
    dense = np.zeros((DISPLAY_PX, DISPLAY_PX), np.uint8)
    dense[10:30, 10:30] = 255  # where only this flight's dots fall, densely
    flight = replace(_flight(px), display={"z": dense})
    assert set(baseline.display) == {"x", "y", "z"}
    assert baseline.display["z"].shape == (DISPLAY_PX, DISPLAY_PX)
    image = _decode(render_axis_png(flight, baseline, "z"))
    step = PANEL_PX + SEPARATOR_PX
    rows = slice(HEADER_PX, HEADER_PX + PANEL_PX)
    left, _, right = (image[rows, i * step : i * step + PANEL_PX] for i in range(3))
    scale = PANEL_PX // DISPLAY_PX
    assert left[15 * scale, 15 * scale, 0] <= DOT_GREY + 256 // LEVELS and left[200, 200, 0] == 255
    blue, green, red = (int(c) for c in right[15 * scale, 15 * scale])  # only this flight: orange
    assert red > 230 and 100 < green < 150 and blue < 30
    assert not np.array_equal(left, np.repeat(_expected_panel(flight.binaries["z"])[:, :, None], 3, axis=2))
    reference = baseline.display["z"]
    assert (reference > 0).mean() > 0.1  # the baseline's dots cover a fair part of the disc


def test_the_page_picture_leaves_the_caption_to_the_page(baseline: Baseline) -> None:
    flight = _flight(baseline.config.sdp.image_px)
    bare = _decode(render_axis_png(flight, baseline, "z", caption=False))
    assert bare.shape == (PAGE_HEIGHT_PX, WIDTH_PX, 3)
    assert np.array_equal(bare, _decode(render_axis_png(flight, baseline, "z"))[:PAGE_HEIGHT_PX])


def test_verdict_colours_the_score_line(baseline: Baseline) -> None:
    footer = _decode(render_axis_png(_flight(baseline.config.sdp.image_px), baseline, "z"))
    footer = footer[PAGE_HEIGHT_PX:].astype(np.int64)
    blue, green, red = footer[:, :, 0], footer[:, :, 1], footer[:, :, 2]
    assert np.any((red > 150) & (green < 90) & (blue < 90))  # a fault is written in red
    healthy = _decode(render_axis_png(_flight(baseline.config.sdp.image_px, similarity=0.9), baseline, "z"))
    healthy = healthy[PAGE_HEIGHT_PX:].astype(np.int64)
    assert np.any((healthy[:, :, 1] > 100) & (healthy[:, :, 2] < 90) & (healthy[:, :, 0] < 90))
    assert not np.any((healthy[:, :, 2] > 150) & (healthy[:, :, 1] < 90))


def test_an_unscored_axis_is_an_analysis_error(baseline: Baseline) -> None:
    with pytest.raises(AnalysisError, match="no snowflake for axis x"):
        render_axis_png(_flight(baseline.config.sdp.image_px), baseline, "x")


def test_write_pngs_stays_inside_the_directory(baseline: Baseline, tmp_path: Path) -> None:
    flight = _flight(baseline.config.sdp.image_px, file="../.evil/..hidden log.BIN")
    paths = write_pngs(flight, baseline, tmp_path / "out")
    assert paths == [tmp_path / "out" / "hidden_log_z.png"]
    assert _decode(paths[0].read_bytes()).shape == (HEIGHT_PX, WIDTH_PX, 3)
    unscored = FlightResult(file="none.bin", windows=[], verdict="unknown", reason="no hover window",
                            axes={}, binaries={}, stream=None)
    assert write_pngs(unscored, baseline, tmp_path / "empty") == []
    assert not (tmp_path / "empty").exists()


@pytest.mark.parametrize(("file", "stem"), [
    ("a/b/flight.BIN", "flight"), ("C:\\logs\\f.bin", "f"), (".bashrc", "bashrc"), ("...", "flight"),
    ("x y$z.tar.bin", "x_y_z.tar"), ("", "flight"),
])
def test_safe_stem(file: str, stem: str) -> None:
    assert safe_stem(file) == stem
