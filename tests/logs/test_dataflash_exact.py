"""Our DataFlash binary reader against pymavlink, message for message, on every real .bin we have."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import DFReader

from app.logs import read_log
from app.logs.dataflash import read_dataflash
from tests.conftest import PARSER_BINARIES, PROPCUT_BINARIES, realdata_path

BINARIES = PARSER_BINARIES + PROPCUT_BINARIES
# every message the analysis reads, under each firmware generation's name
USED = [
    "IMU", "IMU2", "IMU3", "ACC", "ACC1", "ACC2", "ACC3", "ISBH", "ISBD", "MODE", "CTUN", "XKF1", "NKF1",
    "EKF1", "GPS", "ATT", "RCOU", "VIBE", "PARM", "MSG", "VER", "EV", "ARM", "FMT",
]


def _pymavlink(path: Path) -> dict[str, list[Any]]:
    reader = DFReader.DFReader_binary(str(path), zero_time_base=False)
    found: dict[str, list[Any]] = defaultdict(list)
    while (m := reader.recv_match(type=USED)) is not None:
        found[m.get_type()].append(m)
    reader.close()
    return found


@pytest.fixture(scope="module", params=BINARIES)
def pair(request: pytest.FixtureRequest) -> tuple[Path, dict[str, list[Any]]]:
    path = realdata_path(request.param)
    return path, _pymavlink(path)


def test_same_messages_and_values(pair: tuple[Path, dict[str, list[Any]]]) -> None:
    path, theirs = pair
    ours = read_dataflash(path)
    for name in USED:
        expected = theirs.get(name, [])
        table = ours.get(name)
        assert (len(table) if table else 0) == len(expected), name
        if not expected:
            continue
        assert table is not None
        for column, values in table.columns.items():
            reference = [getattr(m, column) for m in expected]
            if values.dtype == object:
                assert values.tolist() == reference, f"{name}.{column}"
            elif values.ndim == 2:
                assert np.array_equal(values, np.array([list(r) for r in reference])), f"{name}.{column}"
            else:
                assert np.array_equal(values, np.array(reference, dtype=values.dtype), equal_nan=True), (
                    f"{name}.{column}"
                )


def _reference_accel(theirs: dict[str, list[Any]]) -> dict[tuple[str, int], np.ndarray]:
    """(source, instance) -> accel samples as pymavlink gives them, before any plausibility check."""
    out: dict[tuple[str, int], list[list[float]]] = defaultdict(list)
    for name in ("IMU", "IMU2", "IMU3", "ACC", "ACC1", "ACC2", "ACC3"):
        for m in theirs.get(name, []):
            inst = getattr(m, "I", None)
            if inst is None:
                inst = int(name[3:] or 1) - 1
            out[(name[:3], int(inst))].append([m.AccX, m.AccY, m.AccZ])
    rows = theirs.get("ISBD", [])
    for h in (h for h in theirs.get("ISBH", []) if h.type == 0):
        batch = sorted((r for r in rows if r.N == h.N and r.TimeUS >= h.TimeUS), key=lambda r: r.TimeUS)
        batch = batch[: -(-h.smp_cnt // 32)]
        if [r.seqno for r in batch] != list(range(len(batch))) or len(batch) * 32 < h.smp_cnt:
            continue
        xyz = [np.concatenate([np.asarray(getattr(r, c)) for r in batch])[: h.smp_cnt] for c in "xyz"]
        out[("ISBD", int(h.instance))].extend((np.stack(xyz, axis=1) / h.mul).tolist())
    return {k: np.asarray(v) for k, v in out.items()}


def test_accel_streams_equal_pymavlink(pair: tuple[Path, dict[str, list[Any]]]) -> None:
    path, theirs = pair
    log = read_log(path)
    reference = _reference_accel(theirs)
    ours = {(a.source, a.instance): a.accel_mps2 for a in log.accel}
    assert ours.keys() == reference.keys()
    for key, values in reference.items():
        assert ours[key].shape == values.shape, key
        # IMU and ACC are logged as float32, so the float32 streams equal pymavlink's values exactly;
        # batch samples (int16 / mul) are equal to float32 precision
        assert np.array_equal(ours[key], values.astype(np.float32)), key
        if key[0] != "ISBD":
            assert np.array_equal(ours[key].astype(np.float64), values), key


def test_rates_and_identity_of_propcut() -> None:
    log = read_log(realdata_path("propcut/good_prop_hover_1.BIN"))
    assert sorted(a.instance for a in log.accel if a.source == "IMU") == [0, 1, 2]
    assert all(24 < a.rate_hz < 26 for a in log.accel)
    assert log.identity.board_type == "CUAVv5Nano"
    assert log.identity.board_id == "001A002F3039511333333539"
    assert log.identity.firmware is not None and log.identity.firmware.startswith("ArduCopter V4.1.3")
    assert log.params["INS_ACCEL_FILTER"] == 20.0
    assert [m.name for m in log.modes] == ["POSHOLD"]


def test_batch_sampler_rebuilt_at_its_own_rate() -> None:
    log = read_log(realdata_path("parser/2023-07-06_10-12-18.bin"))
    batch = [a for a in log.accel if a.source == "ISBD"]
    assert batch and all(1970 < a.rate_hz < 1980 for a in batch)
    assert log.best_accel() in batch
    z = batch[0].accel_mps2[:, 2]
    assert -10.5 < float(np.median(z)) < -9.0


def test_old_firmware_names_and_boot_time() -> None:
    log = read_log(realdata_path("parser/log171.bin"))
    assert sorted(a.instance for a in log.accel) == [0, 1, 2]
    assert log.throttle is not None and 0.0 <= float(log.throttle.values.max()) <= 1.0
    assert log.ground_speed_mps is not None and not log.warnings
    assert [m.name for m in log.modes] == ["LOITER", "ACRO"]


def test_mode_without_timestamp_takes_time_of_previous_message() -> None:
    log = read_log(realdata_path("parser/pxf_copter_19-10-2014_ALT_HOLD_test1.BIN"))
    names = [m.name for m in log.modes]
    assert names == ["STABILIZE", "ALT_HOLD", "STABILIZE"]
    alt_hold = log.modes[1]
    assert 0 < alt_hold.start_s < alt_hold.end_s <= log.duration_s
