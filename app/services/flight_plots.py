"""The data of each flight page's plots, made by the worker while it reads the log and kept in the store
as gzipped JSON (a cache: the log gives it again), so that the web server never reads a log."""

from __future__ import annotations

import gzip
import json
from typing import Any

from app.config import Settings
from app.store import open_store, plots_key


def keep(settings: Settings, log_id: int, data: dict[str, Any]) -> None:
    body = json.dumps(data, separators=(",", ":"), allow_nan=False).encode()
    open_store(settings).put_bytes(plots_key(log_id), gzip.compress(body, compresslevel=6, mtime=0))


def exists(settings: Settings, log_id: int) -> bool:
    return open_store(settings).exists(plots_key(log_id))


def load_gzipped(settings: Settings, log_id: int) -> bytes | None:
    """The gzipped JSON as kept; None when the log has not been read since plots were kept."""
    try:
        return open_store(settings).get_bytes(plots_key(log_id))
    except FileNotFoundError:
        return None
