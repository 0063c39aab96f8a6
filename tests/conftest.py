"""Shared fixtures. Real flight logs live in ../shared/realdata and are never copied into the repo."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"
# DataFlash binaries of several firmware generations, and the labelled propeller-cut flights
PARSER_BINARIES = [
    "parser/2023-07-06_10-12-18.bin",
    "parser/backend_log_80k.bin",
    "parser/log171.bin",
    "parser/pxf_copter_19-10-2014_ALT_HOLD_test1.BIN",
    "parser/erlebrain_APM_22.BIN",
]
PROPCUT_BINARIES = [
    "propcut/good_prop_hover_1.BIN",
    "propcut/good_prop_hover_2.BIN",
    "propcut/5_mm_cut_hover_1.BIN",
    "propcut/10_mm_cut_hover_1.BIN",
    "propcut/20_mm_cut_hover_1.BIN",
    "propcut/25_mm_cut_hover_1.BIN",
]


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


@pytest.fixture(scope="session")
def s3_endpoint() -> Iterator[str]:
    """One S3-compatible server (tests/s3.py) for the whole run; each test takes its own bucket."""
    from tests.s3 import s3_server

    with s3_server() as url:
        yield url


@pytest.fixture
def s3_credentials(monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """The credentials boto3 finds in the environment, for this process and those it starts."""
    from tests.s3 import CREDENTIALS

    for name, value in CREDENTIALS.items():
        monkeypatch.setenv(name, value)
    return CREDENTIALS
