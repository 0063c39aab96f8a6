"""Maintainers' pages: uploading logs without JavaScript, setting a baseline, recording maintenance,
renaming and merging airframes. Each form POST redirects back to a page that shows what happened. A
form that reads and then writes starts with ``begin_write``, as the API's routes do (see ``app.web.api``)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from datetime import UTC, date, datetime, time
from typing import Annotated, BinaryIO

from fastapi import APIRouter, File, Form, Request, UploadFile
from fastapi.responses import Response

from app.db.engine import begin_write
from app.db.models import utcnow
from app.errors import ConflictError, DiskFullError, InputError, LogFormatError, UploadTooLargeError
from app.services import airframes, baselines, history, ingest, maintenance, removal
from app.storage import CHUNK_BYTES, safe_filename
from app.web.deps import Id, MaintainerDep, SessionDep, SettingsDep, ViewerDep
from app.web.limits import MAX_FILES_PER_UPLOAD
from app.web.render import ACTIVE, REFRESH_S, attempt, flash, page, see_other
from app.web.schemas import MAX_BASELINE_FLIGHTS, MAX_ID, DbId, Text

router = APIRouter()
UPLOAD_ERRORS = (LogFormatError, InputError, UploadTooLargeError, DiskFullError)
MAX_LISTED = 100
_ID = re.compile(r"[0-9]{1,12}")


def _chunks(file: BinaryIO) -> Iterator[bytes]:
    while chunk := file.read(CHUNK_BYTES):
        yield chunk


@router.get("/upload")
def upload_form(request: Request, settings: SettingsDep, principal: MaintainerDep) -> Response:
    return page(request, "upload.html", principal, max_bytes=settings.max_upload_bytes,
                max_files=MAX_FILES_PER_UPLOAD)


@router.post("/upload")
def upload(request: Request, session: SessionDep, settings: SettingsDep, principal: MaintainerDep,
           files: Annotated[list[UploadFile] | None, File()] = None,
           airframe: Annotated[str, Form()] = "") -> Response:
    """The form without JavaScript: every file ingested, each refusal flashed with its file's name."""
    chosen = [f for f in files or [] if f.filename]
    if not chosen:
        flash(request, "choose one or more log files", "error")
        return see_other("/upload")
    if len(chosen) > MAX_FILES_PER_UPLOAD:  # before any is stored: all of them or none
        flash(request, f"at most {MAX_FILES_PER_UPLOAD} files at once; {len(chosen)} were chosen and "
                       "none was uploaded", "error")
        return see_other("/upload")
    if airframe.strip():
        try:
            airframes.clean_name(airframe)  # once, not once per file
        except InputError as err:
            flash(request, str(err), "error")
            return see_other("/upload")
    kept: list[int] = []
    for part in chosen:
        name = safe_filename(part.filename)
        try:
            done = ingest.ingest_upload(session=session, settings=settings, chunks=_chunks(part.file),
                                        filename=part.filename, airframe_name=airframe or None,
                                        uploader=principal.name)
        except UPLOAD_ERRORS as err:
            flash(request, f"{name}: {err}", "error")
            continue
        kept.append(done.log.id)
        if not done.created:
            flash(request, f"{name}: the same file was uploaded before, as log {done.log.id}")
    if not kept:
        return see_other("/upload")
    if len(kept) == 1:
        return see_other(f"/flights/{kept[0]}")
    return see_other("/uploads?ids=" + ",".join(map(str, kept)))


@router.get("/uploads")
def uploads(request: Request, session: SessionDep, principal: ViewerDep, ids: str = "") -> Response:
    """The flights of one upload of several files, with their status until each is analysed."""
    log_ids = [int(i) for i in ids.split(",") if _ID.fullmatch(i) and int(i) <= MAX_ID][:MAX_LISTED]
    entries = history.flights(session=session, log_ids=log_ids)
    refresh_s = REFRESH_S if any(e.status in ACTIVE for e in entries) else None
    return page(request, "uploads.html", principal, entries=entries, refresh_s=refresh_s)


@router.post("/airframes/{airframe_id}/baseline")
def set_baseline(request: Request, session: SessionDep, settings: SettingsDep, principal: MaintainerDep,
                 airframe_id: Id,
                 log_ids: Annotated[list[DbId] | None, Form(max_length=MAX_BASELINE_FLIGHTS)] = None,
                 note: Annotated[Text, Form()] = "") -> Response:
    chosen = log_ids or []

    def action() -> str:
        stored = baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                        log_ids=chosen, note=note, actor=principal.name)
        if stored.state == baselines.BUILDING:
            return (f"baseline {stored.id} is being built from the logs of {len(stored.sources)} flight(s); "
                    "once built, every flight of this airframe is scored against it")
        return (f"baseline {stored.id} set from {len(stored.sources)} flight(s); every flight of this "
                "airframe is queued to be scored against it")

    return attempt(request, session, f"/airframes/{airframe_id}", action)


@router.post("/airframes/{airframe_id}/events")
def record_maintenance(request: Request, session: SessionDep, principal: MaintainerDep, airframe_id: Id,
                       kind: Annotated[str, Form()], note: Annotated[Text, Form()] = "",
                       rotor: Annotated[str, Form()] = "", done_on: Annotated[str, Form()] = "") -> Response:
    """A maintenance event from the airframe page; ``done_on`` is a day (YYYY-MM-DD, noon UTC), else now."""
    def action() -> str:
        try:
            motor = int(rotor) if rotor.strip() else None
            day = date.fromisoformat(done_on) if done_on.strip() else None
        except ValueError:
            raise InputError("the motor must be a number and the day a date (YYYY-MM-DD)") from None
        when = datetime.combine(day, time(12), UTC) if day is not None and day != utcnow().date() else None
        event = maintenance.record(session=session, airframe_id=airframe_id, kind=kind, rotor=motor,
                                   note=note, done_at=when, actor=principal.name)
        retired = (f"; baseline {event.retired_baseline_id} no longer applies: mark the next healthy flights "
                   "as the new baseline") if event.retired_baseline_id else ""
        return f"recorded: {maintenance.describe(event)}{retired}"

    begin_write(session)
    return attempt(request, session, f"/airframes/{airframe_id}#maintenance", action)


@router.post("/flights/{log_id}/airframe")
def assign(request: Request, session: SessionDep, settings: SettingsDep, principal: MaintainerDep,
           log_id: Id, name: Annotated[Text, Form()]) -> Response:
    """A log whose board is unknown put on an airframe by name (a new one when the name is new)."""
    def action() -> str:
        airframe = airframes.assign_log(session=session, log_id=log_id, name=name, actor=principal.name,
                                        max_attempts=settings.job_max_attempts)
        return f"the log is now on airframe {airframe.name}; it is queued to be scored there"

    begin_write(session)
    return attempt(request, session, f"/flights/{log_id}", action)


@router.post("/airframes/{airframe_id}/rename")
def rename(request: Request, session: SessionDep, principal: MaintainerDep, airframe_id: Id,
           name: Annotated[Text, Form()]) -> Response:
    def action() -> str:
        renamed = airframes.rename(session=session, airframe_id=airframe_id, name=name, actor=principal.name)
        return f"renamed to {renamed.name}"

    begin_write(session)
    return attempt(request, session, f"/airframes/{airframe_id}", action)


@router.post("/airframes/{airframe_id}/merge")
def merge(request: Request, session: SessionDep, settings: SettingsDep, principal: MaintainerDep,
          airframe_id: Id, other: Annotated[DbId, Form()]) -> Response:
    """``other`` is merged into this airframe, which keeps its name and active baseline."""
    def action() -> str:
        dropped = airframes.get(session=session, airframe_id=other).name
        airframes.merge(session=session, keep_id=airframe_id, drop_id=other, actor=principal.name,
                        max_attempts=settings.job_max_attempts)
        return f"{dropped} merged into this airframe"

    begin_write(session)
    return attempt(request, session, f"/airframes/{airframe_id}", action)


@router.post("/flights/{log_id}/delete")
def delete(request: Request, session: SessionDep, settings: SettingsDep, principal: MaintainerDep,
           log_id: Id) -> Response:
    """Delete a log; back to its airframe (or the fleet), or to the log with the reason it stays."""
    log = history.flight(session=session, log_id=log_id).log
    back = f"/airframes/{log.airframe_id}" if log.airframe_id is not None else "/"
    begin_write(session)
    try:
        name = removal.delete_log(session=session, settings=settings, log_id=log_id, actor=principal.name)
    except ConflictError as err:
        session.rollback()
        flash(request, str(err), "error")
        return see_other(f"/flights/{log_id}")
    flash(request, f"{name} deleted")
    return see_other(back)
