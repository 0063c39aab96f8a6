"""Settings of the service, from the environment (prefix ``PROPWATCH_``) with safe defaults.

Everything the service keeps lives under one data dir: ``blobs/<sha256>`` (the uploaded logs),
``images/`` (PNG snowflakes), ``features/`` (scoring features), ``tmp/`` (uploads in flight) and, by
default, the SQLite database. With ``store_url`` the logs, pictures and features live in an
S3-compatible object store instead (app.store), and web servers and workers need share no disk.
"""

from __future__ import annotations

import secrets
from functools import cached_property
from pathlib import Path
from urllib.parse import urlsplit

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

MIN_SECRET_CHARS = 32


def parse_store_url(url: str) -> tuple[str, str]:
    """``s3://bucket/some/prefix`` as (bucket, "some/prefix/"); ValueError for anything else."""
    parts = urlsplit(url)
    if parts.scheme != "s3" or not parts.netloc:
        raise ValueError(f"PROPWATCH_STORE_URL must look like s3://bucket or s3://bucket/prefix, not {url!r}")
    prefix = parts.path.strip("/")
    return parts.netloc, f"{prefix}/" if prefix else ""


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="PROPWATCH_", frozen=True)

    data_dir: Path = Path("data")
    database_url: str | None = None  # default: SQLite in the data dir
    store_url: str | None = None  # s3://bucket[/prefix]; default: files in the data dir
    s3_endpoint_url: str | None = None  # an S3-compatible server other than AWS, e.g. http://minio:9000
    s3_region: str = "us-east-1"
    secret_key: str | None = None  # signs session cookies; required outside demo mode
    demo: bool = False
    max_upload_bytes: int = Field(default=512 * 1024 * 1024, gt=0)
    job_lease_s: float = Field(default=60.0, gt=0)
    job_max_attempts: int = Field(default=3, ge=1)
    job_retry_base_s: float = Field(default=5.0, ge=0)
    # only the fallback: a new job wakes idle workers at once (app.services.wakeup)
    worker_poll_s: float = Field(default=5.0, gt=0)
    # a worker's CPU priority below the web server's (os.nice): on a shared machine pages stay quick while
    # analyses wait; 0 keeps the priority it was started with
    worker_nice: int = Field(default=10, ge=0, le=19)
    # webhook deliveries (app.services.webhooks): tries, the first pause (doubling), and the answer's wait
    webhook_max_attempts: int = Field(default=6, ge=1)
    webhook_retry_base_s: float = Field(default=10.0, ge=0)
    webhook_timeout_s: float = Field(default=10.0, gt=0)
    session_max_age_s: int = Field(default=14 * 24 * 3600, gt=0)
    # failed logins allowed per account and per client address within the window (app.web.login_limits)
    login_failures_per_account: int = Field(default=5, ge=1)
    login_failures_per_address: int = Field(default=20, ge=1)
    login_window_s: float = Field(default=300.0, gt=0)
    # slow clients (app.web.protocol, app.web.limits): a request's headers must arrive within this, its
    # body must not pause longer than this, and serve takes at most this many connections at once
    header_timeout_s: float = Field(default=10.0, gt=0)
    body_idle_timeout_s: float = Field(default=30.0, gt=0)
    max_connections: int = Field(default=500, ge=1)
    # web processes serve runs (app.web.processes); each takes its share of the login limits and connections
    web_processes: int = Field(default=1, ge=1)
    tmp_sweep_s: float = Field(default=600.0, gt=0)  # how often serve clears tmp/ of what died processes left
    secure_cookies: bool = False  # session cookies always Secure; else only on requests that came by HTTPS
    forwarded_allow_ips: str = "127.0.0.1"  # proxies whose X-Forwarded-Proto/-For uvicorn trusts ("*": any)

    @model_validator(mode="after")
    def _store_url_is_s3(self) -> Settings:
        if self.store_url is not None:
            parse_store_url(self.store_url)
        return self

    @model_validator(mode="after")
    def _secret_is_safe(self) -> Settings:
        if self.secret_key is None and not self.demo:
            return self  # commands without a web server need none; create_app checks again
        if self.secret_key is not None and len(self.secret_key) < MIN_SECRET_CHARS:
            raise ValueError(f"PROPWATCH_SECRET_KEY must be at least {MIN_SECRET_CHARS} characters")
        return self

    @cached_property
    def db_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'propwatch.db').resolve()}"

    @cached_property
    def signing_key(self) -> str:
        """The cookie-signing secret: the configured one, or in demo mode a random one of this process
        (its sessions end with it). A key known to all would let anyone forge the demo admin's session."""
        if self.secret_key is not None:
            return self.secret_key
        if self.demo:
            return secrets.token_urlsafe(32)
        raise ValueError("PROPWATCH_SECRET_KEY is not set (a random string of 32+ characters; "
                         "only demo mode runs without one)")

    @property
    def blobs_dir(self) -> Path:
        return self.data_dir / "blobs"

    @property
    def images_dir(self) -> Path:
        return self.data_dir / "images"

    @property
    def features_dir(self) -> Path:
        return self.data_dir / "features"

    @property
    def tmp_dir(self) -> Path:
        return self.data_dir / "tmp"
