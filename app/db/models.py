"""Typed SQLAlchemy models. The database holds metadata; log files and PNGs live in the data dir."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, Literal

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
    UniqueConstraint,
    text,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship
from sqlalchemy.types import TypeDecorator

Role = Literal["viewer", "maintainer", "admin"]
ROLES: tuple[Role, ...] = ("viewer", "maintainer", "admin")


def utcnow() -> datetime:
    return datetime.now(UTC)


class UtcDateTime(TypeDecorator[datetime]):
    """Timezone-aware UTC on every engine: SQLite stores no zone, so it is put back on read."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetimes are not stored; use UTC")
        return value.astimezone(UTC)

    def process_result_value(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


class Base(DeclarativeBase):
    type_annotation_map = {datetime: UtcDateTime, dict[str, Any]: JSON, list[Any]: JSON}


class User(Base):
    __tablename__ = "users"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(64), unique=True)
    password_hash: Mapped[str | None] = mapped_column(String(256))
    role: Mapped[str] = mapped_column(String(16))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    disabled: Mapped[bool] = mapped_column(Boolean, default=False)


class UserSession(Base):
    """A browser's login, known to the server so it can end it: the cookie carries the key, the
    database its sha256 (logout, a password change, a disabled user, an admin end them)."""

    __tablename__ = "user_sessions"

    id: Mapped[int] = mapped_column(primary_key=True)
    key_hash: Mapped[str] = mapped_column(String(64), unique=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    ended_at: Mapped[datetime | None]


class ApiToken(Base):
    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(64))
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)  # sha256 hex; the token is shown once
    prefix: Mapped[str] = mapped_column(String(12))  # enough to recognise a token in a list
    role: Mapped[str] = mapped_column(String(16))
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    last_used_at: Mapped[datetime | None]
    revoked_at: Mapped[datetime | None]


class Airframe(Base):
    __tablename__ = "airframes"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(128), unique=True)
    board_id: Mapped[str | None] = mapped_column(String(128), unique=True)  # from the log, when it has one
    frame: Mapped[str | None] = mapped_column(String(64))
    firmware: Mapped[str | None] = mapped_column(String(128))
    notes: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    # its logs, kept by the database's triggers (revision f8b0c2d4e6a7): read it with a column select,
    # a loaded object's copy does not follow later writes
    flights: Mapped[int] = mapped_column(Integer, server_default=text("0"))

    logs: Mapped[list[FlightLog]] = relationship(back_populates="airframe")
    baselines: Mapped[list[Baseline]] = relationship(back_populates="airframe")


class FlightLog(Base):
    __tablename__ = "flight_logs"
    # an airframe's history, newest first, in keyset pages
    __table_args__ = (Index("ix_flight_logs_airframe_flown", "airframe_id", "flown_at", "id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    sha256: Mapped[str] = mapped_column(String(64), unique=True)
    original_name: Mapped[str] = mapped_column(String(255))  # sanitized
    size_bytes: Mapped[int] = mapped_column(Integer)
    format: Mapped[str] = mapped_column(String(32))
    uploader: Mapped[str | None] = mapped_column(String(64))  # user or token name
    uploaded_at: Mapped[datetime] = mapped_column(default=utcnow)
    flight_start_utc: Mapped[datetime | None]
    # when it flew as far as the log tells, else when it was uploaded: what histories are sorted by
    flown_at: Mapped[datetime] = mapped_column(default=utcnow)
    duration_s: Mapped[float | None] = mapped_column(Float)
    airframe_name_given: Mapped[str | None] = mapped_column(String(128))
    airframe_id: Mapped[int | None] = mapped_column(ForeignKey("airframes.id", ondelete="SET NULL"))
    # its newest analysis, kept by the database's triggers as flights is
    latest_analysis_id: Mapped[int | None] = mapped_column(Integer)
    latest_verdict: Mapped[str | None] = mapped_column(String(16))

    airframe: Mapped[Airframe | None] = relationship(back_populates="logs")
    jobs: Mapped[list[Job]] = relationship(back_populates="log", cascade="all, delete-orphan")
    analyses: Mapped[list[Analysis]] = relationship(back_populates="log", cascade="all, delete-orphan",
                                                    order_by="Analysis.id")


class Job(Base):
    __tablename__ = "jobs"
    # claims take the most urgent due job: (status, priority, run_after); a log's latest job: (log_id, id)
    __table_args__ = (Index("ix_jobs_claim", "status", "priority", "run_after"),
                      Index("ix_jobs_log_latest", "log_id", "id"))

    id: Mapped[int] = mapped_column(primary_key=True)
    kind: Mapped[str] = mapped_column(String(32))  # "analyze" a log, or build a "baseline"
    log_id: Mapped[int | None] = mapped_column(ForeignKey("flight_logs.id", ondelete="CASCADE"))
    baseline_id: Mapped[int | None] = mapped_column(ForeignKey("baselines.id", ondelete="CASCADE"),
                                                    index=True)
    priority: Mapped[int] = mapped_column(Integer, default=0, server_default=text("0"))  # lower runs first
    status: Mapped[str] = mapped_column(String(16), default="queued")
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    max_attempts: Mapped[int] = mapped_column(Integer, default=3)
    run_after: Mapped[datetime] = mapped_column(default=utcnow)  # backoff between attempts
    lease_until: Mapped[datetime | None]
    worker: Mapped[str | None] = mapped_column(String(128))
    last_error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]

    log: Mapped[FlightLog | None] = relationship(back_populates="jobs")


class Baseline(Base):
    __tablename__ = "baselines"

    id: Mapped[int] = mapped_column(primary_key=True)
    airframe_id: Mapped[int] = mapped_column(ForeignKey("airframes.id", ondelete="CASCADE"), index=True)
    note: Mapped[str] = mapped_column(Text, default="")
    created_by: Mapped[str | None] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    active: Mapped[bool] = mapped_column(Boolean, default=True)
    # "ready"; "building" while a worker reads its flights' logs (never active then); "failed" with error
    state: Mapped[str] = mapped_column(String(16), default="ready", server_default=text("'ready'"))
    error: Mapped[str | None] = mapped_column(Text)
    engine_version: Mapped[str] = mapped_column(String(16))
    params: Mapped[dict[str, Any]]
    stats: Mapped[dict[str, Any]]  # per axis: healthy_mean, healthy_std, threshold
    reference: Mapped[dict[str, Any]]  # everything needed to score against it again
    # what the engine says of the baseline beyond its numbers: {"strength": Baseline.strength()}
    details: Mapped[dict[str, Any]] = mapped_column(default=dict, server_default=text("'{}'"))

    airframe: Mapped[Airframe] = relationship(back_populates="baselines")
    sources: Mapped[list[BaselineLog]] = relationship(cascade="all, delete-orphan")


class MaintenanceEvent(Base):
    """What a crew did to an airframe. A propeller or motor change retires its baseline: the vibration
    it describes is gone, and the next healthy flights make the new one."""

    __tablename__ = "maintenance_events"
    __table_args__ = (Index("ix_maintenance_airframe_done", "airframe_id", "done_at", "id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    airframe_id: Mapped[int] = mapped_column(ForeignKey("airframes.id", ondelete="CASCADE"))
    kind: Mapped[str] = mapped_column(String(16))  # propeller | motor | inspection | other
    rotor: Mapped[int | None]  # the motor number it concerns, when one
    note: Mapped[str] = mapped_column(Text, default="")
    done_at: Mapped[datetime] = mapped_column(default=utcnow)
    created_by: Mapped[str | None] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    retired_baseline_id: Mapped[int | None] = mapped_column(ForeignKey("baselines.id", ondelete="SET NULL"))


class Webhook(Base):
    """Where to tell a fleet's tooling about a flight judged suspect or fault, or a job that failed: a URL
    and the secret its deliveries are signed with; for one airframe or (airframe_id None) the fleet."""

    __tablename__ = "webhooks"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(128))
    url: Mapped[str] = mapped_column(String(2000))
    secret: Mapped[str] = mapped_column(String(256))  # kept: every delivery is signed with it
    airframe_id: Mapped[int | None] = mapped_column(ForeignKey("airframes.id", ondelete="CASCADE"))
    created_by: Mapped[str | None] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class WebhookDelivery(Base):
    """One event to one webhook: sent by a worker, sent again after a growing pause until it is taken
    (2xx) or its attempts run out. The delivery log admins read."""

    __tablename__ = "webhook_deliveries"
    # a worker takes the next due one: (status, run_after); a webhook's log, newest first: (webhook_id, id)
    __table_args__ = (Index("ix_deliveries_due", "status", "run_after"),
                      Index("ix_deliveries_webhook", "webhook_id", "id"))

    id: Mapped[int] = mapped_column(primary_key=True)
    webhook_id: Mapped[int] = mapped_column(ForeignKey("webhooks.id", ondelete="CASCADE"))
    event: Mapped[str] = mapped_column(String(32))  # verdict | job_failed
    log_id: Mapped[int | None] = mapped_column(ForeignKey("flight_logs.id", ondelete="SET NULL"))
    body: Mapped[str] = mapped_column(Text)  # the JSON sent, byte for byte what is signed
    status: Mapped[str] = mapped_column(String(16), default="queued")  # queued | sending | delivered | failed
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    max_attempts: Mapped[int] = mapped_column(Integer, default=6)
    run_after: Mapped[datetime] = mapped_column(default=utcnow)
    lease_until: Mapped[datetime | None]
    last_status: Mapped[int | None]  # the receiver's last HTTP status; None: no answer
    last_error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    delivered_at: Mapped[datetime | None]


class BaselineLog(Base):
    __tablename__ = "baseline_logs"

    baseline_id: Mapped[int] = mapped_column(ForeignKey("baselines.id", ondelete="CASCADE"), primary_key=True)
    log_id: Mapped[int] = mapped_column(ForeignKey("flight_logs.id", ondelete="CASCADE"), primary_key=True)

    log: Mapped[FlightLog] = relationship()


class Analysis(Base):
    __tablename__ = "analyses"
    __table_args__ = (Index("ix_analyses_log_latest", "log_id", "id"),)  # a log's latest analysis

    id: Mapped[int] = mapped_column(primary_key=True)
    log_id: Mapped[int] = mapped_column(ForeignKey("flight_logs.id", ondelete="CASCADE"))
    baseline_id: Mapped[int | None] = mapped_column(ForeignKey("baselines.id", ondelete="SET NULL"))
    engine_version: Mapped[str] = mapped_column(String(16))
    params: Mapped[dict[str, Any]]
    status: Mapped[str] = mapped_column(String(16))  # ok | no_hover | no_baseline
    verdict: Mapped[str] = mapped_column(String(16))
    reason: Mapped[str] = mapped_column(Text)
    stream: Mapped[str | None] = mapped_column(String(64))
    hover_windows: Mapped[list[Any]]
    # the analyze --json additions: evidence, second_opinion, suspect_rotor ({} for older rows)
    details: Mapped[dict[str, Any]] = mapped_column(default=dict, server_default=text("'{}'"))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    log: Mapped[FlightLog] = relationship(back_populates="analyses")
    axes: Mapped[list[AxisResult]] = relationship(cascade="all, delete-orphan", order_by="AxisResult.axis")


class AxisResult(Base):
    __tablename__ = "axis_results"
    __table_args__ = (UniqueConstraint("analysis_id", "axis"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    analysis_id: Mapped[int] = mapped_column(ForeignKey("analyses.id", ondelete="CASCADE"))
    axis: Mapped[str] = mapped_column(String(1))
    similarity: Mapped[float] = mapped_column(Float)
    threshold: Mapped[float] = mapped_column(Float)
    suspect_below: Mapped[float] = mapped_column(Float)
    verdict: Mapped[str] = mapped_column(String(16))
    image_path: Mapped[str | None] = mapped_column(String(255))  # relative to the data dir


class AuditEvent(Base):
    __tablename__ = "audit_events"

    id: Mapped[int] = mapped_column(primary_key=True)
    at: Mapped[datetime] = mapped_column(default=utcnow, index=True)
    actor: Mapped[str | None] = mapped_column(String(64))
    action: Mapped[str] = mapped_column(String(32))  # upload, delete, set_baseline, rename, merge, ...
    target: Mapped[str] = mapped_column(String(255))
    detail: Mapped[dict[str, Any]] = mapped_column(default=dict)
