"""A real S3-compatible server for the tests: moto's standalone server (``moto_server``, installed
from PyPI with the test tools), run as its own process on 127.0.0.1, speaking the S3 REST API over HTTP.

moto because it installs from the package registries this project builds from (MinIO, the usual
choice in production, ships as a binary we cannot fetch here) and because it implements what the store
uses: multipart uploads, server-side copy, batch deletes, paginated listings.
"""

from __future__ import annotations

import subprocess
import sys
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import boto3
import httpx

from tests.serve_support import free_port
from tests.services.conftest import wait_for

# moto takes any credentials; boto3 needs some
CREDENTIALS = {"AWS_ACCESS_KEY_ID": "propwatch-test", "AWS_SECRET_ACCESS_KEY": "propwatch-test-secret"}


def _answers(url: str) -> bool:
    try:
        httpx.get(url, timeout=2)
    except httpx.HTTPError:
        return False
    return True


@contextmanager
def s3_server() -> Iterator[str]:
    """moto_server running until the block ends; its endpoint URL."""
    port = free_port()
    command = [str(Path(sys.executable).parent / "moto_server"), "-H", "127.0.0.1", "-p", str(port)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    try:
        wait_for(lambda: _answers(url), timeout_s=60)
        yield url
    finally:
        process.terminate()
        process.wait(timeout=30)


def new_bucket(endpoint: str) -> str:
    """A new, empty bucket on the server; its name."""
    name = f"propwatch-{uuid.uuid4().hex[:12]}"
    client(endpoint).create_bucket(Bucket=name)
    return name


def client(endpoint: str):  # type: ignore[no-untyped-def]
    return boto3.session.Session().client("s3", endpoint_url=endpoint, region_name="us-east-1",
                                          aws_access_key_id=CREDENTIALS["AWS_ACCESS_KEY_ID"],
                                          aws_secret_access_key=CREDENTIALS["AWS_SECRET_ACCESS_KEY"])


def bucket_keys(endpoint: str, bucket: str) -> list[str]:
    pages = client(endpoint).get_paginator("list_objects_v2").paginate(Bucket=bucket)
    return sorted(item["Key"] for page in pages for item in page.get("Contents", []))
