"""The file store's contract, the same for the local data dir and an S3-compatible server (tests/s3.py):
whole files under keys, missing keys as FileNotFoundError, moves, listings, sweeps; an S3 store that
cannot be reached is a clear error, not a hang or a traceback."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from app.config import Settings
from app.errors import StoreUnavailableError
from app.store import ObjectStore, open_store
from tests.s3 import bucket_keys, new_bucket
from tests.serve_support import free_port

BIG = os.urandom(70 * 1024 * 1024 + 3)  # past the multipart threshold: sent and fetched in parts


@pytest.fixture(params=["local", "s3"])
def store(request: pytest.FixtureRequest, tmp_path: Path) -> ObjectStore:
    if request.param == "local":
        return open_store(Settings(data_dir=tmp_path))
    endpoint = request.getfixturevalue("s3_endpoint")
    request.getfixturevalue("s3_credentials")
    bucket = new_bucket(endpoint)
    return open_store(Settings(data_dir=tmp_path, store_url=f"s3://{bucket}/fleet",
                               s3_endpoint_url=endpoint))


def test_files_are_kept_read_and_listed_under_their_keys(store: ObjectStore, tmp_path: Path) -> None:
    staged = tmp_path / "staged"
    staged.write_bytes(b"log bytes")
    store.keep("blobs/aa", staged)
    assert not staged.exists() and store.exists("blobs/aa") and not store.exists("blobs/ab")
    store.put_bytes("images/7/x_z.png", b"png")
    store.put_bytes("images/7/x_z.png", b"png again")  # replaced whole
    store.put_bytes("images/70/y_z.png", b"other log")
    store.put_bytes("features/7.npz", b"features")
    assert store.get_bytes("blobs/aa") == b"log bytes" and store.get_bytes("images/7/x_z.png") == b"png again"
    assert sorted(store.keys("images/7/")) == ["images/7/x_z.png"]
    assert sorted(store.keys("images/")) == ["images/7/x_z.png", "images/70/y_z.png"]
    assert sorted(store.keys("features/7")) == ["features/7.npz"]
    chunks, size = store.stream("blobs/aa")
    assert size == 9 and b"".join(chunks) == b"log bytes"
    with store.local_copy("blobs/aa") as path:
        assert path.read_bytes() == b"log bytes"
    store.delete_prefix("images/7/")
    assert list(store.keys("images/")) == ["images/70/y_z.png"]


def test_missing_keys_are_file_not_found_and_deleting_them_is_harmless(store: ObjectStore,
                                                                       tmp_path: Path) -> None:
    for read in (store.get_bytes, store.stream, lambda key: store.fetch(key, tmp_path / "out")):
        with pytest.raises(FileNotFoundError):
            read("blobs/none")
    with pytest.raises(FileNotFoundError), store.local_copy("blobs/none"):
        pass
    assert not (tmp_path / "out").exists() and not any(tmp_path.glob("tmp/fetch-*"))
    store.delete("blobs/none")
    store.delete_prefix("images/none/")
    assert list(store.keys("blobs/")) == []


def test_a_move_renames_and_reports_a_missing_source(store: ObjectStore) -> None:
    store.put_bytes("blobs/aa", b"x")
    assert store.move("blobs/aa", "tmp/deleted-1-aa")
    assert not store.exists("blobs/aa") and store.get_bytes("tmp/deleted-1-aa") == b"x"
    assert not store.move("blobs/aa", "tmp/deleted-1-aa")
    assert store.get_bytes("tmp/deleted-1-aa") == b"x"


def test_large_files_go_and_come_whole(store: ObjectStore, tmp_path: Path) -> None:
    source = tmp_path / "big"
    source.write_bytes(BIG)
    store.upload("blobs/big", source)
    assert source.exists()  # upload copies; keep takes
    store.fetch("blobs/big", tmp_path / "back")
    assert (tmp_path / "back").read_bytes() == BIG
    assert store.move("blobs/big", "tmp/deleted-2-big")
    assert store.get_bytes("tmp/deleted-2-big") == BIG


def test_a_sweep_removes_only_what_is_older_than_asked(store: ObjectStore) -> None:
    store.put_bytes("tmp/deleted-1-aa", b"x")
    store.put_bytes("blobs/aa", b"x")
    assert store.sweep("tmp/deleted-", older_than_s=3600) == 0
    time.sleep(1.1)  # S3 keeps modification times to the second
    assert store.sweep("tmp/deleted-", older_than_s=0.5) == 1
    assert list(store.keys("tmp/")) == [] and store.exists("blobs/aa")


def test_the_prefix_keeps_two_installations_apart_in_one_bucket(s3_endpoint: str, s3_credentials: object,
                                                                tmp_path: Path) -> None:
    bucket = new_bucket(s3_endpoint)
    first = open_store(Settings(data_dir=tmp_path, store_url=f"s3://{bucket}/a", s3_endpoint_url=s3_endpoint))
    second = open_store(Settings(data_dir=tmp_path, store_url=f"s3://{bucket}", s3_endpoint_url=s3_endpoint))
    first.put_bytes("blobs/aa", b"x")
    assert bucket_keys(s3_endpoint, bucket) == ["a/blobs/aa"]
    assert list(first.keys("blobs/")) == ["blobs/aa"] and list(second.keys("blobs/")) == []
    first.check()


def test_an_unreachable_or_missing_store_is_a_clear_error(s3_endpoint: str, s3_credentials: object,
                                                          tmp_path: Path) -> None:
    nowhere = open_store(Settings(data_dir=tmp_path, store_url="s3://fleet",
                                  s3_endpoint_url=f"http://127.0.0.1:{free_port()}"))
    with pytest.raises(StoreUnavailableError, match="cannot be reached"):
        nowhere.check()
    with pytest.raises(StoreUnavailableError, match="cannot be reached"):
        nowhere.get_bytes("blobs/aa")
    no_bucket = open_store(Settings(data_dir=tmp_path, store_url="s3://no-such-bucket",
                                    s3_endpoint_url=s3_endpoint))
    with pytest.raises(StoreUnavailableError, match="s3://no-such-bucket refused"):
        no_bucket.check()


@pytest.mark.parametrize("url", ["http://fleet", "s3://", "/data", "s3:fleet"])
def test_a_store_url_that_is_not_s3_is_refused(url: str, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="PROPWATCH_STORE_URL must look like s3://bucket"):
        Settings(data_dir=tmp_path, store_url=url)
