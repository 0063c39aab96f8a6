"""`propwatch backup DIR`, `restore DIR` and `check`: a consistent copy of the database and the files
while the service runs, that copy put back into a new installation, and whether rows and files agree
(app.services.backup). Exit codes: 0 ok, 1 unusable input or (check) rows and files that disagree,
2 usage."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.cli_service import load_settings, open_engine, require_schema, service_command


@service_command
def _backup(args: argparse.Namespace) -> int:
    from app.services.backup import backup

    settings = load_settings()
    engine = open_engine(settings)
    try:
        require_schema(engine)
        manifest = backup(engine=engine, settings=settings, target=Path(args.dir))
    finally:
        engine.dispose()
    print(f"backed up {manifest['logs']} logs ({manifest['blobs']} files) and {manifest['users']} users "
          f"to {args.dir}")
    for name in manifest["missing_files"]:
        print(f"{name} was deleted while the backup ran: its row is in the backup, its file is not")
    return 0


@service_command
def _restore(args: argparse.Namespace) -> int:
    from app.db.migrate import upgrade
    from app.services.backup import restore

    settings = load_settings()
    engine = open_engine(settings)
    try:
        manifest = restore(engine=engine, settings=settings, source=Path(args.dir), replace=args.replace)
        upgrade(engine)  # a backup of an older release comes up to this one's schema
    finally:
        engine.dispose()
    print(f"restored {manifest['logs']} logs and {manifest['users']} users from {args.dir} "
          f"(backed up {manifest['created_at']})")
    return 0


@service_command
def _check(args: argparse.Namespace) -> int:
    from app.db.engine import session_factory
    from app.services.backup import check

    settings = load_settings()
    engine = open_engine(settings)
    try:
        require_schema(engine)
        with session_factory(engine)() as session:
            report = check(session=session, settings=settings)
    finally:
        engine.dispose()
    if args.json:
        import json

        print(json.dumps(report.to_dict(), indent=2))
    else:
        for line in report.rows_without_files:
            print(f"row without its file: {line}")
        for line in report.files_without_rows:
            print(f"file without a row: {line}")
        for line in report.leftovers:
            print(f"left in tmp/ (removed by serve after an hour): {line}")
        if report.consistent:
            print("rows and files agree")
    return 0 if report.consistent else 1


def add_backup_commands(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    back = commands.add_parser("backup", help="copy the database and the files, while the service runs",
                               description="Copy the database (SQLite's online backup, or pg_dump) and the "
                               "logs and images into DIR, a new or empty folder.")
    back.add_argument("dir", metavar="DIR")
    back.set_defaults(run=_backup)
    restore = commands.add_parser("restore", help="put a backup into this installation (service stopped)",
                                  description="Restore a backup made by `propwatch backup` into the "
                                  "configured database and data dir, then migrate it to this release. "
                                  "Stop the service first.")
    restore.add_argument("dir", metavar="DIR")
    restore.add_argument("--replace", action="store_true",
                         help="replace a database that holds users or logs (otherwise refused)")
    restore.set_defaults(run=_restore)
    check = commands.add_parser("check", help="rows without files and files without rows (exit 1 if any)")
    check.add_argument("--json", action="store_true", help="print the report as JSON")
    check.set_defaults(run=_check)
