"""Plausibility checks on hand-made sample streams."""

from __future__ import annotations

import numpy as np

from app.logs.plausibility import ACCEL_LIMIT_MPS2, clean, increasing


def test_isolated_spike_and_dip_are_dropped_not_what_follows() -> None:
    t = np.array([1, 2, 3, 10**12, 5, 6, 7, 4, 8, 8, 9], np.int64)
    assert increasing(t).tolist() == [True, True, True, False, True, True, True, False, True, False, True]


def test_clean_reports_what_it_drops() -> None:
    t = np.array([0, 1, 2, 3], np.int64)
    values = np.array([[0.0, 0, -9.8], [np.nan, 0, 0], [0, 0, 2 * ACCEL_LIMIT_MPS2], [0, 0, -9.8]])
    warnings: list[str] = []
    assert clean("IMU[0]", t, values, warnings, ACCEL_LIMIT_MPS2).tolist() == [True, False, False, True]
    assert warnings == ["IMU[0]: dropped 2 samples not finite or beyond 314"]


def test_clean_accepts_empty_streams() -> None:
    warnings: list[str] = []
    for shape in ((0, 3), (0,)):
        assert clean("x", np.zeros(0, np.int64), np.zeros(shape), warnings).size == 0
    assert warnings == []
