"""Shared fixtures. Real flight logs live in ../shared/realdata and are never copied into the repo."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"


def realdata_path(relative: str) -> Path:
    """Path of a real log; fails under CI (CI=true) when the data is missing, skips elsewhere."""
    path = REALDATA / relative
    if not path.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"real data missing under CI: {path}")
        pytest.skip(f"real data not available: {path}")
    return path


@pytest.fixture
def realdata() -> Path:
    if not REALDATA.is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail(f"real data folder missing under CI: {REALDATA}")
        pytest.skip(f"real data folder not available: {REALDATA}")
    return REALDATA
