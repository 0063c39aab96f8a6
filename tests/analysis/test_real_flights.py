"""Every real flight that spent 30 s or more airborne in an altitude-holding mode gets a verdict, or an
``unknown`` whose reason names what is missing in a crew's words (not the engine's)."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest

from app.analysis.hover import HOLDING_MODES
from app.analysis.pipeline import Baseline, analyze_flight, build_baseline
from app.logs import FlightLog, read_log
from tests.conftest import realdata_path

CREW_WORDS = ("the accelerometer is logged at", "no steady flight found", "only ", "the log is only")
ENGINE_WORDS = ("segment", "group", "window")


@cache
def _baseline() -> Baseline:
    return build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))])


def _airborne_holding_s(log: FlightLog) -> float:
    """Seconds in a holding mode while armed and, where the log has altitude, above 1 m."""
    grid = np.arange(0.0, log.duration_s, 0.1)
    ok = np.zeros(grid.size, bool)
    for m in log.modes:
        if m.name in HOLDING_MODES:
            ok |= (grid >= m.start_s) & (grid < m.end_s)
    if log.armed is not None:
        ok &= np.any([(grid >= a.start_s) & (grid <= a.end_s) for a in log.armed], axis=0)
    if log.altitude_m is not None:
        alt = np.interp(grid, log.altitude_m.t_s, log.altitude_m.values)
        ok &= alt > 1.0
    return float(ok.sum()) * 0.1


@pytest.mark.realdata
def test_a_flight_in_a_holding_mode_gets_a_verdict_or_a_reason_a_crew_reads(realdata: Path) -> None:
    judged = []
    logs = sorted(p for p in realdata.rglob("*") if p.suffix.lower() in {".bin", ".log", ".tlog", ".ulg"})
    for path in logs:
        log = read_log(path)
        if _airborne_holding_s(log) < 30.0:
            continue
        result = analyze_flight(log, _baseline())
        judged.append(path.name)
        if result.verdict == "unknown":
            assert result.reason.startswith(CREW_WORDS), (path.name, result.reason)
            assert not any(word in result.reason for word in ENGINE_WORDS), (path.name, result.reason)
        else:
            assert result.evidence is not None and result.evidence.used_s >= 16.0, path.name
    # Measured: the eight propcut flights, both octo flights, log171, the ALT_HOLD test and vtol.tlog.
    assert len(judged) >= 13, judged
