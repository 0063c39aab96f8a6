"""`propwatch backup`, `restore` and `check` as an operator runs them, on SQLite and PostgreSQL: a backup
taken while uploads go on restores every log committed before it, with its bytes; check names rows
without files and files without rows; restore refuses to overwrite a database in use."""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from sqlalchemy import select

from app.cli import main
from app.config import Settings
from app.db.engine import make_engine, session_factory
from app.db.models import FlightLog
from app.services.ingest import ingest_upload
from app.store import blob_key, open_store
from tests.conftest import realdata_path
from tests.pg import fresh_postgres_url
from tests.s3 import new_bucket

LOG = "propcut/good_prop_hover_1.BIN"


@contextmanager
def _database(kind: str, folder: Path) -> Iterator[str]:
    if kind == "sqlite":
        yield f"sqlite:///{folder / 'propwatch.db'}"
        return
    with fresh_postgres_url() as url:
        yield url


def _use(monkeypatch: pytest.MonkeyPatch, data_dir: Path, url: str) -> Settings:
    for name in list(os.environ):
        if name.startswith("PROPWATCH_"):
            monkeypatch.delenv(name)
    monkeypatch.setenv("PROPWATCH_DATA_DIR", str(data_dir))
    monkeypatch.setenv("PROPWATCH_DATABASE_URL", url)
    return Settings(data_dir=data_dir, database_url=url)


def _ingest(settings: Settings, data: bytes) -> int:
    engine = make_engine(settings.db_url)
    try:
        with session_factory(engine)() as session:
            return ingest_upload(session=session, settings=settings, chunks=[data], filename="f.bin",
                                 airframe_name="Quad", uploader="tests").log.id
    finally:
        engine.dispose()


@pytest.mark.parametrize("kind", ["sqlite", "postgresql"])
def test_a_backup_taken_during_uploads_restores_every_log_committed_before_it(
        kind: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    log = Path(realdata_path(LOG)).read_bytes()
    with _database(kind, tmp_path / "a") as first_url, _database(kind, tmp_path / "b") as second_url:
        (tmp_path / "a").mkdir(exist_ok=True)
        live = _use(monkeypatch, tmp_path / "a" / "data", first_url)
        assert main(["migrate"]) == 0
        before = {_ingest(live, log[: 400_000 + n]) for n in range(3)}
        stop = threading.Event()

        def keep_uploading() -> None:
            n = 100
            while not stop.is_set():  # the service goes on taking uploads while the backup runs
                _ingest(live, log[: 400_000 + n])
                n += 1

        uploader = threading.Thread(target=keep_uploading)
        uploader.start()
        try:
            assert main(["backup", str(tmp_path / "backup")]) == 0
        finally:
            stop.set()
            uploader.join()
        manifest = json.loads((tmp_path / "backup" / "manifest.json").read_text())
        assert manifest["database"] == kind and manifest["logs"] >= 3 and manifest["missing_files"] == []

        (tmp_path / "b").mkdir(exist_ok=True)
        restored = _use(monkeypatch, tmp_path / "b" / "data", second_url)
        capsys.readouterr()
        assert main(["restore", str(tmp_path / "backup")]) == 0
        assert "restored" in capsys.readouterr().out
        assert main(["check"]) == 0
        assert "rows and files agree" in capsys.readouterr().out
        engine = make_engine(restored.db_url)
        with session_factory(engine)() as session:
            rows = {row.id: row.sha256 for row in session.scalars(select(FlightLog))}
        engine.dispose()
        assert before <= set(rows) and len(rows) == manifest["logs"]
        for log_id in before:
            sha = rows[log_id]
            key = blob_key(sha)
            assert (restored.data_dir / key).read_bytes() == (live.data_dir / key).read_bytes()


def test_check_names_rows_without_files_and_files_without_rows(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    settings = _use(monkeypatch, tmp_path / "data", f"sqlite:///{tmp_path / 'propwatch.db'}")
    assert main(["migrate"]) == 0
    log = Path(realdata_path(LOG)).read_bytes()
    kept, lost = _ingest(settings, log[:400_000]), _ingest(settings, log[:400_001])
    capsys.readouterr()
    assert main(["check"]) == 0
    engine = make_engine(settings.db_url)
    with session_factory(engine)() as session:
        sha = session.get_one(FlightLog, lost).sha256
    engine.dispose()
    (settings.data_dir / blob_key(sha)).unlink()
    (settings.blobs_dir / ("0" * 64)).write_bytes(b"stray")
    (settings.images_dir / "999").mkdir(parents=True)
    (settings.images_dir / "999" / "a1_z.png").write_bytes(b"a deleted log's picture")
    settings.features_dir.mkdir(parents=True, exist_ok=True)
    (settings.features_dir / "999.npz").write_bytes(b"stray")
    (settings.data_dir / "plots").mkdir()
    (settings.data_dir / "plots" / "999.json.gz").write_bytes(b"stray")
    capsys.readouterr()
    assert main(["check"]) == 1
    out = capsys.readouterr().out
    assert f"row without its file: log {lost} (f.bin): blobs/{sha} is missing" in out
    assert f"file without a row: blobs/{'0' * 64}" in out and "file without a row: images/999" in out
    assert "file without a row: features/999.npz" in out and "file without a row: plots/999.json.gz" in out
    assert f"log {kept} " not in out
    assert main(["check", "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["consistent"] is False and len(report["rows_without_files"]) == 1


def test_restore_and_backup_refuse_what_would_lose_data(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    settings = _use(monkeypatch, tmp_path / "data", f"sqlite:///{tmp_path / 'propwatch.db'}")
    assert main(["migrate"]) == 0
    _ingest(settings, Path(realdata_path(LOG)).read_bytes()[:400_000])
    assert main(["backup", str(tmp_path / "backup")]) == 0
    capsys.readouterr()
    assert main(["backup", str(tmp_path / "backup")]) == 1  # into a folder that holds one already
    assert "is not empty" in capsys.readouterr().err
    assert main(["restore", str(tmp_path / "backup")]) == 1  # over a database in use
    assert "the database is not empty" in capsys.readouterr().err
    assert main(["restore", str(tmp_path / "backup"), "--replace"]) == 0
    assert main(["restore", str(tmp_path / "nothing-here")]) == 1
    assert "holds no propwatch backup" in capsys.readouterr().err
    with fresh_postgres_url() as url:
        _use(monkeypatch, tmp_path / "pg-data", url)
        assert main(["restore", str(tmp_path / "backup")]) == 1
    assert "restore it into the same kind" in capsys.readouterr().err


def test_an_installation_on_an_s3_store_backs_up_and_restores_into_another_bucket(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, s3_endpoint: str, s3_credentials: object,
        capsys: pytest.CaptureFixture[str]) -> None:
    log = Path(realdata_path(LOG)).read_bytes()
    _use(monkeypatch, tmp_path / "a", f"sqlite:///{tmp_path / 'a.db'}")
    for name, value in (("STORE_URL", f"s3://{new_bucket(s3_endpoint)}/a"), ("S3_ENDPOINT_URL", s3_endpoint)):
        monkeypatch.setenv(f"PROPWATCH_{name}", value)
    live = Settings()
    assert main(["migrate"]) == 0
    ids = [_ingest(live, log[: 400_000 + n]) for n in range(2)]
    open_store(live).put_bytes(f"images/{ids[0]}/abc_z.png", b"png")
    assert main(["backup", str(tmp_path / "backup")]) == 0
    assert sorted(p.name for p in (tmp_path / "backup" / "blobs").iterdir()) == sorted(bucket_shas(live))
    assert (tmp_path / "backup" / "images" / str(ids[0]) / "abc_z.png").read_bytes() == b"png"

    target_bucket = new_bucket(s3_endpoint)
    monkeypatch.setenv("PROPWATCH_DATABASE_URL", f"sqlite:///{tmp_path / 'b.db'}")
    monkeypatch.setenv("PROPWATCH_STORE_URL", f"s3://{target_bucket}")
    assert main(["restore", str(tmp_path / "backup")]) == 0
    capsys.readouterr()
    assert main(["check"]) == 0, capsys.readouterr().out
    restored = Settings()
    assert sorted(bucket_shas(restored)) == sorted(bucket_shas(live))
    assert open_store(restored).get_bytes(f"images/{ids[0]}/abc_z.png") == b"png"
    open_store(restored).delete(blob_key(next(iter(bucket_shas(restored)))))
    assert main(["check"]) == 1


def bucket_shas(settings: Settings) -> list[str]:
    return [key.removeprefix("blobs/") for key in open_store(settings).keys("blobs/")]
