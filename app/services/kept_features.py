"""Each log's scoring features, kept in the store when it is first analysed (a cache: the log can always
give them again), for re-scoring and for baselines without reading the logs."""

from __future__ import annotations

import logging

from app.analysis.features import FlightFeatures, from_bytes, to_bytes
from app.config import Settings
from app.errors import AnalysisError
from app.store import features_key, open_store

log = logging.getLogger(__name__)


def load(settings: Settings, log_id: int) -> FlightFeatures | None:
    """The kept features of a log; None when there are none this engine reads."""
    try:
        return from_bytes(open_store(settings).get_bytes(features_key(log_id)))
    except FileNotFoundError:
        return None
    except AnalysisError as err:
        log.info("log %d: %s; its log is read again", log_id, err)
        return None


def keep(settings: Settings, log_id: int, features: FlightFeatures) -> None:
    open_store(settings).put_bytes(features_key(log_id), to_bytes(features))
