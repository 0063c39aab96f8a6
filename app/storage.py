"""Files under the data dir: uploads streamed to ``tmp/`` while hashed, then kept as ``blobs/<sha256>``;
PNGs under ``images/``; each log's scoring features as ``features/<log id>.npz`` (a cache: the log can
always give them again). The database only holds their names."""

from __future__ import annotations

import errno
import hashlib
import os
import re
import tempfile
import time
import unicodedata
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from app.config import Settings
from app.errors import DiskFullError, InputError, UploadTooLargeError

CHUNK_BYTES = 1024 * 1024
_UNSAFE = re.compile(r"[^A-Za-z0-9._ ()+-]+")
SHA256_HEX = re.compile(r"[0-9a-f]{64}")


@dataclass(frozen=True)
class StagedUpload:
    """An upload on disk in ``tmp/``, not yet kept."""

    path: Path
    sha256: str
    size_bytes: int


def ensure_dirs(settings: Settings) -> None:
    for folder in (settings.blobs_dir, settings.images_dir, settings.tmp_dir):
        folder.mkdir(parents=True, exist_ok=True)


def stage_upload(chunks: Iterable[bytes], settings: Settings) -> StagedUpload:
    """Write ``chunks`` to a new file in ``tmp/``, hashing and counting as it goes; nothing is kept
    when the upload is empty or passes ``settings.max_upload_bytes``."""
    ensure_dirs(settings)
    digest, size = hashlib.sha256(), 0
    fd, name = tempfile.mkstemp(prefix="upload-", dir=settings.tmp_dir)
    path = Path(name)
    try:
        with os.fdopen(fd, "wb") as out:
            for chunk in chunks:
                size += len(chunk)
                if size > settings.max_upload_bytes:
                    raise UploadTooLargeError(
                        f"the upload is larger than the limit of {settings.max_upload_bytes} bytes")
                digest.update(chunk)
                out.write(chunk)
        if size == 0:
            raise InputError("the upload is empty")
    except OSError as err:
        path.unlink(missing_ok=True)
        if err.errno == errno.ENOSPC:
            raise DiskFullError() from None
        raise
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    return StagedUpload(path, digest.hexdigest(), size)


def blob_path(settings: Settings, sha256: str) -> Path:
    if not SHA256_HEX.fullmatch(sha256):
        raise InputError("not a sha256 digest")
    return settings.blobs_dir / sha256


def features_path(settings: Settings, log_id: int) -> Path:
    return settings.features_dir / f"{log_id}.npz"


def write_atomically(path: Path, data: bytes) -> None:
    """Readers see the old file or the new one, never half of one (two workers may write the same)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}-", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(data)
        os.replace(name, path)
    except BaseException:
        Path(name).unlink(missing_ok=True)
        raise


def keep_upload(staged: StagedUpload, settings: Settings) -> Path:
    """Move a staged upload to its blob; the same bytes already kept are simply reused."""
    target = blob_path(settings, staged.sha256)
    if target.exists():
        staged.path.unlink(missing_ok=True)
    else:
        os.replace(staged.path, target)
    return target


def safe_filename(name: str | None, fallback: str = "upload.bin") -> str:
    """The last path component of a client's file name, reduced to harmless characters."""
    text = unicodedata.normalize("NFKC", name or "")
    text = text.replace("\\", "/").rsplit("/", 1)[-1]
    text = _UNSAFE.sub("_", text).strip(" .")
    return text[:200] or fallback


def sweep_tmp(settings: Settings, older_than_s: float = 3600.0) -> int:
    """Remove uploads, and files of deleted logs, left in ``tmp/`` by a process that died halfway;
    returns how many went.

    Only files older than ``older_than_s``: a running server may be writing the newer uploads (their
    mtime), or deleting the newer files' logs (a moved file keeps its mtime: their ctime).
    """
    if not settings.tmp_dir.is_dir():
        return 0
    cutoff = time.time() - older_than_s
    removed = 0
    aged = [(p, "st_mtime") for p in settings.tmp_dir.glob("upload-*")]
    aged += [(p, "st_ctime") for p in settings.tmp_dir.glob("deleted-*")]
    for path, clock in aged:
        try:
            if path.is_file() and getattr(path.stat(), clock) < cutoff:
                path.unlink()
                removed += 1
        except FileNotFoundError:
            continue  # finished or removed meanwhile
    return removed
