"""The JSON API under /api/v1 (contract in DESIGN.md). Routes parse input, call one service, shape output.

Routes are plain ``def``: FastAPI runs them in its thread pool, so file and database work never blocks
the event loop. Errors are raised as ``PropwatchError``s and answered by ``app.web.errors``. A route
that reads and then writes starts with ``begin_write``: on SQLite a read transaction cannot become a
writing one once another connection (a worker) has committed.
"""

from __future__ import annotations

import gzip
from datetime import datetime
from functools import partial
from typing import Annotated, Any
from urllib.parse import quote

from fastapi import APIRouter, Depends, File, Form, Query, Request, Response, UploadFile
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse
from sqlalchemy.orm import Session
from starlette.requests import ClientDisconnect

from app.db.engine import begin_write
from app.db.models import Baseline, FlightLog, MaintenanceEvent
from app.errors import InputError, NotFoundError
from app.services import (
    airframes,
    baselines,
    flight_plots,
    history,
    ingest,
    log_search,
    maintenance,
    removal,
    reports,
)
from app.services.history import PAGE_FLIGHTS, AirframeHistory, AirframeSummary, FlightEntry
from app.services.log_search import LogFilter
from app.storage import CHUNK_BYTES, stage_stream
from app.store import blob_key, open_store
from app.web.deps import Id, MaintainerDep, SessionDep, SettingsDep, ViewerDep, one_file
from app.web.schemas import (
    API_ERRORS,
    MAX_ID,
    AirframeHistoryOut,
    AirframeOut,
    AssignIn,
    Axis,
    AxisPoint,
    BaselineEvent,
    BaselineIn,
    BaselineOut,
    FlightAnalysis,
    FlightRow,
    JobState,
    LogDetail,
    LogPage,
    LogRef,
    LogRow,
    MaintenanceIn,
    MaintenanceOut,
    MaintenancePage,
    MergeIn,
    RenameIn,
    Uploaded,
    Verdict,
    problem,
)

router = APIRouter(prefix="/api/v1", tags=["api"], responses=API_ERRORS)
NOT_FOUND: dict[int | str, dict[str, Any]] = {404: problem("no such log or airframe")}


# -- shaping -------------------------------------------------------------------------------------------

def flight_url(request: Request, log_id: int) -> str:
    """The absolute URL of a flight's HTML page."""
    return f"{str(request.base_url).rstrip('/')}/flights/{log_id}"


def log_api_url(request: Request, log_id: int) -> str:
    return f"{str(request.base_url).rstrip('/')}/api/v1/logs/{log_id}"


def _log_ref(request: Request, entry: FlightEntry) -> LogRef:
    return LogRef(id=entry.log.id, status=entry.status,  # type: ignore[arg-type]
                  airframe_id=entry.log.airframe_id, url=flight_url(request, entry.log.id),
                  api_url=log_api_url(request, entry.log.id))


def _airframe(summary: AirframeSummary) -> AirframeOut:
    a = summary.airframe
    return AirframeOut(id=a.id, name=a.name, board_id=a.board_id, frame=a.frame, firmware=a.firmware,
                       flights=summary.flights, verdict=summary.verdict,  # type: ignore[arg-type]
                       last_flight_at=summary.last.when if summary.last else None,
                       has_baseline=summary.has_baseline)


def _baseline_event(baseline: Baseline) -> BaselineEvent:
    return BaselineEvent(id=baseline.id, created_at=baseline.created_at, created_by=baseline.created_by,
                         note=baseline.note, active=baseline.active,
                         log_ids=sorted(s.log_id for s in baseline.sources),
                         state=baseline.state, error=baseline.error)  # type: ignore[arg-type]


def _baseline_out(baseline: Baseline) -> BaselineOut:
    return BaselineOut.model_validate({**_baseline_event(baseline).model_dump(),
                                       "airframe_id": baseline.airframe_id, "axes": baseline.stats,
                                       "strength": baseline.details.get("strength")})


def _history(hist: AirframeHistory, summary: AirframeSummary) -> AirframeHistoryOut:
    flights = [FlightRow(id=f.log.id, time=f.when, file=f.log.original_name,
                         verdict=f.verdict, status=f.status,  # type: ignore[arg-type]
                         axes={a.axis: AxisPoint(similarity=a.similarity,  # type: ignore[misc]
                                                 threshold=a.threshold)
                               for a in (f.analysis.axes if f.analysis else [])})
               for f in hist.flights]
    return AirframeHistoryOut(airframe=_airframe(summary), flights=flights,
                              baselines=[_baseline_event(b) for b in hist.baselines], next=hist.next)


# -- logs ----------------------------------------------------------------------------------------------

FORM_TYPES = ("multipart/form-data", "application/x-www-form-urlencoded")


def upload_log(request: Request, response: Response, session: SessionDep, settings: SettingsDep,
               principal: MaintainerDep,
               file: Annotated[UploadFile, File(description="a DataFlash .bin/.log, .tlog, .ulg or "
                                                            ".csv (IMU CSV)")],
               airframe: Annotated[str | None, Form(description="the airframe's name, for logs that "
                                                                "name no board")] = None) -> Uploaded:
    """Keep a log and queue its analysis: 202 for new bytes, 200 with the stored log for known ones
    (``duplicate_of`` names it; a different airframe name given now is not applied, and ``notice`` says
    so: move the log with ``PUT /api/v1/logs/{id}/airframe``)."""
    ingested = ingest.ingest_upload(session=session, settings=settings,
                                    chunks=iter(partial(file.file.read, CHUNK_BYTES), b""),
                                    filename=file.filename, airframe_name=airframe, uploader=principal.name)
    return _uploaded(request, response, session, ingested, airframe)


async def upload_log_raw(request: Request, response: Response, session: SessionDep, settings: SettingsDep,
                         principal: MaintainerDep,
                         filename: Annotated[str, Query(min_length=1, max_length=1024,
                                                        description="the file's name")],
                         airframe: Annotated[str | None, Query(max_length=128, description="the airframe's "
                                                               "name, for logs that name no board")] = None,
                         ) -> Uploaded:
    """``POST /api/v1/logs`` with the file as the whole request body and its name in the query: the body
    is hashed into place as it arrives, with no form to take apart and copy."""
    if request.headers.get("content-type", "").startswith(FORM_TYPES):
        raise InputError("this route takes the file itself as the body; send a form to POST /api/v1/logs")
    name = ingest.given_airframe(airframe)  # refused before the body is read
    await run_in_threadpool(session.rollback)  # no transaction is held while the body arrives
    try:
        staged = await stage_stream(request.stream(), settings)
    except ClientDisconnect:
        raise InputError("the upload stopped before its end; nothing was stored") from None

    def keep() -> Uploaded:
        ingested = ingest.ingest_staged(session=session, settings=settings, staged=staged, filename=filename,
                                        airframe_name=name, uploader=principal.name)
        return _uploaded(request, response, session, ingested, airframe)

    return await run_in_threadpool(keep)


def _uploaded(request: Request, response: Response, session: Session, ingested: ingest.Ingested,
              airframe: str | None) -> Uploaded:
    log = ingested.log
    response.headers["Location"] = log_api_url(request, log.id)
    on = log.airframe.name if log.airframe is not None else None
    answer = Uploaded(**_log_ref(request, history.entries(session, [log])[0]).model_dump(), airframe=on)
    if ingested.created:
        return answer
    response.status_code = 200
    answer.duplicate_of = log.id
    given = airframes.clean_name(airframe) if airframe and airframe.strip() else None
    if given is not None and given != on:
        where = f"on airframe {on!r}" if on else "on no airframe"
        answer.notice = (f"these bytes were uploaded before as log {log.id}, {where}; the airframe name "
                         f"{given!r} given now was not applied (move the log with PUT "
                         f"/api/v1/logs/{log.id}/airframe)")
    return answer


_UPLOAD_ANSWERS: dict[int | str, dict[str, Any]] = {
    200: {"model": Uploaded, "description": "the same bytes were uploaded before"},
    400: problem("not a flight log, empty, a bad airframe name, or more than one file; nothing is stored"),
    413: problem("larger than the upload limit")}
router.add_api_route("/logs", upload_log, methods=["POST"], status_code=202, dependencies=[Depends(one_file)],
                     summary="Upload a flight log", responses=_UPLOAD_ANSWERS)
router.add_api_route("/logs/raw", upload_log_raw, methods=["POST"], status_code=202,
                     summary="Upload a flight log as the request body", responses=_UPLOAD_ANSWERS)


_Zoned = "ISO 8601 with a zone, e.g. 2026-12-20T09:30:00Z"
AirframeQ = Annotated[int | None, Query(ge=1, le=MAX_ID, description="only this airframe's logs")]
UnassignedQ = Annotated[bool, Query(description="only logs on no airframe")]
VerdictQ = Annotated[Verdict | None, Query(description="of the latest analysis")]
StatusQ = Annotated[JobState | None, Query(description="of the latest job")]
AfterTimeQ = Annotated[datetime | None, Query(description=f"flown at or after ({_Zoned})")]
BeforeTimeQ = Annotated[datetime | None, Query(description=f"flown before ({_Zoned})")]
UploaderQ = Annotated[str | None, Query(max_length=64, description="the uploading user or token, exactly")]
FileQ = Annotated[str | None, Query(max_length=255, description="a part of the file name, any case")]
CursorQ = Annotated[str | None, Query(max_length=200, description="the `next` of the page before; none: "
                                                                  "the newest logs")]
LimitQ = Annotated[int, Query(ge=1, le=500, description="logs per page")]


@router.get("/logs")
def list_logs(request: Request, session: SessionDep, _: ViewerDep, airframe_id: AirframeQ = None,
              unassigned: UnassignedQ = False, verdict: VerdictQ = None, status: StatusQ = None,
              flown_after: AfterTimeQ = None, flown_before: BeforeTimeQ = None, uploaded_by: UploaderQ = None,
              file: FileQ = None, after: CursorQ = None, limit: LimitQ = PAGE_FLIGHTS) -> LogPage:
    """Every log that matches all the filters given, newest upload first, in pages: follow `next` until
    it is null. The order never changes, so a page never repeats or skips a log uploaded meanwhile."""
    for name, when in (("flown_after", flown_after), ("flown_before", flown_before)):
        if when is not None and when.tzinfo is None:
            raise InputError(f"{name} needs a time zone (e.g. 2026-12-20T09:30:00Z)")
    if unassigned and airframe_id is not None:
        raise InputError("give airframe_id or unassigned, not both")
    where = LogFilter(airframe_id=airframe_id, unassigned=unassigned, verdict=verdict, status=status,
                      flown_after=flown_after, flown_before=flown_before, uploader=uploaded_by, file=file)
    page, cursor = log_search.logs_page(session=session, where=where, after=after, limit=limit)
    return LogPage(logs=[_log_row(request, e) for e in page], next=cursor)


def _log_row(request: Request, entry: FlightEntry) -> LogRow:
    log = entry.log
    return LogRow(**_log_ref(request, entry).model_dump(), file=log.original_name,
                  uploaded_at=log.uploaded_at, uploaded_by=log.uploader, flown_at=entry.when,
                  verdict=entry.verdict)  # type: ignore[arg-type]


@router.get("/logs/{log_id}", responses=NOT_FOUND)
def get_log(log_id: Id, request: Request, session: SessionDep, _: ViewerDep) -> LogDetail:
    """A log's state, and its latest analysis once that is done."""
    entry = history.flight(session=session, log_id=log_id)
    document = reports.flight_document(session=session, entry=entry)
    return LogDetail(**_log_ref(request, entry).model_dump(), file=entry.log.original_name,
                     error=entry.error,
                     analysis=FlightAnalysis.model_validate(document) if document else None)


@router.put("/logs/{log_id}/airframe", responses={
    **NOT_FOUND, 409: problem("the log's board decides its airframe, or a baseline was made from it")})
def move_log(log_id: Id, body: AssignIn, request: Request, session: SessionDep, settings: SettingsDep,
             principal: MaintainerDep) -> LogRef:
    """Put a log whose board is unknown on the named airframe (made when new) and score it there."""
    begin_write(session)
    airframes.assign_log(session=session, log_id=log_id, name=body.airframe, actor=principal.name,
                         max_attempts=settings.job_max_attempts)
    session.commit()
    return _log_ref(request, history.flight(session=session, log_id=log_id))


@router.delete("/logs/{log_id}", status_code=204, responses={
    **NOT_FOUND, 409: problem("a baseline was made from this log")})
def delete_log(log_id: Id, session: SessionDep, settings: SettingsDep, principal: MaintainerDep) -> None:
    """Delete a log with its analyses and pictures; a log a baseline was made from is refused (409)."""
    begin_write(session)
    removal.delete_log(session=session, settings=settings, log_id=log_id, actor=principal.name)


@router.get("/logs/{log_id}/snowflakes/{axis}.png", response_class=StreamingResponse,
            responses={200: {"content": {"image/png": {}}}, **NOT_FOUND})
def get_snowflake(log_id: Id, axis: Axis, session: SessionDep, settings: SettingsDep,
                  _: ViewerDep) -> StreamingResponse:
    """The snowflake of one axis from the log's latest analysis, beside the baseline's."""
    entry = history.flight(session=session, log_id=log_id)
    chunks, size = reports.snowflake(settings=settings, entry=entry, axis=axis)
    return StreamingResponse(chunks, media_type="image/png", headers={"Content-Length": str(size)})


@router.get("/logs/{log_id}/plots", responses={200: {"content": {"application/json": {}}}, **NOT_FOUND})
def get_plots(log_id: Id, request: Request, session: SessionDep, settings: SettingsDep,
              _: ViewerDep) -> Response:
    """What the flight page plots: accelerometer, vibration spectrum and spectrogram, VIBE, motor outputs,
    altitude, modes, parameters and the autopilot's messages (app.analysis.plot_data), gzipped when the
    client takes it."""
    if session.get(FlightLog, log_id) is None:
        raise NotFoundError(f"no log {log_id}")
    body = flight_plots.load_gzipped(settings, log_id)
    if body is None:
        raise NotFoundError(f"log {log_id} has no plots yet: they are made when a worker reads its log")
    headers = {"Vary": "Accept-Encoding", "Cache-Control": "private, max-age=60"}
    if "gzip" in request.headers.get("accept-encoding", ""):
        return Response(body, media_type="application/json", headers=headers | {"Content-Encoding": "gzip"})
    return Response(gzip.decompress(body), media_type="application/json", headers=headers)


@router.get("/logs/{log_id}/file", response_class=StreamingResponse,
            responses={200: {"content": {"application/octet-stream": {}}}, **NOT_FOUND})
def get_log_file(log_id: Id, session: SessionDep, settings: SettingsDep, _: ViewerDep) -> StreamingResponse:
    """The log as uploaded, under its sanitized file name."""
    log = history.flight(session=session, log_id=log_id).log
    store = open_store(settings)
    try:
        chunks, size = store.stream(blob_key(log.sha256))
    except FileNotFoundError:  # e.g. the data dir is not mounted here: a reason, not a bare 500
        raise NotFoundError(f"the file of log {log_id} is missing from {store.where}") from None
    quoted = quote(log.original_name)  # names are sanitized at upload; quoted only if not plain ASCII
    disposition = (f'attachment; filename="{quoted}"' if quoted == log.original_name
                   else f"attachment; filename*=utf-8''{quoted}")
    return StreamingResponse(chunks, media_type="application/octet-stream", headers={
        "Content-Length": str(size), "Content-Disposition": disposition, "X-Content-Type-Options": "nosniff"})


# -- airframes -----------------------------------------------------------------------------------------

@router.get("/airframes")
def list_airframes(session: SessionDep, _: ViewerDep) -> list[AirframeOut]:
    """Every airframe, worst latest verdict first."""
    return [_airframe(s) for s in history.fleet(session=session)]


@router.get("/airframes/{airframe_id}", responses=NOT_FOUND)
def get_airframe(airframe_id: Id, session: SessionDep, _: ViewerDep) -> AirframeOut:
    return _airframe(history.summary(session=session, airframe_id=airframe_id))


@router.get("/airframes/{airframe_id}/history", responses=NOT_FOUND)
def get_history(airframe_id: Id, session: SessionDep, _: ViewerDep,
                before: Annotated[str | None, Query(description="the `next` of the page before; none: the "
                                                                "newest flights", max_length=200)] = None,
                limit: Annotated[int, Query(ge=1, le=500, description="flights per page")] = PAGE_FLIGHTS,
                ) -> AirframeHistoryOut:
    """One page of the airframe's flights, newest first with their latest scores (follow `next` for
    older ones), and every baseline set."""
    page = history.history(session=session, airframe_id=airframe_id, before=before, limit=limit)
    return _history(page, history.summary(session=session, airframe_id=airframe_id))


@router.post("/airframes/{airframe_id}/baselines", status_code=201, responses={
    202: {"model": BaselineOut, "description": "`building`: a worker reads the flights' logs; follow "
          "`GET /api/v1/airframes/{id}/baselines/{baseline_id}` until it is `ready` (active) or `failed`"},
    **NOT_FOUND, 400: problem("a flight of another airframe, or a bad note"),
    422: problem("the flights hold too little hover for a baseline")})
def set_baseline(airframe_id: Id, body: BaselineIn, response: Response, session: SessionDep,
                 settings: SettingsDep, principal: MaintainerDep) -> BaselineOut:
    """Make healthy flights the airframe's active baseline; every flight of it is scored again. Built at
    once (201) from what was kept of each flight when it was analysed; otherwise (202) built by a worker."""
    stored = baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                    log_ids=body.log_ids, note=body.note, actor=principal.name)
    if stored.state == baselines.BUILDING:
        response.status_code = 202
    return _baseline_out(stored)


@router.get("/airframes/{airframe_id}/baselines/{baseline_id}", responses=NOT_FOUND)
def get_baseline(airframe_id: Id, baseline_id: Id, session: SessionDep, _: ViewerDep) -> BaselineOut:
    """One baseline of the airframe: its state and, once built, its numbers."""
    stored = session.get(Baseline, baseline_id)
    if stored is None or stored.airframe_id != airframe_id:
        raise NotFoundError(f"no baseline {baseline_id} of airframe {airframe_id}")
    return _baseline_out(stored)


def _event(event: MaintenanceEvent) -> MaintenanceOut:
    return MaintenanceOut(id=event.id, airframe_id=event.airframe_id, kind=event.kind, rotor=event.rotor,
                          note=event.note, done_at=event.done_at, created_by=event.created_by,
                          created_at=event.created_at, retired_baseline_id=event.retired_baseline_id,
                          text=maintenance.describe(event))


@router.post("/airframes/{airframe_id}/events", status_code=201, responses={
    **NOT_FOUND, 400: problem("a kind, motor number, note or date that cannot be kept")})
def record_maintenance(airframe_id: Id, body: MaintenanceIn, session: SessionDep,
                       principal: MaintainerDep) -> MaintenanceOut:
    """Record work done on the airframe; a propeller or motor change retires its active baseline."""
    begin_write(session)
    event = maintenance.record(session=session, airframe_id=airframe_id, kind=body.kind, rotor=body.rotor,
                               note=body.note, done_at=body.done_at, actor=principal.name)
    return _event(event)


@router.get("/airframes/{airframe_id}/events", responses=NOT_FOUND)
def list_maintenance(
        airframe_id: Id, session: SessionDep, _: ViewerDep,
        before: Annotated[int | None, Query(ge=1, description="an event id: the events before it")] = None,
        limit: Annotated[int, Query(ge=1, le=100)] = maintenance.PAGE_EVENTS) -> MaintenancePage:
    """The airframe's maintenance log, last recorded first, a page at a time."""
    airframes.get(session=session, airframe_id=airframe_id)
    found = maintenance.events(session=session, airframe_id=airframe_id, before=before, limit=limit + 1)
    page = found[:limit]
    return MaintenancePage(events=[_event(e) for e in page], next=page[-1].id if len(found) > limit else None)


@router.patch("/airframes/{airframe_id}", responses={
    **NOT_FOUND, 400: problem("not a valid name"), 409: problem("the name is taken")})
def rename_airframe(airframe_id: Id, body: RenameIn, session: SessionDep,
                    principal: MaintainerDep) -> AirframeOut:
    begin_write(session)
    airframes.rename(session=session, airframe_id=airframe_id, name=body.name, actor=principal.name)
    session.commit()
    return _airframe(history.summary(session=session, airframe_id=airframe_id))


@router.post("/airframes/{airframe_id}/merge", responses={
    **NOT_FOUND, 400: problem("merged into itself"), 409: problem("different flight controller boards")})
def merge_airframe(airframe_id: Id, body: MergeIn, session: SessionDep, settings: SettingsDep,
                   principal: MaintainerDep) -> AirframeOut:
    """``from_id`` is the same drone: its flights and baselines move here and it is deleted."""
    begin_write(session)
    airframes.merge(session=session, keep_id=airframe_id, drop_id=body.from_id, actor=principal.name,
                    max_attempts=settings.job_max_attempts)
    session.commit()
    return _airframe(history.summary(session=session, airframe_id=airframe_id))
