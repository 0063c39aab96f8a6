"""The JSON shapes of /api/v1 (DESIGN.md "REST"), as Pydantic models so /docs shows them."""

from __future__ import annotations

import unicodedata
from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field
from pydantic_core import PydanticCustomError

Axis = Literal["x", "y", "z"]
Verdict = Literal["healthy", "suspect", "fault", "unknown"]
JobState = Literal["queued", "running", "done", "failed"]
BaselineState = Literal["ready", "building", "failed"]
RoleName = Literal["viewer", "maintainer", "admin"]

MAX_ID = 2**31 - 1  # the largest id PostgreSQL's integer column holds (SQLite's holds more)
MAX_BASELINE_FLIGHTS = 1000
_LINE_BREAKS = frozenset("\t\n\r")


def _plain_text(text: str) -> str:
    """Text as typed: NUL and other control characters (tabs and line breaks aside) and unpaired
    surrogates are refused here; PostgreSQL would refuse NUL with a 500, and a page could not show them."""
    if any(unicodedata.category(c) in ("Cc", "Cs") and c not in _LINE_BREAKS for c in text):
        raise PydanticCustomError("control_characters", "must not contain control characters")
    return text


Text = Annotated[str, AfterValidator(_plain_text)]  # text a request brings in (refused: 400)
DbId = Annotated[int, Field(ge=1, le=MAX_ID)]  # an id inside a body or form: one a row can have


class Problem(BaseModel):
    """Every error: one human-readable line."""

    detail: str


def problem(description: str) -> dict[str, Any]:
    """An error answer's entry in a route's ``responses``."""
    return {"model": Problem, "description": description}


# the errors every API route can answer
API_ERRORS: dict[int | str, dict[str, Any]] = {
    401: problem("no valid credentials"), 403: problem("the caller's role may not do this"),
    422: problem("a field is missing or has the wrong type")}


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid")  # a misspelt field is an error, not silently ignored


# -- logs and their analyses ------------------------------------------------------------------------

class Engine(BaseModel):
    """The analysis engine and the snowflake parameters a result was made with (a result names them, so
    that it stays explainable after the engine changes)."""

    version: str = Field(description="the engine's version; changed whenever a score or verdict can move",
                         examples=["0.5"])
    mode: Literal["paper", "baseline"] = Field(
        description="baseline: each axis scaled by the baseline's own range (the default); paper: the "
                    "paper's per-window scaling")
    lag: int = Field(description="the symmetrized dot pattern's lag, in samples")
    delta_deg: float = Field(description="the angular gain of the snowflake's arms, in degrees")
    arms: int = Field(description="the number of mirrored arms of the snowflake")
    image_px: int = Field(description="the side of the scored (binary) snowflake grid, in pixels")


class AxisStats(BaseModel):
    """How alike the baseline's own healthy stretches are on one axis."""

    healthy_mean: float = Field(description="the mean similarity of a baseline stretch to the rest")
    healthy_std: float = Field(description="the spread of those similarities")
    threshold: float = Field(description="below this a flight of one group (16 s of steady flight) is a "
                                         "fault; a longer flight's own threshold (`axes.<axis>.threshold`) "
                                         "is higher, because a median over more groups varies less")


class BaselineStrength(BaseModel):
    """How far a baseline can be trusted, and what would make it stronger."""

    flights: int = Field(description="baseline flights that gave steady (hover) segments")
    thin: bool = Field(description="too few flights to confirm a fault: a flight it judges damaged is "
                                   "at most suspect")
    between_flight_std: dict[Axis, float] = Field(
        description="the spread of similarity expected between healthy flights, per axis, that the "
                    "thresholds allow for")
    between_flight_measured: dict[Axis, float | None] | None = Field(
        description="that spread as measured between the baseline's own flights, per axis; null when "
                    "the baseline has too few flights to measure it")
    advice: str | None = Field(description="what to do about a thin baseline, in words; null when it is "
                                           "not thin")


class BaselineRef(BaseModel):
    """The baseline an analysis was scored against (it may have been replaced since)."""

    id: int = Field(description="the baseline's id (GET /api/v1/airframes/{id}/history lists them)")
    files: list[str] = Field(description="the file names of its healthy flights")
    log_ids: list[int] = Field(description="the ids of its healthy flights")
    note: str = Field(description="what the maintainer noted when setting it")
    axes: dict[Axis, AxisStats] = Field(description="per axis, how alike its healthy stretches are")
    strength: BaselineStrength | None = Field(description="null for a baseline set before engine 0.3")


class HoverWindow(BaseModel):
    """A steady stretch of the flight the score uses."""

    start_s: float = Field(description="seconds since the log's start")
    end_s: float = Field(description="seconds since the log's start")


class AxisScore(BaseModel):
    similarity: float = Field(description="Pearson r of the flight's binary snowflake and the baseline's, "
                                          "in [0, 1]: the median over the flight's groups")
    threshold: float = Field(description="below this, this flight (with as many groups as it has) is a "
                                         "fault on this axis; it allows for the spread within and between "
                                         "healthy flights")
    verdict: Literal["healthy", "suspect", "fault"] = Field(description="this axis alone")


class Evidence(BaseModel):
    """How much steady flight the score rests on, and how much a score needs."""

    steady_s: float = Field(description="seconds of steady flight in the hover windows")
    windows: int = Field(description="steady stretches (hover windows) found")
    segments: int = Field(description="2 s segments scored, from all stretches together")
    used_s: float = Field(description="seconds of steady flight the score was drawn from")
    needed_s: float = Field(description="seconds of steady flight a score needs at least")


class Signal(BaseModel):
    """One signal of the second opinion, measured against the same airframe's baseline."""

    name: Literal["motor_outputs", "rotor_line", "vibe", "accel_level"] = Field(
        description="motor_outputs: each motor's share of the output; rotor_line: the vibration spectrum; "
                    "vibe: the autopilot's VIBE; accel_level: the accelerometer's spread")
    value: float | None = Field(description="motor_outputs: the hottest motor's share change (%); "
                                            "rotor_line: the vibration amplitude where the flight's spectrum "
                                            "rises most over the baseline's, as a ratio to it; vibe, "
                                            "accel_level: the largest per-axis ratio to the baseline; null "
                                            "without data")
    baseline: float | None = Field(description="the baseline's level there: that motor's share, the "
                                               "spectrum's amplitude density (m/s^2/sqrt(Hz)), VIBE or accel "
                                               "spread (m/s^2); null without data")
    says: Literal["damage", "healthy", "no_data"] = Field(
        description="what this signal alone says; no_data when the log or the baseline lacks it")
    text: str = Field(description="the signal in words, with its numbers")


class SecondOpinion(BaseModel):
    """What motor outputs, the vibration spectrum, VIBE and accel level say: shown next to the snowflake
    verdict; a motor far above its share or a strong vibration line raises a healthy verdict to suspect,
    and the reason says so."""

    signals: list[Signal] = Field(description="every signal, in a fixed order, with or without data")
    suspect_rotor: int | None = Field(description="the motor (ArduPilot numbering, from 1) whose output "
                                                  "rose most, once it stands out; named whatever the "
                                                  "verdict")
    rotor_text: str = Field(description="why that motor, or why none can be named")


class FlightAnalysis(BaseModel):
    """One flight of the ``analyze --json`` shape, with the engine and baseline it was scored with."""

    engine: Engine = Field(description="the engine and parameters it was made with")
    baseline: BaselineRef | None = Field(description="the baseline it was scored against; null without one")
    file: str = Field(description="the log's file name")
    status: Literal["ok", "no_hover", "no_baseline", "unreadable"] = Field(
        description="how the analysis went (the log's own `status` is its job's: queued, running, done, "
                    "failed): ok, scored; no_hover, too little steady flight to score; no_baseline, the "
                    "airframe has no baseline yet; unreadable, the log could not be read")
    error: str | None = Field(description="why the log could not be read; null otherwise")
    hover_windows: list[HoverWindow] = Field(description="the steady stretches found, oldest first")
    axes: dict[Axis, AxisScore] = Field(description="per axis, when the flight was scored")
    verdict: Verdict = Field(description="the flight's: healthy, suspect or fault; unknown when it could not "
                                         "be judged (`reason` says what is missing)")
    reason: str = Field(description="why, in words: the scores, the second opinion, or what is missing")
    evidence: Evidence | None = Field(description="the steady flight the score rests on (also for a flight "
                                                  "with too little of it); null when the flight was not "
                                                  "scored, and for analyses before engine 0.3")
    second_opinion: SecondOpinion | None = Field(description="null when the flight was not scored, and "
                                                             "for analyses before engine 0.3")
    suspect_rotor: int | None = Field(description="the motor to inspect first, only when the verdict is "
                                                  "suspect or fault and one motor stands out")


class LogRef(BaseModel):
    id: int = Field(description="the log's id")
    status: JobState = Field(description="of the log's latest analysis job")
    airframe_id: int | None = Field(description="the airframe it is a flight of; null while unknown (a "
                                                "log naming no board, uploaded without an airframe name)")
    url: str = Field(description="the flight's HTML page")
    api_url: str = Field(description="this log in the API (GET it for its state and verdict); an upload's "
                                     "answer gives it as its Location header too")


class Uploaded(LogRef):
    """An upload's answer: the log it made, or the one these bytes already are."""

    duplicate_of: int | None = Field(default=None, description="the stored log these bytes already are "
                                                               "(its id; the upload stored nothing)")
    airframe: str | None = Field(default=None, description="the name of the airframe the log is on")
    notice: str | None = Field(default=None, description="what the upload did not do, in words: a duplicate "
                                                         "keeps the airframe it is on, whatever name was "
                                                         "given now")


class LogRow(LogRef):
    file: str = Field(description="the uploaded file's name, sanitized")
    uploaded_at: datetime = Field(description="when it was uploaded (UTC)")
    uploaded_by: str | None = Field(description="the user or token that uploaded it")
    flown_at: datetime = Field(description="flight start (UTC) from the log, else the upload time")
    verdict: Verdict = Field(description="of the latest analysis; unknown before one, or without a baseline")


class LogPage(BaseModel):
    logs: list[LogRow] = Field(description="newest upload first: one page of them (`limit`)")
    next: str | None = Field(description="pass as `after` for the next page; null on the last one")


class AssignIn(_In):
    airframe: Text = Field(description="the airframe's name; a new name makes a new airframe",
                           examples=["quad 7"])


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
    state: BaselineState = Field("ready", description="`building` while a worker reads its flights' logs "
                                 "(it becomes active once built), `failed` when it cannot be built")
    error: str | None = Field(None, description="why it could not be built (`failed` only)")


class AirframeHistoryOut(BaseModel):
    airframe: AirframeOut
    flights: list[FlightRow] = Field(description="newest first: one page of them (`limit`)")
    baselines: list[BaselineEvent] = Field(description="newest first")
    next: str | None = Field(description="pass as `before` for the page of older flights; null: none older")


class BaselineOut(BaselineEvent):
    airframe_id: int
    axes: dict[Axis, AxisStats] = Field(description="empty until the baseline is built")
    strength: BaselineStrength | None = Field(description="null for a baseline set before engine 0.3")


class BaselineIn(_In):
    log_ids: list[DbId] = Field(min_length=1, max_length=MAX_BASELINE_FLIGHTS,
                                description="healthy flights of this airframe")
    note: Text = ""


class RenameIn(_In):
    name: Text


class MergeIn(_In):
    from_id: DbId = Field(description="the airframe that is merged into this one and then deleted")


# -- users and tokens --------------------------------------------------------------------------------

class UserOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    role: RoleName
    created_at: datetime
    disabled: bool


class UserIn(_In):
    name: Text
    role: RoleName
    password: str | None = Field(default=None, description="none: the user works with API tokens only")


class UserChange(_In):
    """What an admin changes of a user; the fields left out stay as they are."""

    role: RoleName | None = Field(default=None, description="applies to the user's next request")
    disabled: bool | None = Field(default=None, description="true ends every login of the user")
    password: str | None = Field(default=None, description="a new password (10 characters or more); "
                                                          "every login of the user ends")


class SessionsEnded(BaseModel):
    ended: int = Field(description="how many of the user's logins were open and are now ended")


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
    name: Text
    role: RoleName


class TokenCreated(TokenOut):
    token: str = Field(description="the token itself; shown this once, only its hash is stored")


# -- maintenance ---------------------------------------------------------------------------------------

class MaintenanceIn(_In):
    kind: Literal["propeller", "motor", "inspection", "other"] = Field(
        description="propeller or motor: a change that retires the active baseline (the next healthy "
                    "flights make the new one); inspection or other: recorded only")
    rotor: int | None = Field(default=None, ge=1, le=12, description="the motor number it concerns")
    note: Text = Field(default="", max_length=2000, examples=["replaced the prop on motor 2 (chipped tip)"])
    done_at: datetime | None = Field(default=None, description="when the work was done (default: now); "
                                                               "with a time zone")


class MaintenanceOut(BaseModel):
    id: int
    airframe_id: int
    kind: str
    rotor: int | None
    note: str
    done_at: datetime
    created_by: str | None
    created_at: datetime
    retired_baseline_id: int | None = Field(description="the baseline this change retired, if any")
    text: str = Field(description="the event in words, e.g. 'propeller changed on motor 2 on 2026-12-20'")


class MaintenancePage(BaseModel):
    events: list[MaintenanceOut] = Field(description="last recorded first")
    next: int | None = Field(description="pass as `before` for the next page; null on the last page")


# -- webhooks ------------------------------------------------------------------------------------------

class WebhookIn(_In):
    name: Text = Field(default="", max_length=128, description="what it is for (default: the URL's host)")
    url: Text = Field(max_length=2000, description="where deliveries are POSTed (http or https)",
                      examples=["https://ci.example.com/propwatch"])
    secret: Text = Field(min_length=16, max_length=256,
                         description="signs each delivery: X-Propwatch-Signature is sha256=<hex HMAC-SHA256 "
                                     "of the body with this secret>; never shown again")
    airframe_id: DbId | None = Field(default=None, description="only this airframe's events; null: the "
                                                               "whole fleet's")


class WebhookOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    url: str
    airframe_id: int | None = Field(description="the airframe whose events it gets; null: every airframe")
    created_by: str | None
    created_at: datetime


class DeliveryOut(BaseModel):
    """One event sent to a webhook, and how its sending went."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    event: Literal["verdict", "job_failed"] = Field(description="verdict: a flight judged suspect or fault; "
                                                                "job_failed: an analysis failed for good")
    log_id: int | None = Field(description="the flight it is about; null once the log was deleted")
    status: Literal["queued", "sending", "delivered", "failed"] = Field(
        description="queued: waiting for its (next) try; failed: every try was refused")
    attempts: int = Field(description="tries so far")
    max_attempts: int
    run_after: datetime = Field(description="when it is tried next, while queued")
    last_status: int | None = Field(description="the receiver's last HTTP status; null: no answer")
    last_error: str | None = Field(description="why the last try was not taken")
    created_at: datetime
    delivered_at: datetime | None
    body: str = Field(description="the JSON sent, exactly as signed")


class DeliveryPage(BaseModel):
    deliveries: list[DeliveryOut] = Field(description="newest first")
    next: int | None = Field(description="pass as `before` for older ones; null on the last page")
