"""Uploads staged in tmp/: hashing, limits, safe names, and sweeping what a dead process left."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from app.config import Settings
from app.errors import InputError, UploadTooLargeError
from app.storage import safe_filename, stage_upload, sweep_tmp
from app.store import blob_key


def _settings(tmp_path: Path, **extra: int) -> Settings:
    return Settings(data_dir=tmp_path, **extra)  # type: ignore[arg-type]


def test_an_upload_is_hashed_while_staged(tmp_path: Path) -> None:
    settings = _settings(tmp_path)
    first = stage_upload([b"abc", b"def"], settings)
    assert first.size_bytes == 6 and first.sha256.startswith("bef57ec7")
    assert first.path.parent == settings.tmp_dir and first.path.read_bytes() == b"abcdef"
    assert blob_key(first.sha256) == f"blobs/{first.sha256}"


def test_too_large_or_empty_uploads_leave_nothing(tmp_path: Path) -> None:
    settings = _settings(tmp_path, max_upload_bytes=4)
    with pytest.raises(UploadTooLargeError):
        stage_upload([b"abc", b"de"], settings)
    with pytest.raises(InputError, match="empty"):
        stage_upload([], settings)
    assert list(settings.tmp_dir.iterdir()) == []
    with pytest.raises(InputError):
        blob_key("../etc/passwd")


@pytest.mark.parametrize(("given", "kept"), [("../../etc/passwd", "passwd"), ("C:\\x\\evil.bin", "evil.bin"),
                                             ("<script>.bin", "_script_.bin"), (" .. ", "upload.bin"),
                                             (None, "upload.bin"), ("a\x00b.bin", "a_b.bin")])
def test_file_names_are_reduced_to_harmless_characters(given: str | None, kept: str) -> None:
    assert safe_filename(given) == kept


def test_the_sweep_removes_only_old_unfinished_uploads(tmp_path: Path) -> None:
    settings = _settings(tmp_path)
    settings.tmp_dir.mkdir(parents=True)
    names = ("upload-old", "upload-new", "notes.txt", "deleted-7-ab")
    old, new, other, leaving = (settings.tmp_dir / n for n in names)
    for path in (old, new, other, leaving):
        path.write_bytes(b"x")
    hours_ago = time.time() - 2 * 3600
    for path in (old, other, leaving):  # the deleted log's file is old, but was moved here just now
        os.utime(path, (hours_ago, hours_ago))
    assert sweep_tmp(settings) == 1
    assert sorted(p.name for p in settings.tmp_dir.iterdir()) == ["deleted-7-ab", "notes.txt", "upload-new"]
    assert sweep_tmp(_settings(tmp_path / "nowhere")) == 0
