"""IMU CSV uploads through the ingest service: kept, queued and read by the worker like any other log."""

from __future__ import annotations

from pathlib import Path

import pytest
from sqlalchemy import func, select
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.models import FlightLog
from app.errors import LogFormatError
from app.store import blob_key
from app.worker import run_worker
from tests.conftest import realdata_path
from tests.logs.test_imu_csv import REAL_CSVS, imu_file, seconds, write_csv
from tests.services.conftest import analyses_of, ingest_bytes, ingest_file, latest_job


def _stored(factory: sessionmaker[Session], settings: Settings) -> tuple[int, list[Path]]:
    with factory() as session:
        rows = session.scalar(select(func.count()).select_from(FlightLog))
    blobs = sorted(settings.blobs_dir.iterdir()) if settings.blobs_dir.exists() else []
    return int(rows or 0), blobs


def test_an_imu_csv_upload_is_kept_and_read_by_the_worker(factory: sessionmaker[Session], settings: Settings,
                                                          tmp_path: Path) -> None:
    path = imu_file(tmp_path / "flight.csv", "timestamp", ["accel_x", "accel_y", "accel_z"], seconds(2000))
    log_id = ingest_file(factory, settings, path, airframe="csv rig")
    with factory() as session:
        row = session.get_one(FlightLog, log_id)
        assert (row.format, row.original_name) == ("imu-csv", "flight.csv")
        assert row.size_bytes == path.stat().st_size
        assert row.airframe is not None and row.airframe.name == "csv rig"
        assert (settings.data_dir / blob_key(row.sha256)).read_bytes() == path.read_bytes()
    assert latest_job(factory, log_id).status == "queued"
    assert run_worker(settings, idle_exit=True, factory=factory) == 1
    assert latest_job(factory, log_id).status == "done"
    (analysis,) = analyses_of(factory, log_id)
    assert (analysis.status, analysis.verdict) == ("no_baseline", "unknown")
    # 10 s of samples: what the flight itself lacks comes before the airframe's missing baseline
    assert analysis.reason.startswith("only 10 s of steady flight") and "fly a 20 s hover" in analysis.reason
    with factory() as session:
        assert session.get_one(FlightLog, log_id).duration_s == pytest.approx(1999 / 200.0)


def test_a_csv_without_accelerometer_columns_is_refused_and_nothing_is_kept(
        factory: sessionmaker[Session], settings: Settings, tmp_path: Path) -> None:
    path = write_csv(tmp_path / "other.csv", ["time", "gyro_x", "gyro_y", "gyro_z"],
                     [["0.1", "1", "2", "3"]] * 200)
    with pytest.raises(LogFormatError, match=r"^not a flight log: a CSV without accelerometer columns"):
        ingest_bytes(factory, settings, path.read_bytes(), "other.csv")
    assert _stored(factory, settings) == (0, [])
    assert list(settings.tmp_dir.iterdir()) == []


@pytest.mark.realdata
def test_a_real_imu_csv_upload(factory: sessionmaker[Session], settings: Settings) -> None:
    path = realdata_path(REAL_CSVS[0][0])
    log_id = ingest_file(factory, settings, path, airframe="quadcarbono")
    assert run_worker(settings, idle_exit=True, factory=factory) == 1
    assert latest_job(factory, log_id).status == "done"
    with factory() as session:
        row = session.get_one(FlightLog, log_id)
        assert row.format == "imu-csv"
        assert row.duration_s is not None and 95.0 < row.duration_s < 135.0
