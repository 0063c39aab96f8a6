"""The JSON shapes of /api/v1 (DESIGN.md "REST"), as Pydantic models so /docs shows them."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

Axis = Literal["x", "y", "z"]
Verdict = Literal["healthy", "suspect", "fault", "unknown"]
JobState = Literal["queued", "running", "done", "failed"]
RoleName = Literal["viewer", "maintainer", "admin"]


class Problem(BaseModel):
    """Every error: one human-readable line."""

    detail: str


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid")  # a misspelt field is an error, not silently ignored


# -- logs and their analyses ------------------------------------------------------------------------

class Engine(BaseModel):
    version: str
    mode: Literal["paper", "baseline"]
    lag: int
    delta_deg: float
    arms: int
    image_px: int


class AxisStats(BaseModel):
    healthy_mean: float
    healthy_std: float
    threshold: float


class BaselineRef(BaseModel):
    """The baseline an analysis was scored against (it may have been replaced since)."""

    id: int
    files: list[str]
    log_ids: list[int]
    note: str
    axes: dict[Axis, AxisStats]


class HoverWindow(BaseModel):
    start_s: float
    end_s: float


class AxisScore(BaseModel):
    similarity: float = Field(description="Pearson r of the binary matrices, in [0, 1]")
    threshold: float
    verdict: Literal["healthy", "suspect", "fault"]


class FlightAnalysis(BaseModel):
    """One flight of the ``analyze --json`` shape, with the engine and baseline it was scored with."""

    engine: Engine
    baseline: BaselineRef | None
    file: str
    status: Literal["ok", "no_hover", "no_baseline", "unreadable"]
    error: str | None
    hover_windows: list[HoverWindow]
    axes: dict[Axis, AxisScore]
    verdict: Verdict
    reason: str


class LogRef(BaseModel):
    id: int
    status: JobState = Field(description="of the log's latest analysis job")
    airframe_id: int | None
    url: str = Field(description="the flight's HTML page")


class LogDetail(LogRef):
    file: str = Field(description="the uploaded file's name, sanitized")
    error: str | None = Field(description="why the latest job failed, when it did")
    analysis: FlightAnalysis | None = Field(description="the latest analysis, once the latest job is done")


# -- airframes ---------------------------------------------------------------------------------------

class AirframeOut(BaseModel):
    id: int
    name: str
    board_id: str | None
    frame: str | None
    firmware: str | None
    flights: int
    verdict: Verdict = Field(description="of the latest flight")
    last_flight_at: datetime | None
    has_baseline: bool


class AxisPoint(BaseModel):
    similarity: float
    threshold: float


class FlightRow(BaseModel):
    id: int
    time: datetime = Field(description="flight start (UTC) from the log, else the upload time")
    file: str
    verdict: Verdict
    status: JobState
    axes: dict[Axis, AxisPoint]


class BaselineEvent(BaseModel):
    id: int
    created_at: datetime
    created_by: str | None
    note: str
    active: bool
    log_ids: list[int]


class AirframeHistoryOut(BaseModel):
    airframe: AirframeOut
    flights: list[FlightRow] = Field(description="newest first")
    baselines: list[BaselineEvent] = Field(description="newest first")


class BaselineOut(BaselineEvent):
    airframe_id: int
    axes: dict[Axis, AxisStats]


class BaselineIn(_In):
    log_ids: list[int] = Field(min_length=1, description="healthy flights of this airframe")
    note: str = ""


class RenameIn(_In):
    name: str


class MergeIn(_In):
    from_id: int = Field(description="the airframe that is merged into this one and then deleted")


# -- users and tokens --------------------------------------------------------------------------------

class UserOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    role: RoleName
    created_at: datetime
    disabled: bool


class UserIn(_In):
    name: str
    role: RoleName
    password: str | None = Field(default=None, description="none: the user works with API tokens only")


class TokenOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    prefix: str = Field(description="the first characters of the token, to recognise it")
    role: RoleName
    created_at: datetime
    last_used_at: datetime | None
    revoked_at: datetime | None


class TokenIn(_In):
    name: str
    role: RoleName


class TokenCreated(TokenOut):
    token: str = Field(description="the token itself; shown this once, only its hash is stored")
