"""Uploads streamed to the local ``tmp/`` while hashed, before they are kept in the store (app.store)
under their digest; file names made harmless. The database only holds the names."""

from __future__ import annotations

import errno
import hashlib
import logging
import os
import re
import tempfile
import time
import unicodedata
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from app.config import Settings
from app.errors import DiskFullError, InputError, StoreUnavailableError, UploadTooLargeError
from app.store import open_store

CHUNK_BYTES = 1024 * 1024
log = logging.getLogger(__name__)
_UNSAFE = re.compile(r"[^A-Za-z0-9._ ()+-]+")


@dataclass(frozen=True)
class StagedUpload:
    """An upload on disk in ``tmp/``, not yet kept."""

    path: Path
    sha256: str
    size_bytes: int


def ensure_dirs(settings: Settings) -> None:
    settings.tmp_dir.mkdir(parents=True, exist_ok=True)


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


def safe_filename(name: str | None, fallback: str = "upload.bin") -> str:
    """The last path component of a client's file name, reduced to harmless characters."""
    text = unicodedata.normalize("NFKC", name or "")
    text = text.replace("\\", "/").rsplit("/", 1)[-1]
    text = _UNSAFE.sub("_", text).strip(" .")
    return text[:200] or fallback


def sweep_tmp(settings: Settings, older_than_s: float = 3600.0) -> int:
    """Remove uploads and fetched copies left in the local ``tmp/``, and files of deleted logs left in
    the store's ``tmp/``, by a process that died halfway; returns how many went. Only files older than
    ``older_than_s``: a running server may be writing or deleting the newer ones."""
    removed = 0
    try:
        removed += open_store(settings).sweep("tmp/deleted-", older_than_s)
    except StoreUnavailableError as err:
        log.warning("%s; its leftovers are removed next time", err)
    if not settings.tmp_dir.is_dir():
        return removed
    cutoff = time.time() - older_than_s
    for path in [*settings.tmp_dir.glob("upload-*"), *settings.tmp_dir.glob("fetch-*")]:
        try:
            if path.is_file() and path.stat().st_mtime < cutoff:
                path.unlink()
                removed += 1
        except FileNotFoundError:
            continue  # finished or removed meanwhile
    return removed
