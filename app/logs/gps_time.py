"""GPS week and time-of-week to UTC."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

GPS_EPOCH = datetime(1980, 1, 6, tzinfo=UTC)
_MAX_WEEK = 10_000  # the year 2171: a later week is a corrupt one, and far later ones leave the calendar
# (first UTC day it applies, GPS - UTC seconds); leap seconds since GPS week numbering began in 1980
_LEAPS = [
    (datetime(2017, 1, 1, tzinfo=UTC), 18), (datetime(2015, 7, 1, tzinfo=UTC), 17),
    (datetime(2012, 7, 1, tzinfo=UTC), 16), (datetime(2009, 1, 1, tzinfo=UTC), 15),
    (datetime(2006, 1, 1, tzinfo=UTC), 14), (datetime(1999, 1, 1, tzinfo=UTC), 13),
]


def gps_to_utc(week: int, time_of_week_ms: int) -> datetime | None:
    """UTC time of a GPS week/time-of-week; None when the receiver had no fix on time (week 0) or the
    week is corrupt."""
    if not 0 < week < _MAX_WEEK or not 0 <= time_of_week_ms < 7 * 86400 * 1000:
        return None
    gps = GPS_EPOCH + timedelta(weeks=week, milliseconds=time_of_week_ms)
    leap = next((s for start, s in _LEAPS if gps >= start), 13)
    return gps - timedelta(seconds=leap)
