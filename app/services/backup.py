"""Backups while the service runs, restores into an empty installation, and a check that rows and files
agree.

A copy of a live SQLite file can miss commits still in its write-ahead log, and a copy of the blobs
taken at another moment than the database names other files. So ``backup`` copies the files first,
then takes the database through its own online backup (SQLite's backup API, ``pg_dump`` for
PostgreSQL), then copies the files of logs uploaded in between. A log deleted in that moment is
named in the manifest as missing; files no row of the copied database names (uploads committed after
it) are dropped from the copy: the backup holds exactly the files its database names.
"""

from __future__ import annotations

import json
import shutil
import sqlite3
import subprocess
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, Engine, func, inspect, select, text
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.engine import make_engine
from app.db.models import FlightLog, User, utcnow
from app.errors import ConflictError, InputError
from app.storage import ensure_dirs
from app.store import SHA256_HEX, ObjectStore, open_store

MANIFEST = "manifest.json"
FORMAT = 1


@dataclass
class CheckReport:
    rows_without_files: list[str] = field(default_factory=list)  # "log 12 (a.bin): blobs/<sha> is missing"
    files_without_rows: list[str] = field(default_factory=list)  # paths under the data dir
    leftovers: list[str] = field(default_factory=list)  # tmp/ files of unfinished uploads or deletions

    @property
    def consistent(self) -> bool:
        return not self.rows_without_files and not self.files_without_rows

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "consistent": self.consistent}


def check(*, session: Session, settings: Settings) -> CheckReport:
    """Rows whose file is missing, files no row names (blobs, a deleted log's images), and leftovers."""
    report, store = CheckReport(), open_store(settings)
    logs = session.execute(select(FlightLog.id, FlightLog.original_name, FlightLog.sha256)).all()
    shas, ids = {row.sha256 for row in logs}, {str(row.id) for row in logs}
    blobs = {key.removeprefix("blobs/") for key in store.keys("blobs/")}
    for row in logs:
        if row.sha256 not in blobs:
            report.rows_without_files.append(f"log {row.id} ({row.original_name}): blobs/{row.sha256} "
                                             "is missing")
    report.files_without_rows += [f"blobs/{name}" for name in sorted(blobs) if name not in shas]
    folders = {key.split("/")[1] for key in store.keys("images/")}
    report.files_without_rows += [f"images/{name}" for name in sorted(folders) if name not in ids]
    report.files_without_rows += [key for key in store.keys("features/")
                                  if key.removeprefix("features/").removesuffix(".npz") not in ids]
    report.files_without_rows += [key for key in store.keys("plots/")
                                  if key.removeprefix("plots/").removesuffix(".json.gz") not in ids]
    local = [f"tmp/{p.name}" for p in settings.tmp_dir.iterdir()] if settings.tmp_dir.is_dir() else []
    report.leftovers = sorted({*local, *store.keys("tmp/")})
    return report


def _kind(engine: Engine) -> str:
    name = engine.dialect.name
    if name not in ("sqlite", "postgresql"):
        raise InputError(f"backups know SQLite and PostgreSQL, not {name}")
    return name


def _libpq_url(engine: Engine) -> str:
    """The database URL as pg_dump and pg_restore take it (no SQLAlchemy driver name)."""
    return engine.url.set(drivername="postgresql").render_as_string(hide_password=False)


def _copy_files(store: ObjectStore, target: Path, shas: set[str] | None = None) -> int:
    """Copy the blobs (only ``shas`` when given) and every log's images to ``target``; how many blobs."""
    count = 0
    (target / "blobs").mkdir(parents=True, exist_ok=True)
    for key in list(store.keys("blobs/")):
        name = key.removeprefix("blobs/")
        if not SHA256_HEX.fullmatch(name) or (shas is not None and name not in shas):
            continue
        if not (target / "blobs" / name).exists():
            try:
                store.fetch(key, target / "blobs" / name)
            except FileNotFoundError:
                continue  # its log was deleted meanwhile
            count += 1
    for key in list(store.keys("images/")) if shas is None else []:
        (target / key).parent.mkdir(parents=True, exist_ok=True)
        try:
            store.fetch(key, target / key)
        except FileNotFoundError:
            continue
    return count


def _dump(engine: Engine, target: Path) -> tuple[str, dict[str, int], int]:
    """The database copied into ``target``; the copy's file name, its logs (sha256 -> id), its users."""
    if _kind(engine) == "sqlite":
        path = target / "database.sqlite"
        source = sqlite3.connect(str(engine.url.database))
        copy = sqlite3.connect(str(path))
        try:
            source.backup(copy)  # a consistent snapshot, WAL included, while others write
        finally:
            copy.close()
            source.close()
        snapshot = make_engine(f"sqlite:///{path}")
        try:
            with snapshot.connect() as conn:
                return path.name, *_contents(conn)
        finally:
            snapshot.dispose()
    path = target / "database.pgdump"
    # pg_dump reads the snapshot this transaction exports: the rows listed here are the rows dumped
    with engine.connect() as conn:
        conn = conn.execution_options(isolation_level="REPEATABLE READ")
        with conn.begin():
            exported = conn.execute(text("SELECT pg_export_snapshot()")).scalar_one()
            logs, users = _contents(conn)
            _run(["pg_dump", "--format=custom", "--no-owner", f"--snapshot={exported}", f"--file={path}",
                  f"--dbname={_libpq_url(engine)}"])
    return path.name, logs, users


def _contents(conn: Connection) -> tuple[dict[str, int], int]:
    logs = {row.sha256: row.id for row in conn.execute(select(FlightLog.sha256, FlightLog.id))}
    return logs, conn.execute(select(func.count()).select_from(User)).scalar_one()


def _run(command: list[str]) -> None:
    try:
        done = subprocess.run(command, capture_output=True, text=True)
    except FileNotFoundError:
        raise InputError(f"{command[0]} is not installed (PostgreSQL's client tools)") from None
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["failed"])[-1]
        raise InputError(f"{command[0]}: {last}")


def backup(*, engine: Engine, settings: Settings, target: Path) -> dict[str, Any]:
    """A consistent copy of the database and the files in ``target`` (new or empty); its manifest."""
    if target.exists() and any(target.iterdir()):
        raise ConflictError(f"{target} is not empty: back up into a new folder")
    target.mkdir(parents=True, exist_ok=True)
    kind, store = _kind(engine), open_store(settings)
    copied = _copy_files(store, target)
    database, logs, users = _dump(engine, target)
    copied += _copy_files(store, target, set(logs))  # logs uploaded while the database was copied
    copied -= _prune(target, set(logs), {str(log_id) for log_id in logs.values()})
    missing = sorted(f"log {log_id}" for sha, log_id in logs.items() if not (target / "blobs" / sha).exists())
    manifest = {"format": FORMAT, "created_at": utcnow().isoformat(), "database": kind, "file": database,
                "logs": len(logs), "users": users, "blobs": copied, "missing_files": missing}
    (target / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def _prune(target: Path, shas: set[str], ids: set[str]) -> int:
    """Drop the copied files no row of the snapshot names (an upload committed after it, a log deleted
    before it); how many blobs went."""
    extra = [p for p in (target / "blobs").iterdir() if p.name not in shas]
    for path in extra:
        path.unlink()
    if (target / "images").is_dir():
        for folder in (target / "images").iterdir():
            if folder.name not in ids:
                shutil.rmtree(folder)
    return len(extra)


def restore(*, engine: Engine, settings: Settings, source: Path, replace: bool = False) -> dict[str, Any]:
    """The backup in ``source`` into this installation's database and data dir. The service must be
    stopped; a database that holds users or logs is replaced only with ``replace``."""
    try:
        manifest: dict[str, Any] = json.loads((source / MANIFEST).read_text())
    except (OSError, ValueError):
        raise InputError(f"{source} holds no propwatch backup ({MANIFEST} is missing or unreadable)"
                         ) from None
    kind = _kind(engine)
    if manifest.get("format") != FORMAT or manifest.get("database") != kind:
        raise InputError(f"the backup is of a {manifest.get('database')} database, this installation uses "
                         f"{kind}: restore it into the same kind")
    if not replace and _holds_data(engine):
        raise ConflictError("the database is not empty: restore into a new installation, or pass --replace")
    dump = source / str(manifest["file"])
    if kind == "sqlite":
        engine.dispose()
        backup_db = sqlite3.connect(str(dump))
        live = sqlite3.connect(str(engine.url.database))
        try:
            backup_db.backup(live)
        finally:
            live.close()
            backup_db.close()
    else:
        _run(["pg_restore", "--clean", "--if-exists", "--no-owner", f"--dbname={_libpq_url(engine)}",
              str(dump)])
    ensure_dirs(settings)
    store = open_store(settings)
    for path in sorted((source / "blobs").iterdir()):
        store.upload(f"blobs/{path.name}", path)
    for path in sorted((source / "images").rglob("*.png")) if (source / "images").is_dir() else []:
        store.upload(path.relative_to(source).as_posix(), path)
    return manifest


def _holds_data(engine: Engine) -> bool:
    if "users" not in inspect(engine).get_table_names():
        return False
    with Session(engine) as session:
        return any(session.scalar(select(func.count()).select_from(model)) for model in (User, FlightLog))
