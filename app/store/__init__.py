"""Where the service keeps its files: the logs (``blobs/<sha256>``), the PNG snowflakes
(``images/<log id>/``), each log's scoring features (``features/<log id>.npz``) and the data of its
page's plots (``plots/<log id>.json.gz``); the last two are caches, made again from the log.

By default they live in the local data dir (``LocalStore``); with ``PROPWATCH_STORE_URL=s3://bucket/prefix``
in an S3-compatible object store (``S3Store``), so that web servers and workers on other machines share
them. Keys are the same relative paths in both. Uploads are always staged in the local ``tmp/``
(app.storage) and handed over whole.
"""

from __future__ import annotations

import re
import threading
from collections.abc import Iterator
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Protocol

from app.config import Settings
from app.errors import InputError

SHA256_HEX = re.compile(r"[0-9a-f]{64}")


class ObjectStore(Protocol):
    """Whole files under string keys. Missing keys raise FileNotFoundError."""

    where: str  # for messages: "the data dir", "s3://bucket/prefix"

    def check(self) -> None:
        """Raise StoreUnavailableError when the store cannot be reached (a clear error at start-up)."""

    def exists(self, key: str) -> bool: ...

    def keep(self, key: str, path: Path) -> None:
        """Take a local file (it is gone afterwards); readers see the whole file or none."""

    def upload(self, key: str, path: Path) -> None:
        """Copy a local file in; the file stays."""

    def put_bytes(self, key: str, data: bytes) -> None: ...

    def get_bytes(self, key: str) -> bytes: ...

    def fetch(self, key: str, target: Path) -> None:
        """Copy an object out to a local file."""

    def local_copy(self, key: str) -> AbstractContextManager[Path]:
        """A local file with the object's bytes while the context lasts (the object itself when local)."""

    def stream(self, key: str) -> tuple[Iterator[bytes], int]:
        """The object's bytes in chunks, and its size."""

    def move(self, source: str, target: str) -> bool:
        """Rename; False when ``source`` is missing."""

    def delete(self, key: str) -> None:
        """Remove the object; nothing happens when it is missing."""

    def delete_prefix(self, prefix: str) -> None: ...

    def keys(self, prefix: str) -> Iterator[str]:
        """Every key under ``prefix`` (a folder, ending with "/", or the start of a name)."""

    def sweep(self, prefix: str, older_than_s: float) -> int:
        """Remove objects under ``prefix`` last changed more than ``older_than_s`` ago; how many went."""


def blob_key(sha256: str) -> str:
    if not SHA256_HEX.fullmatch(sha256):
        raise InputError("not a sha256 digest")
    return f"blobs/{sha256}"


def features_key(log_id: int) -> str:
    return f"features/{log_id}.npz"


def plots_key(log_id: int) -> str:
    return f"plots/{log_id}.json.gz"


def images_prefix(log_id: int) -> str:
    return f"images/{log_id}/"


def leaving_key(log_id: int, sha256: str) -> str:
    """Where a deleted log's file waits until its deletion commits (swept when a process died)."""
    return f"tmp/deleted-{log_id}-{sha256}"


_stores: dict[tuple[str | None, str | None, str, Path], ObjectStore] = {}
_lock = threading.Lock()


def open_store(settings: Settings) -> ObjectStore:
    """The store the settings name; one per configuration and process (an S3 client is costly to make)."""
    ident = (settings.store_url, settings.s3_endpoint_url, settings.s3_region, settings.data_dir.resolve())
    with _lock:
        store = _stores.get(ident)
        if store is None:
            if settings.store_url is None:
                from app.store.local import LocalStore
                store = LocalStore(settings.data_dir)
            else:
                from app.store.s3 import S3Store  # boto3 loads only where it is used
                store = S3Store(settings.store_url, endpoint_url=settings.s3_endpoint_url,
                                region=settings.s3_region, tmp_dir=settings.tmp_dir)
            _stores[ident] = store
        return store
