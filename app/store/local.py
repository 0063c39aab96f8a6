"""Files in the local data dir, one per key."""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path
from typing import BinaryIO

from app.errors import DiskFullError

CHUNK_BYTES = 1024 * 1024


class LocalStore:
    def __init__(self, root: Path) -> None:
        self.root = root
        self.where = "the data dir"

    def path(self, key: str) -> Path:
        parts = key.split("/")
        if not key or any(part in ("", ".", "..") for part in parts):  # our keys are never like this
            raise ValueError(f"not a store key: {key!r}")
        return self.root.joinpath(*parts)

    def check(self) -> None:
        self.root.mkdir(parents=True, exist_ok=True)

    def exists(self, key: str) -> bool:
        return self.path(key).exists()

    def keep(self, key: str, path: Path) -> None:
        target = self.path(key)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, target)  # the staging dir is on the same file system

    def upload(self, key: str, path: Path) -> None:
        with path.open("rb") as source:
            self._write(self.path(key), lambda out: shutil.copyfileobj(source, out, CHUNK_BYTES))

    def put_bytes(self, key: str, data: bytes) -> None:
        self._write(self.path(key), lambda out: out.write(data))

    def _write(self, target: Path, fill: Callable[[BinaryIO], object]) -> None:
        """Readers see the old file or the new one, never half of one (two workers may write the same)."""
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{target.name}-", dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as out:
                fill(out)
            os.replace(name, target)
        except OSError as err:
            Path(name).unlink(missing_ok=True)
            if err.errno == errno.ENOSPC:
                raise DiskFullError() from None
            raise
        except BaseException:
            Path(name).unlink(missing_ok=True)
            raise

    def get_bytes(self, key: str) -> bytes:
        return self.path(key).read_bytes()

    def fetch(self, key: str, target: Path) -> None:
        shutil.copyfile(self.path(key), target)

    def local_copy(self, key: str) -> AbstractContextManager[Path]:
        path = self.path(key)
        if not path.exists():  # exists, not is_file: a log kept on a pipe or device is read as before
            raise FileNotFoundError(errno.ENOENT, "no such file in the data dir", str(path))
        return nullcontext(path)

    def stream(self, key: str) -> tuple[Iterator[bytes], int]:
        handle = self.path(key).open("rb")
        return _chunks(handle), os.fstat(handle.fileno()).st_size

    def move(self, source: str, target: str) -> bool:
        destination = self.path(target)
        destination.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.replace(self.path(source), destination)
        except FileNotFoundError:
            return False
        return True

    def delete(self, key: str) -> None:
        self.path(key).unlink(missing_ok=True)

    def delete_prefix(self, prefix: str) -> None:
        folder = prefix.removesuffix("/")
        if prefix.endswith("/"):
            shutil.rmtree(self.path(folder), ignore_errors=True)
        else:
            for key in list(self.keys(prefix)):
                self.delete(key)

    def keys(self, prefix: str) -> Iterator[str]:
        folder, _, start = prefix.rpartition("/")
        base = self.path(folder) if folder else self.root
        if not base.is_dir():
            return
        for path in sorted(base.rglob("*")):
            relative = path.relative_to(self.root).as_posix()
            if path.is_file() and path.relative_to(base).as_posix().startswith(start):
                yield relative

    def sweep(self, prefix: str, older_than_s: float) -> int:
        # ctime, not mtime: a moved file (a deleted log's) keeps its mtime
        cutoff = time.time() - older_than_s
        removed = 0
        for key in list(self.keys(prefix)):
            try:
                if self.path(key).stat().st_ctime < cutoff:
                    self.path(key).unlink()
                    removed += 1
            except FileNotFoundError:
                continue  # finished or removed meanwhile
        return removed


def _chunks(handle: BinaryIO) -> Iterator[bytes]:
    with handle:
        while chunk := handle.read(CHUNK_BYTES):
            yield chunk
