"""The worker's side of a baseline whose flights' kept features could not make it: read their logs,
one at a time, build it, and make it the airframe's active baseline (app.services.baselines)."""

from __future__ import annotations

import errno
from collections.abc import Callable

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.analysis.pipeline import read_baseline
from app.config import Settings
from app.db.engine import begin_write
from app.db.models import Airframe, Baseline, BaselineLog, FlightLog, Job
from app.errors import AnalysisError, InputError, NotFoundError
from app.logs import FlightLog as ParsedLog
from app.services import baselines, jobs
from app.services.analyses import PermanentJobError, read_stored


def _reader(settings: Settings, log_id: int, sha256: str) -> Callable[[], ParsedLog]:
    def read() -> ParsedLog:
        try:
            return read_stored(settings, sha256)
        except PermanentJobError as err:
            raise PermanentJobError(f"log {log_id} cannot be a baseline: {err}") from None
        except FileNotFoundError as err:  # worth a retry: the store may be back
            raise FileNotFoundError(errno.ENOENT, f"log {log_id} cannot be a baseline: {err.strerror} "
                                    "(`propwatch check` lists such logs; upload the file again to restore "
                                    "it)") from None
    return read


def run_job(*, factory: sessionmaker[Session], settings: Settings, job_id: int, worker: str) -> bool:
    """Build the baseline of a claimed job; False when the job was taken over meanwhile (nothing stored).

    PermanentJobError when a log cannot be read or the flights hold too little hover; other errors are
    worth a retry. A job that fails for good leaves its baseline to ``baselines.fail_unfinished``.
    """
    with factory() as session:
        job = session.get(Job, job_id)
        if job is None or job.baseline_id is None:
            return False
        baseline_id = job.baseline_id
        stored = session.get(Baseline, baseline_id)
        building = stored is not None and stored.state == baselines.BUILDING
        sources = [(log_id, sha256) for log_id, sha256 in session.execute(
            select(FlightLog.id, FlightLog.sha256).join(BaselineLog, BaselineLog.log_id == FlightLog.id)
            .where(BaselineLog.baseline_id == baseline_id).order_by(FlightLog.id))]
    engine, ids = None, [log_id for log_id, _ in sources]
    if building:
        try:
            engine = baselines.from_kept(settings, ids) or read_baseline(
                [_reader(settings, log_id, sha256) for log_id, sha256 in sources])
        except AnalysisError as err:
            raise PermanentJobError(str(err)) from None
    with factory() as session:
        begin_write(session)
        if not jobs.finish(session=session, job_id=job_id, worker=worker):
            session.rollback()
            return False
        stored = session.get(Baseline, baseline_id, populate_existing=True)
        if stored is not None:  # its airframe's row first, then its own, in the order every writer takes
            session.get(Airframe, stored.airframe_id, with_for_update=True)  # None: merged away meanwhile
            session.refresh(stored, with_for_update=True)  # a merge or a newer baseline meanwhile is seen
        if engine is not None and stored is not None and stored.state == baselines.BUILDING:
            try:  # the flights as they are now: merged, or a propeller changed, while it was built
                baselines.flights(session, stored.airframe_id, ids)
            except (InputError, NotFoundError) as err:
                baselines.fail(session=session, baseline_id=baseline_id, error=str(err))
            else:
                baselines.activate(session=session, settings=settings, stored=stored, engine=engine)
        session.commit()
    return True
