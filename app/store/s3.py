"""Objects in an S3-compatible store (AWS S3, MinIO, Ceph, ...), through boto3.

Credentials come from boto3's usual places (``AWS_ACCESS_KEY_ID`` / ``AWS_SECRET_ACCESS_KEY``, a
profile, an instance role); ``PROPWATCH_S3_ENDPOINT_URL`` points at a store other than AWS.
"""

from __future__ import annotations

import errno
import os
import tempfile
import time
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import boto3
from boto3.s3.transfer import TransferConfig
from botocore.config import Config
from botocore.exceptions import BotoCoreError, ClientError

from app.config import parse_store_url
from app.errors import StoreUnavailableError

CHUNK_BYTES = 1024 * 1024
MISSING = frozenset({"404", "NoSuchKey", "NotFound"})
# big logs go in parts; a few at a time keeps a worker's memory near one part per thread
TRANSFER = TransferConfig(multipart_threshold=64 * CHUNK_BYTES, multipart_chunksize=16 * CHUNK_BYTES,
                          max_concurrency=4)


class S3Store:
    def __init__(self, url: str, *, endpoint_url: str | None, region: str, tmp_dir: Path) -> None:
        self.bucket, self.prefix = parse_store_url(url)
        self.where = url
        self.tmp_dir = tmp_dir
        config = Config(retries={"mode": "standard", "max_attempts": 3}, connect_timeout=5, read_timeout=60,
                        s3={"addressing_style": "path"})  # path style: any S3-compatible server takes it
        self.client: Any = boto3.session.Session().client("s3", endpoint_url=endpoint_url,
                                                           region_name=region, config=config)

    @contextmanager
    def _calls(self, key: str | None = None) -> Iterator[None]:
        """botocore's errors as ours: a missing object is FileNotFoundError, anything else unavailable."""
        try:
            yield
        except ClientError as err:
            code = str(err.response.get("Error", {}).get("Code", ""))
            if key is not None and code in MISSING:
                raise FileNotFoundError(errno.ENOENT, "no such object", f"{self.where}/{key}") from None
            raise StoreUnavailableError(f"the file store {self.where} refused the request: {code or err}"
                                        ) from None
        except BotoCoreError as err:
            raise StoreUnavailableError(f"the file store {self.where} cannot be reached: {err}") from None

    def _name(self, key: str) -> str:
        return self.prefix + key

    def check(self) -> None:
        with self._calls():
            self.client.head_bucket(Bucket=self.bucket)

    def exists(self, key: str) -> bool:
        try:
            with self._calls(key):
                self.client.head_object(Bucket=self.bucket, Key=self._name(key))
        except FileNotFoundError:
            return False
        return True

    def keep(self, key: str, path: Path) -> None:
        self.upload(key, path)
        path.unlink(missing_ok=True)

    def upload(self, key: str, path: Path) -> None:
        with self._calls():
            self.client.upload_file(str(path), self.bucket, self._name(key), Config=TRANSFER)

    def put_bytes(self, key: str, data: bytes) -> None:
        with self._calls():
            self.client.put_object(Bucket=self.bucket, Key=self._name(key), Body=data)

    def get_bytes(self, key: str) -> bytes:
        with self._calls(key):
            body = self.client.get_object(Bucket=self.bucket, Key=self._name(key))["Body"]
            data: bytes = body.read()
            return data

    def fetch(self, key: str, target: Path) -> None:
        with self._calls(key):
            self.client.download_file(self.bucket, self._name(key), str(target), Config=TRANSFER)

    def local_copy(self, key: str) -> AbstractContextManager[Path]:
        return self._downloaded(key)

    @contextmanager
    def _downloaded(self, key: str) -> Iterator[Path]:
        self.tmp_dir.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix="fetch-", dir=self.tmp_dir)
        os.close(fd)
        path = Path(name)
        try:
            self.fetch(key, path)
            yield path
        finally:
            path.unlink(missing_ok=True)

    def stream(self, key: str) -> tuple[Iterator[bytes], int]:
        with self._calls(key):
            answer = self.client.get_object(Bucket=self.bucket, Key=self._name(key))
        body = answer["Body"]
        return body.iter_chunks(CHUNK_BYTES), int(answer["ContentLength"])

    def move(self, source: str, target: str) -> bool:
        try:
            with self._calls(source):
                self.client.copy({"Bucket": self.bucket, "Key": self._name(source)}, self.bucket,
                                 self._name(target), Config=TRANSFER)
        except FileNotFoundError:
            return False
        self.delete(source)
        return True

    def delete(self, key: str) -> None:
        with self._calls():
            self.client.delete_object(Bucket=self.bucket, Key=self._name(key))

    def delete_prefix(self, prefix: str) -> None:
        self._delete_all(list(self.keys(prefix)))

    def _delete_all(self, keys: list[str]) -> None:
        for start in range(0, len(keys), 1000):  # the most one request takes
            batch = [{"Key": self._name(key)} for key in keys[start:start + 1000]]
            with self._calls():
                self.client.delete_objects(Bucket=self.bucket, Delete={"Objects": batch, "Quiet": True})

    def _listing(self, prefix: str) -> Iterator[dict[str, Any]]:
        pages = self.client.get_paginator("list_objects_v2").paginate(Bucket=self.bucket,
                                                                       Prefix=self._name(prefix))
        with self._calls():
            for page in pages:
                yield from page.get("Contents", [])

    def keys(self, prefix: str) -> Iterator[str]:
        for item in self._listing(prefix):
            yield str(item["Key"]).removeprefix(self.prefix)

    def sweep(self, prefix: str, older_than_s: float) -> int:
        cutoff = datetime.fromtimestamp(time.time() - older_than_s, UTC)
        old = [str(item["Key"]).removeprefix(self.prefix) for item in self._listing(prefix)
               if item["LastModified"] < cutoff]
        self._delete_all(old)
        return len(old)
