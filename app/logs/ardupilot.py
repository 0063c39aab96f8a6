"""DataFlash messages (binary or text) -> FlightLog: the series the analysis uses, in SI units."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime, timedelta
from typing import TypeVar

import numpy as np
import numpy.typing as npt

from app.logs.ardupilot_accel import accel_streams, raw_accel
from app.logs.gps_time import gps_to_utc
from app.logs.identity import identity_from_text
from app.logs.model import FlightLog, Interval, LogFormat, ModeInterval, Series
from app.logs.modes import ardupilot_mode_name, ardupilot_mode_number
from app.logs.plausibility import MAX_GAP_US, clean, increasing
from app.logs.tables import MessageSet, MessageTable
from app.logs.timeline import seconds_since, state_runs

I64 = npt.NDArray[np.int64]
F64 = npt.NDArray[np.float64]
T = TypeVar("T", int, float)
CLOCKS = ("IMU", "ATT", "CTUN", "BARO", "RCOU", "IMU2", "PM")  # frequent, timestamped messages
EV_ARMED, EV_DISARMED = 10, 11


class _Builder:
    """Turns tables into Series on one time base, collecting warnings on the way."""

    def __init__(self, ms: MessageSet, start_us: int, warnings: list[str]) -> None:
        self.ms, self.start_us, self.warnings = ms, start_us, warnings

    def times(self, table: MessageTable) -> I64 | None:
        if table.name == "GPS" and table.has("Week", "T"):  # 3.x: TimeMS is GPS time of week
            boot_ms = table.ints("T")
            return None if boot_ms is None else boot_ms * 1000
        t = table.time_us()
        return t if t is not None else self.ms.time_at_order(table.order, CLOCKS)

    def seconds(self, t_us: I64) -> F64:
        return seconds_since(t_us, self.start_us)

    def series(
        self, names: Sequence[str], columns: Sequence[str], unit: str, scale: float = 1.0,
        where: tuple[str, int] | None = None,
    ) -> Series | None:
        """First of ``names`` that has all ``columns``; ``where`` keeps rows with column == value."""
        for name in names:
            table = self.ms.get(name)
            if table is None or not table.has(*columns):
                continue
            if where is not None and where[0] in table.columns:
                keys = table.ints(where[0])
                if keys is None:
                    continue
                table = table.select(keys == where[1])
            if not len(table):
                continue
            t = self.times(table)
            if t is None:
                continue
            values = np.asarray(table.fetch_matrix(*columns), dtype=np.float64) * scale
            keep = clean(f"{name}.{','.join(columns)}", t, values, self.warnings)
            flat = values[keep] if len(columns) > 1 else values[keep, 0]
            return Series(f"{name}.{','.join(columns)}", self.seconds(t[keep]), flat, unit, tuple(columns))
        return None


def _messages(msg: MessageTable | None, b: _Builder) -> list[tuple[float | None, str]]:
    if msg is None or not msg.has("Message") or not len(msg):
        return []
    texts = [str(m).strip() for m in msg.columns["Message"]]
    t_us = b.times(msg)
    if t_us is None:
        return [(None, text) for text in texts]
    return [(round(float(s), 3) + 0.0, text) for s, text in zip(b.seconds(t_us).tolist(), texts, strict=True)]


def _start_us(ms: MessageSet, accel_t: list[I64]) -> int:
    """The log's time origin: the earliest plausible timestamp of the streams the analysis reads."""
    stamps = list(accel_t)
    for name in ("ATT", "CTUN", "MODE", "BARO", "GPS", "XKF1", "NKF1", "EKF1", "RCOU"):
        table = ms.get(name)
        t = table.time_us() if table is not None and name != "GPS" else None
        if t is not None:
            stamps.append(t)
    firsts = []
    for t in stamps:
        keep = increasing(t)
        if keep.any():
            firsts.append((int(t[keep][0]), int(keep.sum())))
    agreeing = _agreeing(firsts, MAX_GAP_US)
    return min(agreeing) if agreeing else 0


def _agreeing(times: list[tuple[T, int]], gap: float) -> list[T]:
    """Of (time, samples) of several streams, the times within ``gap`` of that of the stream with the
    most samples. All streams run on one clock: one far off is made of messages with corrupt times."""
    if not times:
        return []
    reference = max(times, key=lambda ts: ts[1])[0]
    return [t for t, _ in times if abs(t - reference) <= gap]


def _modes(ms: MessageSet, b: _Builder, vehicle: str, end_s: float) -> list[ModeInterval]:
    table = ms.get("MODE")
    if table is None:
        b.warnings.append("no MODE messages: flight modes unknown")
        return []
    t = b.times(table)
    column = "ModeNum" if "ModeNum" in table.columns else "Mode"
    if t is None or column not in table.columns:
        return []
    numbers = table.ints(column)
    if numbers is not None:
        names = [ardupilot_mode_name(n, vehicle) for n in numbers.tolist()]
    elif table.columns[column].dtype == object:  # text logs of Mission Planner name the mode ("Loiter")
        texts = [str(v).strip() for v in table.columns[column].tolist()]
        numbers = np.array([ardupilot_mode_number(text, vehicle) for text in texts], np.int64)
        names = [ardupilot_mode_name(n, vehicle) if n >= 0 else text.upper()
                 for n, text in zip(numbers.tolist(), texts, strict=True)]
    else:
        b.warnings.append(f"MODE.{column} holds no mode numbers: flight modes unknown")
        return []
    # ArduPilot logs MODE again on re-entry and at log start: runs of one number are one interval
    return [ModeInterval(s, e, n, names[i]) for s, e, n, i in state_runs(b.seconds(t), numbers, end_s)]


def _armed(ms: MessageSet, b: _Builder, end_s: float) -> list[Interval] | None:
    """Armed intervals from ARM and EV events. Logging usually starts at arming, so a log whose first
    event is a disarm was armed from its start."""
    times: list[I64] = []
    states: list[npt.NDArray[np.bool_]] = []
    arm, ev = ms.get("ARM"), ms.get("EV")
    arm_state = arm.ints("ArmState") if arm is not None else None
    if arm is not None and arm_state is not None and (t := b.times(arm)) is not None:
        times.append(t)
        states.append(arm_state != 0)
    if ev is not None and (ids := ev.ints("Id")) is not None:
        arming = np.isin(ids, (EV_ARMED, EV_DISARMED))
        ev, ids = ev.select(arming), ids[arming]
        if (t := b.times(ev)) is not None:
            times.append(t)
            states.append(ids == EV_ARMED)
    if not times or not sum(t.size for t in times):
        return None
    t_all = np.concatenate(times)
    order = np.argsort(t_all, kind="stable")
    at_s, armed = b.seconds(t_all[order]), np.concatenate(states)[order].astype(np.int64)
    if not armed[0]:
        at_s, armed = np.concatenate([[0.0], at_s]), np.concatenate([[1], armed])
    return [Interval(s, e) for s, e, on, _ in state_runs(at_s, armed, end_s) if on]


def _utc_start(ms: MessageSet, b: _Builder) -> datetime | None:
    gps = ms.get("GPS")
    if gps is None:
        return None
    if gps.has("GWk", "GMS", "TimeUS"):
        week, tow, boot = gps.ints("GWk"), gps.ints("GMS"), gps.ints("TimeUS")
    elif gps.has("Week", "TimeMS", "T"):  # 3.x: TimeMS is GPS time of week, T the boot time in ms
        week, tow, boot = gps.ints("Week"), gps.ints("TimeMS"), b.times(gps)
    else:
        return None
    if week is None or tow is None or boot is None:
        return None  # a corrupt FMT made a column text
    fixed = np.flatnonzero(week > 0)
    if not fixed.size:
        return None
    i = int(fixed[0])
    utc = gps_to_utc(int(week[i]), int(tow[i]))
    try:
        return None if utc is None else utc - timedelta(microseconds=int(boot[i]) - b.start_us)
    except OverflowError:  # a corrupt boot time, beyond any date
        return None


def _params(ms: MessageSet) -> dict[str, float]:
    parm = ms.get("PARM")
    if parm is None or not parm.has("Name", "Value"):
        return {}
    values = parm.columns["Value"]
    if values.dtype.kind not in "iuf" or values.ndim != 1:
        return {}  # values that are text or arrays come from a corrupt FMT
    return {str(n): float(v) for n, v in zip(parm.columns["Name"], values, strict=True)}


def _vibration(ms: MessageSet, b: _Builder) -> list[Series]:
    vibe = ms.get("VIBE")
    if vibe is None:
        return []
    if "IMU" not in vibe.columns:
        found = b.series(["VIBE"], ["VibeX", "VibeY", "VibeZ"], "m/s/s")
        return [found] if found else []
    imus = vibe.ints("IMU")
    out = []
    # sorted(set()): np.unique would import numpy.ma, a fifth of a small log's reading time
    for inst in sorted(set(imus.tolist() if imus is not None else [])):
        s = b.series(["VIBE"], ["VibeX", "VibeY", "VibeZ", "Clip"], "m/s/s", where=("IMU", inst))
        if s is not None:
            out.append(Series(f"VIBE[{inst}]", s.t_s, s.values, s.unit, s.columns))
    return out


def flight_log(ms: MessageSet, path: str, fmt: LogFormat) -> FlightLog:
    """Assemble the FlightLog of a DataFlash log from its decoded messages."""
    warnings = list(ms.warnings)
    raw = raw_accel(ms, warnings)
    start_us = _start_us(ms, [t for _, _, t, _ in raw])
    b = _Builder(ms, start_us, warnings)
    accel = accel_streams(raw, start_us, warnings)
    params = _params(ms)
    msg = ms.get("MSG")
    ver = ms.get("VER")
    firmware = str(ver.columns["FWS"][0]) if ver is not None and ver.has("FWS") else None
    sysid_value = params.get("SYSID_THISMAV", float("nan"))
    sysid = int(sysid_value) if sysid_value.is_integer() and 0 < sysid_value < 256 else None
    identity = identity_from_text(
        [str(m) for m in msg.columns["Message"]] if msg is not None and msg.has("Message") else [],
        firmware, sysid,
    )
    throttle = b.series(["CTUN"], ["ThO"], "1") or b.series(["CTUN"], ["ThrOut"], "1", scale=1e-3)
    ends = [(float(a.t_s[-1]), len(a)) for a in accel]
    velocity = (
        b.series(["XKF1", "NKF1"], ["VN", "VE", "VD"], "m/s", where=("C", 0))
        or b.series(["NKF1", "EKF1"], ["VN", "VE", "VD"], "m/s")
    )
    log = FlightLog(
        path=path, format=fmt, start_us=start_us, duration_s=0.0, identity=identity, accel=accel,
        throttle=throttle,
        altitude_m=b.series(["CTUN"], ["Alt"], "m"),
        climb_rate_mps=b.series(["CTUN"], ["CRt"], "m/s", scale=0.01),
        velocity_ned_mps=velocity,
        ground_speed_mps=b.series(["GPS"], ["Spd"], "m/s", where=("I", 0)),
        attitude_deg=b.series(["ATT"], ["Roll", "Pitch", "Yaw"], "deg"),
        motors_pwm=_motors(b),
        vibration=_vibration(ms, b), params=params, messages=_messages(msg, b),
        utc_start=_utc_start(ms, b), warnings=warnings,
    )
    for s in (log.throttle, log.altitude_m, log.velocity_ned_mps, log.attitude_deg):
        if s is not None and len(s):
            ends.append((float(s.t_s[-1]), len(s)))
    log.duration_s = max(_agreeing(ends, MAX_GAP_US / 1e6), default=0.0)
    log.modes = _modes(ms, b, identity.vehicle_type or "copter", log.duration_s)
    log.armed = _armed(ms, b, log.duration_s)
    return log


def _motors(b: _Builder) -> Series | None:
    rcou = b.ms.get("RCOU")
    if rcou is None:
        return None
    channels = [c for c in rcou.columns if c.startswith(("C", "Ch")) and c.lstrip("Ch").isdigit()]
    return b.series(["RCOU"], channels, "us") if channels else None
