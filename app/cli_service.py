"""The service commands of ``propwatch``: migrate, worker, serve, user create, token create.

SQLAlchemy, the services, the web app and process handling are imported when one of these runs, so that
``inspect`` and ``analyze`` start without them. Bad PROPWATCH_ settings exit 2; a database that cannot be
used exits 1.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from app.errors import InputError, PropwatchError
from app.runtime import freeze_heap

if TYPE_CHECKING:
    from pydantic import ValidationError
    from sqlalchemy import Engine

    from app.config import Settings

ROLES = ("viewer", "maintainer", "admin")  # app.db.models.ROLES, named here without importing SQLAlchemy
ACTOR = "cli"
Command = Callable[[argparse.Namespace], int]


class UsageError(Exception):
    """The command, its options or its PROPWATCH_ settings cannot be used as given (exit 2)."""


def _settings_error(err: ValidationError) -> str:
    first = err.errors()[0]
    field = "_".join(str(part) for part in first["loc"]).upper()
    message = str(first["msg"]).removeprefix("Value error, ")
    return f"PROPWATCH_{field}: {message}" if field else message


def service_command(run: Command) -> Command:
    """Settings and database failures as one line on stderr instead of a traceback."""

    @functools.wraps(run)
    def wrapped(args: argparse.Namespace) -> int:
        from pydantic import ValidationError
        from sqlalchemy.exc import SQLAlchemyError

        try:
            return run(args)
        except ValidationError as err:
            raise UsageError(_settings_error(err)) from None
        except SQLAlchemyError as err:
            text = str(getattr(err, "orig", None) or err).strip()
            line = text.splitlines()[0] if text else type(err).__name__
            raise PropwatchError(f"the database cannot be used: {line}") from None

    return wrapped


def load_settings(**overrides: Any) -> Settings:
    from app.config import Settings

    return Settings(**overrides)


def open_engine(settings: Settings) -> Engine:
    from app.db.engine import make_engine
    from app.storage import ensure_dirs

    ensure_dirs(settings)  # the default SQLite file lives in the data dir
    return make_engine(settings.db_url)


def _revisions(engine: Engine) -> tuple[str | None, str | None]:
    """The schema revision of the database and the one this release needs."""
    from alembic.migration import MigrationContext
    from alembic.script import ScriptDirectory

    from app.db.migrate import alembic_config

    with engine.connect() as conn:
        current = MigrationContext.configure(conn).get_current_revision()
    return current, ScriptDirectory.from_config(alembic_config("sqlite://")).get_current_head()


def require_schema(engine: Engine) -> None:
    current, head = _revisions(engine)
    if current != head:
        state = "empty" if current is None else f"at revision {current}, this release needs {head}"
        raise PropwatchError(f"the database schema is {state}: run `propwatch migrate` first")


def _log_to_stderr() -> None:
    import logging

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")


@service_command
def _migrate(_args: argparse.Namespace) -> int:
    from app.db.migrate import upgrade

    engine = open_engine(load_settings())
    try:
        upgrade(engine)
        print(f"the database schema is at revision {_revisions(engine)[0]}")
    finally:
        engine.dispose()
    return 0


@service_command
def _worker(args: argparse.Namespace) -> int:
    import threading

    from app.db.engine import session_factory
    from app.store import open_store
    from app.worker import GRACE_S, run_worker, stop_on_signals
    from app.worker_processes import stop_with_parent

    settings = load_settings()
    engine = open_engine(settings)
    require_schema(engine)
    open_store(settings).check()  # a store it cannot reach: one clear line now, not failed jobs later
    _log_to_stderr()
    stop = threading.Event()
    stop_on_signals(stop)
    if args.parent is not None:
        stop_with_parent(args.parent, stop)
    grace_s = GRACE_S if args.grace is None else args.grace
    if settings.worker_nice:
        os.nice(settings.worker_nice)
    freeze_heap()
    run_worker(settings, stop=stop, max_jobs=args.max_jobs, idle_exit=args.exit_when_idle, grace_s=grace_s,
               factory=session_factory(engine))
    return 0


def _read_password(from_stdin: bool) -> str:
    """From stdin's first line, or typed twice at a prompt; never a default."""
    if from_stdin:
        return sys.stdin.readline().rstrip("\r\n")
    import getpass

    password = getpass.getpass("password: ")
    if getpass.getpass("password again: ") != password:
        raise InputError("the two passwords differ")
    return password


@service_command
def _user_create(args: argparse.Namespace) -> int:
    from app.db.engine import begin_write, session_factory, session_scope
    from app.services import users

    engine = open_engine(load_settings())
    require_schema(engine)  # before the password is typed, not after
    password = _read_password(args.password_stdin)
    with session_scope(session_factory(engine)) as session:
        begin_write(session)  # a running server's writers may hold the lock: wait for it, do not fail
        users.create_user(session=session, name=args.name, role=args.role, password=password, actor=ACTOR)
    print(f"created the {args.role} {args.name}")
    return 0


@service_command
def _token_create(args: argparse.Namespace) -> int:
    from app.db.engine import begin_write, session_factory, session_scope
    from app.services import users

    engine = open_engine(load_settings())
    require_schema(engine)
    with session_scope(session_factory(engine)) as session:
        begin_write(session)
        _, plain = users.create_token(session=session, name=args.name, role=args.role, created_by=None,
                                      actor=ACTOR)
    print(plain)  # alone on stdout, for scripts; only its hash is stored
    print("the token is shown this once; store it now", file=sys.stderr)
    return 0


@service_command
def _serve(args: argparse.Namespace) -> int:
    import logging
    import tempfile
    import threading

    import uvicorn

    from app.db.engine import session_factory
    from app.db.migrate import upgrade
    from app.services.demo import seed_demo
    from app.storage import sweep_tmp
    from app.store import open_store
    from app.web import processes as web_processes
    from app.web.app import create_app
    from app.web.protocol import bounded_headers
    from app.worker_processes import exit_on_sigterm, start_worker, stop_workers, supervise

    settings = load_settings(**({"demo": True} if args.demo else {}))
    try:
        settings.signing_key  # noqa: B018 - refuse before anything is started
    except ValueError as err:
        raise UsageError(str(err)) from None
    _log_to_stderr()
    engine = open_engine(settings)
    upgrade(engine)
    open_store(settings).check()
    if swept := sweep_tmp(settings):
        logging.getLogger("app.serve").info("removed %d unfinished upload(s) from %s", swept,
                                            settings.tmp_dir)
    # Form parsing spools a file part past 1 MB to the temp dir: keep it on the data dir's disk, which
    # the upload limits are sized for, and never on a system temp dir (often a small tmpfs).
    tempfile.tempdir = str(settings.tmp_dir)
    if settings.demo:
        login = seed_demo(settings=settings, factory=session_factory(engine))
        if login is not None and login.password is not None:
            print(f"demo login: {login.name} / {login.password} (shown this once)")
        else:
            print("demo data seeded before: log in with the demo login printed then")
    host = f"[{args.host}]" if ":" in args.host else args.host
    print(f"propwatch: serving on http://{host}:{args.port}/", flush=True)
    workers = [start_worker(settings) for _ in range(args.workers)]
    stop = threading.Event()
    supervise(workers, settings, stop)
    processes = args.web_processes or settings.web_processes
    exit_on_sigterm()
    try:
        if processes > 1:
            engine.dispose()  # each web process opens its own
            web_processes.run(settings, host=args.host, port=args.port, count=processes)
        else:
            config = uvicorn.Config(create_app(settings, engine), host=args.host, port=args.port,
                                    log_level="info", proxy_headers=True,
                                    forwarded_allow_ips=settings.forwarded_allow_ips,
                                    http=bounded_headers(settings.header_timeout_s),
                                    limit_concurrency=settings.max_connections)
            freeze_heap()
            uvicorn.Server(config).run()
    except KeyboardInterrupt:
        pass
    finally:
        stop.set()
        stop_workers(workers)
    return 0


def _count(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}")
        return value

    return parse


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError("must be 0 or more seconds")
    return value


def add_service_commands(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    migrate = commands.add_parser("migrate", help="create or upgrade the database schema")
    migrate.set_defaults(run=_migrate)

    worker = commands.add_parser(
        "worker", help="run analysis jobs from the database (one per process; start more for more)",
        description="Claim analysis jobs from the database (PROPWATCH_DATABASE_URL) and run them on the "
        "logs in the data dir (PROPWATCH_DATA_DIR). SIGTERM or SIGINT: finish the current job within the "
        "grace period or give it back, then exit 0.",
    )
    worker.add_argument("--grace", type=_seconds, default=None, metavar="S",
                        help="after SIGTERM, how long the current job may still run before it is given "
                        "back (app.worker.GRACE_S, 30)")
    worker.add_argument("--max-jobs", type=_count(1), default=None, metavar="N", help="exit after N jobs")
    worker.add_argument("--exit-when-idle", action="store_true", help="exit when no job is due")
    # serve's own pid, given by serve: the worker stops when that process is no longer its parent
    worker.add_argument("--parent", type=_count(1), default=None, help=argparse.SUPPRESS)
    worker.set_defaults(run=_worker)

    serve = commands.add_parser(
        "serve", help="upgrade the schema, then serve the web app with N worker processes",
        description="Upgrade the schema, start N worker processes and serve the web app and the REST API. "
        "--demo (or PROPWATCH_DEMO=1) seeds a simulated fleet into an empty database and prints a login.",
    )
    serve.add_argument("--host", default="127.0.0.1", help="address to listen on (127.0.0.1)")
    serve.add_argument("--port", type=_count(1), default=8000, help="port to listen on (8000)")
    serve.add_argument("--workers", type=_count(0), default=1, metavar="N",
                       help="worker processes to start (1; 0 when workers run elsewhere)")
    serve.add_argument("--web-processes", type=_count(1), default=None, metavar="N",
                       help="web server processes on the port (PROPWATCH_WEB_PROCESSES, 1): one per core "
                       "serves more at once")
    serve.add_argument("--demo", action="store_true", help="seed the demo fleet when the database is empty")
    serve.set_defaults(run=_serve)

    for noun, run in (("user", _user_create), ("token", _token_create)):
        group = commands.add_parser(noun, help=f"manage {'API tokens' if noun == 'token' else 'users'}")
        actions = group.add_subparsers(dest="action", required=True, metavar="ACTION")
        create = actions.add_parser("create", help=f"create a{'n API' if noun == 'token' else ''} {noun}")
        create.add_argument("name", metavar="NAME", help="1-64 letters, digits, '.', '_' or '-'")
        create.add_argument("--role", choices=ROLES, required=True)
        if noun == "user":
            create.add_argument("--password-stdin", action="store_true",
                                help="read the password from stdin's first line instead of prompting")
        create.set_defaults(run=run)
