"""Each log's scoring features, kept under the data dir when it is first analysed (a cache: the log can
always give them again), for re-scoring and for baselines without reading the logs."""

from __future__ import annotations

import logging

from app.analysis.features import FlightFeatures, from_bytes, to_bytes
from app.config import Settings
from app.errors import AnalysisError
from app.storage import features_path, write_atomically

log = logging.getLogger(__name__)


def load(settings: Settings, log_id: int) -> FlightFeatures | None:
    """The kept features of a log; None when there are none this engine reads."""
    try:
        return from_bytes(features_path(settings, log_id).read_bytes())
    except FileNotFoundError:
        return None
    except AnalysisError as err:
        log.info("log %d: %s; its log is read again", log_id, err)
        return None


def keep(settings: Settings, log_id: int, features: FlightFeatures) -> None:
    write_atomically(features_path(settings, log_id), to_bytes(features))
