"""compose.yaml, the production set-up docs/deploy.md describes, read as docker compose reads it: its
propwatch services run commands the CLI has, with settings the service knows, against the database,
bucket and store the file itself creates. (No container engine runs here; the Dockerfile is linted by
hadolint in `make lint`.)"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import yaml

from app.cli import build_parser
from app.config import Settings, parse_store_url

COMPOSE = Path(__file__).resolve().parents[1] / "compose.yaml"


VARIABLE = re.compile(r"\$\{(\w+)(?::?[?-][^}]*)?\}")


def _compose() -> dict[str, Any]:
    """The file with ``${NAME:?message}`` given a value, as compose interpolates it."""
    text = VARIABLE.sub(lambda m: f"given-{m.group(1).lower()}", COMPOSE.read_text()).replace("$$", "$")
    loaded: dict[str, Any] = yaml.safe_load(text)  # merge keys (<<) as compose has them
    return loaded


def _propwatch_services(compose: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {name: s for name, s in compose["services"].items() if s.get("image") == "propwatch"}


def test_the_web_server_and_workers_run_commands_the_cli_has() -> None:
    services = _propwatch_services(_compose())
    assert set(services) == {"web", "worker"}
    parser = build_parser()
    for service in services.values():
        parser.parse_args(service["command"])  # an unknown command or option exits here
    assert services["web"]["command"][:1] == ["serve"] and services["worker"]["command"] == ["worker"]
    assert services["worker"]["healthcheck"] == {"disable": True}  # the image's check asks a web server
    assert services["worker"]["deploy"]["replicas"] >= 2


def test_every_propwatch_setting_in_it_is_one_the_service_reads() -> None:
    known = {f"PROPWATCH_{name.upper()}" for name in Settings.model_fields}
    for name, service in _propwatch_services(_compose()).items():
        given = {key for key in service["environment"] if key.startswith("PROPWATCH_")}
        assert given <= known, f"{name}: {sorted(given - known)}"
        assert {"PROPWATCH_DATABASE_URL", "PROPWATCH_STORE_URL", "PROPWATCH_S3_ENDPOINT_URL"} <= given


def test_the_database_bucket_and_store_it_names_are_the_ones_it_runs() -> None:
    compose = _compose()
    services = compose["services"]
    for service in _propwatch_services(compose).values():
        env = service["environment"]
        database = urlsplit(env["PROPWATCH_DATABASE_URL"])
        assert database.scheme == "postgresql+psycopg" and database.hostname in services
        assert database.path == f"/{services['postgres']['environment']['POSTGRES_DB']}"
        bucket, _ = parse_store_url(env["PROPWATCH_STORE_URL"])
        assert f"store/{bucket}" in " ".join(services["bucket"]["command"])
        assert urlsplit(env["PROPWATCH_S3_ENDPOINT_URL"]).hostname in services
        assert env["AWS_ACCESS_KEY_ID"] == services["minio"]["environment"]["MINIO_ROOT_USER"]
    assert "PROPWATCH_SECRET_KEY" in services["web"]["environment"]
    assert services["worker"]["depends_on"]["web"]["condition"] == "service_healthy"  # web migrates first
