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
from collections.abc import AsyncIterable, Iterable
from dataclasses import dataclass
from pathlib import Path

from anyio import to_thread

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


class _Staging:
    """A new file in ``tmp/`` that chunks are written to while hashed and counted."""

    def __init__(self, settings: Settings) -> None:
        ensure_dirs(settings)
        self.limit = settings.max_upload_bytes
        self.digest, self.size = hashlib.sha256(), 0
        fd, name = tempfile.mkstemp(prefix="upload-", dir=settings.tmp_dir)
        self.path, self.out = Path(name), os.fdopen(fd, "wb")

    def write(self, chunk: bytes) -> None:
        self.size += len(chunk)
        if self.size > self.limit:
            raise UploadTooLargeError(f"the upload is larger than the limit of {self.limit} bytes")
        self.digest.update(chunk)
        self.out.write(chunk)

    def done(self) -> StagedUpload:
        self.out.close()
        if self.size == 0:
            raise InputError("the upload is empty")
        return StagedUpload(self.path, self.digest.hexdigest(), self.size)

    def discard(self, err: BaseException) -> BaseException:
        """Remove the file; the error to raise for ``err``."""
        self.out.close()
        self.path.unlink(missing_ok=True)
        return DiskFullError() if isinstance(err, OSError) and err.errno == errno.ENOSPC else err


def stage_upload(chunks: Iterable[bytes], settings: Settings) -> StagedUpload:
    """Write ``chunks`` to a new file in ``tmp/``, hashing and counting as it goes; nothing is kept
    when the upload is empty or passes ``settings.max_upload_bytes``."""
    staging = _Staging(settings)
    try:
        for chunk in chunks:
            staging.write(chunk)
        return staging.done()
    except BaseException as err:
        refused = staging.discard(err)
        if refused is err:
            raise
        raise refused from None


async def stage_stream(chunks: AsyncIterable[bytes], settings: Settings) -> StagedUpload:
    """``stage_upload`` of a request body as it arrives: the file is written from the thread pool about
    CHUNK_BYTES at a time, and no thread waits on the network meanwhile."""
    staging = await to_thread.run_sync(_Staging, settings)
    try:
        pending: list[bytes] = []
        size = 0
        async for piece in chunks:
            pending.append(piece)
            size += len(piece)
            if size >= CHUNK_BYTES:
                await to_thread.run_sync(staging.write, b"".join(pending))
                pending, size = [], 0
        if pending:
            await to_thread.run_sync(staging.write, b"".join(pending))
        return await to_thread.run_sync(staging.done)
    except BaseException as err:
        refused = staging.discard(err)
        if refused is err:
            raise
        raise refused from None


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
