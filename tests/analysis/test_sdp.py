"""The SDP equations on small hand-computed cases, and their properties."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.analysis.sdp import (
    SdpParams,
    binary_matrix,
    dot_xy,
    normalize,
    otsu_threshold,
    pearson,
    rasterize,
    sdp_points,
    window_grey,
    window_greys,
)


def test_eq6_normalization_by_the_window_or_by_a_given_range() -> None:
    assert normalize(np.array([2.0, 4.0, 3.0])).tolist() == [0.0, 1.0, 0.5]
    assert normalize(np.array([0.0, 10.0]), low=0.0, high=5.0).tolist() == [0.0, 1.0]  # clipped
    assert normalize(np.array([3.0, 3.0])).tolist() == [0.0, 0.0]  # flat window: no span


def test_eqs_7_8_points_by_hand() -> None:
    # unit signal [0, 0.5, 1, 0.25], lag 2: k = 0, 1 -> R = 0, 0.5; offsets 1 * 35, 0.25 * 35
    radius, phi = sdp_points(np.array([0.0, 0.5, 1.0, 0.25]), SdpParams(arms=6))
    assert radius.size == phi.size == 2 * 6 * 2
    assert radius[:2].tolist() == [0.0, 0.5]
    assert phi[:2].tolist() == [35.0, 8.75]  # arm 0, + sign
    assert phi[2:4].tolist() == [95.0, 68.75]  # arm 1 at 60 deg
    assert phi[12:14].tolist() == [-35.0, -8.75]  # arm 0, - sign
    assert sdp_points(np.array([0.1, 0.2]))[0].size == 0  # shorter than the lag: no dots, no wrap


def test_pattern_has_sixfold_mirror_symmetry() -> None:
    rng = np.random.default_rng(3)
    params = SdpParams(image_px=64)
    grey = window_grey(rng.normal(size=4000), params)
    center = (params.image_px / 2 - 0.5, params.image_px / 2 - 0.5)
    rotated = cv2.warpAffine(grey, cv2.getRotationMatrix2D(center, 60.0, 1.0), grey.shape[::-1])
    inside = np.hypot(*np.mgrid[:64, :64] - 31.5) < 28
    assert pearson(grey[inside], rotated[inside]) > 0.8
    mirrored = grey[::-1, :]  # mirror about the horizontal axis: arm 0 with its +/- dots
    assert pearson(grey, mirrored) > 0.9


def test_grey_values_span_0_255_and_dots_land_on_the_arms() -> None:
    params = SdpParams(image_px=32, oversample=1, dot_px=0)
    grey = rasterize(np.array([1.0]), np.array([0.0]), params)  # one dot at the rim, angle 0
    assert grey.max() == 255 and grey.sum() == 255
    row, col = np.unravel_index(np.argmax(grey), grey.shape)
    assert row == 16 and col == 31


@pytest.mark.parametrize("seed", range(6))
def test_otsu_matches_opencv(seed: int) -> None:
    rng = np.random.default_rng(seed)
    grey = np.clip(np.concatenate([rng.normal(60, 15, 500), rng.normal(180, 25, 300)]), 0, 255)
    grey = grey.astype(np.uint8).reshape(40, 20)
    cv_threshold, cv_binary = cv2.threshold(grey, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    # OpenCV sets pixels above its threshold; eq 13 sets those at or above tau
    assert otsu_threshold(grey) == int(cv_threshold) + 1
    assert np.array_equal(binary_matrix(grey), cv_binary)


def test_otsu_of_two_levels_separates_them() -> None:
    grey = np.array([[10, 10, 200, 200]], np.uint8)
    assert 10 < otsu_threshold(grey) <= 200
    assert binary_matrix(grey).tolist() == [[0, 0, 1, 1]]


def test_eq15_pearson_by_hand() -> None:
    a = np.array([[1, 0], [0, 1]])
    assert pearson(a, a) == 1.0
    assert pearson(a, 1 - a) == -1.0
    assert pearson(np.array([1, 2, 3]), np.array([1, 2, 4])) == pytest.approx(0.9819805, abs=1e-7)


def test_identical_signals_give_similarity_one_and_others_less() -> None:
    rng = np.random.default_rng(5)
    signal = rng.normal(size=2000)
    first, again = binary_matrix(window_grey(signal)), binary_matrix(window_grey(signal.copy()))
    assert pearson(first, again) == 1.0
    other = binary_matrix(window_grey(np.sin(np.linspace(0, 40 * np.pi, 2000))))
    assert pearson(first, other) < 0.9


def test_cartesian_dots_equal_the_polar_ones() -> None:
    unit = normalize(np.random.default_rng(9).normal(size=500))
    radius, phi = sdp_points(unit)
    x, y = dot_xy(unit)
    assert np.allclose(x, radius * np.cos(np.radians(phi)), atol=1e-12)
    assert np.allclose(y, radius * np.sin(np.radians(phi)), atol=1e-12)



@pytest.mark.parametrize("params", [SdpParams(), SdpParams(image_px=20), SdpParams(image_px=16, dot_px=0),
                                    SdpParams(image_px=24, oversample=3, dot_px=2, arms=4, delta_deg=50.0)])
def test_a_stack_of_windows_draws_what_each_window_alone_draws(params: SdpParams) -> None:
    # window_greys draws the + side of each arm and mirrors the canvas; rasterize draws every dot.
    # A range wider than the data keeps every offset above zero, so no dot sits on a pixel edge.
    windows = np.random.default_rng(11).normal(size=(5, 300))
    stacked = window_greys(windows, params, low=-10.0, high=10.0)
    assert stacked.shape == (5, params.image_px, params.image_px)
    for window, grey in zip(windows, stacked, strict=True):
        dots = dot_xy(normalize(window, -10.0, 10.0), params)
        np.testing.assert_array_equal(grey, rasterize(*dots, params))
        np.testing.assert_array_equal(grey, window_grey(window, params, -10.0, 10.0))


def test_dots_on_the_horizontal_axis_are_drawn_where_rasterize_draws_them() -> None:
    # Each window's minimum has offset 0 in the paper normalization: its arm-0 dots lie exactly on a
    # row edge, y = 0, where a mirrored copy of the canvas would land one fine row off.
    params = SdpParams(image_px=16, dot_px=0)
    for window in np.random.default_rng(12).normal(size=(5, 300)):
        grey, drawn = window_grey(window, params), rasterize(*dot_xy(normalize(window), params), params)
        np.testing.assert_array_equal(grey, drawn)


def test_area_averaging_is_opencvs_inter_area() -> None:
    params = SdpParams(image_px=20, oversample=4, dot_px=0)
    x, y = np.random.default_rng(13).uniform(-1, 1, (2, 3000))
    fine = np.zeros((80, 80), np.uint8)
    fine[np.minimum(((1 - y) * 40).astype(int), 79), np.minimum(((x + 1) * 40).astype(int), 79)] = 255
    expected = cv2.resize(fine, (20, 20), interpolation=cv2.INTER_AREA)
    np.testing.assert_array_equal(rasterize(x, y, params), expected)
