"""Reading a log file's bytes, with one error for every reader when it cannot be read."""

from __future__ import annotations

from app.errors import LogFormatError


def read_bytes(path: str, limit: int = -1) -> bytes:
    """The file's bytes (its first ``limit`` ones); LogFormatError with the reason it cannot be read."""
    try:
        with open(path, "rb") as fh:
            return fh.read(limit)
    except OSError as err:
        raise LogFormatError(f"cannot read file: {err.strerror or err}") from None
