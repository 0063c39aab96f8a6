"""Flight logs -> FlightLog. ``read_log`` picks the reader by the file's first bytes, never its name.

No web or database imports here: this package turns bytes into typed series and nothing else.
"""

from __future__ import annotations

from pathlib import Path

from app.errors import LogFormatError
from app.logs.model import AccelStream, FlightLog, Identity, ModeInterval, Series
from app.logs.sniff import sniff

__all__ = ["AccelStream", "FlightLog", "Identity", "LogFormatError", "ModeInterval", "Series", "read_log"]


def read_log(path: str | Path) -> FlightLog:
    """Read any supported flight log. Raises LogFormatError with a one-line reason otherwise."""
    # Readers are imported on first use: the MAVLink dialect takes longer to import than a DataFlash log
    # takes to read, and every reader's modules add to a small log's start-up.
    path = str(path)
    kind = sniff(path)
    if kind == "dataflash-bin":
        from app.logs.ardupilot import flight_log
        from app.logs.dataflash import read_dataflash

        return flight_log(read_dataflash(path), path, kind)
    if kind == "dataflash-text":
        from app.logs.ardupilot import flight_log
        from app.logs.dataflash_text import read_dataflash_text

        return flight_log(read_dataflash_text(path), path, kind)
    if kind == "imu-csv":
        from app.logs.imu_csv import read_imu_csv

        return read_imu_csv(path)
    if kind == "tlog":
        from app.logs.tlog import read_tlog

        return read_tlog(path)
    from app.logs.ulog import read_ulog

    return read_ulog(path)
