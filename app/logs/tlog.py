"""MAVLink telemetry logs (.tlog, as written by Mission Planner, MAVProxy or QGroundControl) -> FlightLog.

Time base: the autopilot's boot clock. IMU, ATTITUDE, GLOBAL_POSITION_INT and VIBRATION carry their own
boot time (time_boot_ms, or a 64-bit time_usec; RAW_IMU.time_usec is boot time on ArduPilot), so accel
samples keep their true spacing even when the radio delivered them in bursts. Messages without one
(HEARTBEAT, VFR_HUD, SERVO_OUTPUT_RAW whose 32-bit time_usec wraps, ...) are placed between the boot times
of their neighbours in the file by the tlog record clock. After a reboot the boot clock restarts; later
segments are shifted by the record clock (UTC) so the timeline stays continuous. A log without any boot
time uses the tlog record timestamps.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from datetime import UTC, datetime
from typing import Literal

import numpy as np
import numpy.typing as npt
from pymavlink.dialects.v20 import ardupilotmega as dialect

from app.errors import LogFormatError
from app.logs.files import read_bytes
from app.logs.identity import identity_from_text
from app.logs.mavlink_frames import Columns, Frames, IntArray, decode, scan_frames
from app.logs.model import AccelStream, FlightLog, FloatArray, Identity, Interval, ModeInterval, Series
from app.logs.modes import ardupilot_mode_name, px4_custom_mode_name
from app.logs.plausibility import ACCEL_LIMIT_MPS2, STANDARD_GRAVITY, clean
from app.logs.timeline import seconds_since, state_runs

_MG_TO_MPS2 = STANDARD_GRAVITY / 1000.0
_MAX_BOOT_US = 10**14  # ~3 years: a larger "time since boot" is a UNIX time
_REBOOT_US = 5_000_000  # the boot clock going back this far is a restart, not late delivery
_MIN_UNIX_US = 10**15  # SYSTEM_TIME before 2001 means the autopilot had no GPS time yet
_SAFETY_ARMED = 128
_AUTOPILOT_ARDUPILOT, _AUTOPILOT_INVALID = 3, 8
_AUTOPILOTS: dict[int, Literal["ardupilot", "px4"]] = {_AUTOPILOT_ARDUPILOT: "ardupilot", 12: "px4"}
_VEHICLES = {
    **dict.fromkeys((2, 3, 4, 13, 14, 15, 29, 35, 43), "copter"),
    **dict.fromkeys((1, 16, 19, 20, 21, 22, 23, 24, 25, 47), "plane"),
    **dict.fromkeys((10, 11), "rover"),
    12: "sub",
}
# Accelerometer messages: instance (None: from the message's `id` field) and scale to m/s^2.
_ACCEL: dict[str, tuple[int | None, float]] = {
    "RAW_IMU": (None, _MG_TO_MPS2),
    "SCALED_IMU": (0, _MG_TO_MPS2),
    "SCALED_IMU2": (1, _MG_TO_MPS2),
    "SCALED_IMU3": (2, _MG_TO_MPS2),
    "HIGHRES_IMU": (None, 1.0),
}
_OTHER = ("VFR_HUD", "GLOBAL_POSITION_INT", "ATTITUDE", "SERVO_OUTPUT_RAW", "VIBRATION", "PARAM_VALUE",
          "STATUSTEXT", "AUTOPILOT_VERSION", "SYSTEM_TIME")
_IDS = {name: int(getattr(dialect, f"MAVLINK_MSG_ID_{name}")) for name in (*_ACCEL, *_OTHER, "HEARTBEAT")}


@dataclass
class _Table:
    """Decoded messages of one kind from the autopilot; ``t_us`` is on the log's time base."""

    cols: Columns
    order: IntArray
    t_us: IntArray

    def f64(self, *names: str) -> FloatArray:
        """One column as (n,), several as (n, k), in float64."""
        out = np.column_stack([self.cols[n].astype(np.float64) for n in names])
        return out[:, 0] if len(names) == 1 else out


def read_tlog(path: str) -> FlightLog:
    data = read_bytes(path)
    frames = scan_frames(data)
    if not len(frames):
        raise LogFormatError("no valid MAVLink frames found")
    warnings = _frame_warnings(frames)
    source, hb = _autopilot(frames)
    tables = {"HEARTBEAT": hb} if hb is not None else {}
    for name in (*_ACCEL, *_OTHER):
        if (table := _decode(frames, name, source)) is not None:
            tables[name] = table
    _assign_times(tables, frames, warnings)
    start_us = min(int(t.t_us.min()) for t in tables.values())
    duration_s = (max(int(t.t_us.max()) for t in tables.values()) - start_us) / 1e6
    vehicle = _VEHICLES.get(int(hb.cols["type"][0])) if hb is not None else None
    log = FlightLog(path=path, format="tlog", start_us=start_us, duration_s=duration_s,
                    identity=_identity(tables, source[0], vehicle), warnings=warnings)
    log.accel = _accel(tables, start_us, warnings)
    if not log.accel:
        warnings.append("no accelerometer messages (RAW_IMU, SCALED_IMU*, HIGHRES_IMU)")
    if hb is None:
        warnings.append("no HEARTBEAT from the autopilot: flight modes and arming unknown")
    else:
        log.modes, log.armed = _modes(hb, log.identity, start_us, duration_s, warnings)
    _telemetry(log, tables, warnings)
    if (st := tables.get("STATUSTEXT")) is not None:
        log.messages = [(round((int(t) - start_us) / 1e6, 3) + 0.0, _text(raw))
                        for t, raw in zip(st.t_us.tolist(), st.cols["text"].tolist(), strict=True)]
    first_record_us = int(frames.record_us[min(int(t.order[0]) for t in tables.values())])
    log.utc_start = _utc_start(tables.get("SYSTEM_TIME"), start_us, first_record_us)
    return log


def _frame_warnings(frames: Frames) -> list[str]:
    if not frames.skipped_bytes:
        return []
    return [f"skipped {frames.skipped_bytes} bytes that are not valid tlog records "
            f"({frames.bad_crc} frames with a bad CRC, {frames.unknown_id} of an unknown message id)"]


def _autopilot(frames: Frames) -> tuple[tuple[int, int], _Table | None]:
    """(sysid, compid) of the vehicle that sent the most heartbeats (GCS and peripherals excluded)."""
    which = np.flatnonzero(frames.msgid == _IDS["HEARTBEAT"])
    cols = decode(frames, which, _IDS["HEARTBEAT"])
    vehicle = np.isin(cols["type"], list(_VEHICLES)) & (cols["autopilot"] != _AUTOPILOT_INVALID)
    if vehicle.any():
        key = frames.sysid[which[vehicle]] * 256 + frames.compid[which[vehicle]]
    else:
        data = np.flatnonzero(np.isin(frames.msgid, [_IDS[n] for n in (*_ACCEL, "ATTITUDE", "VFR_HUD")]))
        if not data.size:
            raise LogFormatError("no telemetry from a vehicle in the tlog")
        key = frames.sysid[data] * 256 + frames.compid[data]
    values, counts = np.unique(key, return_counts=True)
    best = int(values[np.argmax(counts)])
    source = (best >> 8, best & 0xFF)
    mine = vehicle & (frames.sysid[which] == source[0]) & (frames.compid[which] == source[1])
    if not mine.any():
        return source, None
    return source, _Table({k: v[mine] for k, v in cols.items()}, which[mine], np.zeros(0, np.int64))


def _decode(frames: Frames, name: str, source: tuple[int, int]) -> _Table | None:
    msgid = _IDS[name]
    mine = (frames.sysid == source[0]) & (frames.compid == source[1])
    which = np.flatnonzero((frames.msgid == msgid) & mine)
    if not which.size:
        return None
    return _Table(decode(frames, which, msgid), which, np.zeros(0, np.int64))


def _own_time_us(cols: Columns) -> IntArray | None:
    """The message's boot time in us, -1 where it is not one; None for messages without a boot time."""
    if "time_boot_ms" in cols:
        t = cols["time_boot_ms"].astype(np.int64) * 1000
    elif "time_usec" in cols and cols["time_usec"].dtype == np.uint64:  # a 32-bit time_usec wraps in 72 min
        t = cols["time_usec"].astype(np.int64)
    else:
        return None
    return np.where((t >= 0) & (t < _MAX_BOOT_US), t, -1)


def _assign_times(tables: dict[str, _Table], frames: Frames, warnings: list[str]) -> None:
    own = {name: _own_time_us(t.cols) for name, t in tables.items()}
    timed = [(t.order[o >= 0], o[o >= 0]) for name, t in tables.items() if (o := own[name]) is not None]
    order = np.concatenate([o for o, _ in timed]) if timed else np.zeros(0, np.int64)
    if not order.size:
        for t in tables.values():
            t.t_us = frames.record_us[t.order]
        return
    idx = np.argsort(order, kind="stable")
    order, boot = order[idx], np.concatenate([b for _, b in timed])[idx]
    # A reboot restarts the boot clock: each later segment is placed where the tlog clock puts it.
    segment = np.concatenate([[0], np.cumsum(np.diff(boot) < -_REBOOT_US)])
    delay = frames.record_us[order] - boot
    offsets = np.array([np.median(delay[segment == k]) for k in range(int(segment[-1]) + 1)])
    shift = np.round(offsets - offsets[0]).astype(np.int64)[segment]
    if segment[-1]:
        warnings.append(f"the autopilot rebooted {int(segment[-1])} time(s): later boot times are aligned "
                        "by the tlog clock")
    clock = np.maximum.accumulate(boot + shift)
    rec, last = frames.record_us, order.size - 1
    for name, t in tables.items():
        prev = np.searchsorted(order, t.order, side="right") - 1
        a, b = np.maximum(prev, 0), np.minimum(prev + 1, last)
        # Between two boot-timed messages the tlog clock says how far along a message came.
        low = np.where(prev >= 0, clock[a], 0)
        high = np.where(prev < last, clock[b], np.iinfo(np.int64).max)
        held = np.clip(clock[a] + rec[t.order] - rec[order[a]], low, high)
        o = own[name]
        t.t_us = held if o is None else np.where(o >= 0, o + shift[a], held)


def _accel(tables: dict[str, _Table], start_us: int, warnings: list[str]) -> list[AccelStream]:
    streams: list[AccelStream] = []
    for name, (instance, scale) in _ACCEL.items():
        t = tables.get(name)
        if t is None:
            continue
        xyz = t.f64("xacc", "yacc", "zacc") * scale
        inst = t.cols["id"].astype(np.int64) if instance is None else np.full(t.t_us.size, instance)
        for i in np.unique(inst).tolist():
            sel = np.flatnonzero(inst == i)
            sel = sel[clean(f"{name}[{i}]", t.t_us[sel], xyz[sel], warnings, ACCEL_LIMIT_MPS2)]
            if sel.size:
                t_s = seconds_since(t.t_us[sel], start_us)
                streams.append(AccelStream(name, int(i), t_s, xyz[sel].astype(np.float32)))
    return streams


def _series(
    t: _Table | None, name: str, values: FloatArray, unit: str, start_us: int, warnings: list[str],
    columns: tuple[str, ...] = (), where: npt.NDArray[np.bool_] | None = None,
) -> Series | None:
    if t is None:
        return None
    sel = np.flatnonzero(where) if where is not None else np.arange(t.t_us.size)
    sel = sel[clean(name, t.t_us[sel], values[sel], warnings)]
    if not sel.size:
        return None
    return Series(name, seconds_since(t.t_us[sel], start_us), values[sel], unit, columns)


def _telemetry(log: FlightLog, tables: dict[str, _Table], warnings: list[str]) -> None:
    s, w = log.start_us, warnings
    hud, pos, att = tables.get("VFR_HUD"), tables.get("GLOBAL_POSITION_INT"), tables.get("ATTITUDE")
    if hud is not None:
        log.throttle = _series(hud, "VFR_HUD.throttle", hud.f64("throttle") / 100.0, "1", s, w)
        log.climb_rate_mps = _series(hud, "VFR_HUD.climb", hud.f64("climb"), "m/s", s, w)
        log.ground_speed_mps = _series(hud, "VFR_HUD.groundspeed", hud.f64("groundspeed"), "m/s", s, w)
    # Height above home, as DataFlash's CTUN.Alt; VFR_HUD.alt is above sea level on newer firmware.
    if pos is not None:
        log.altitude_m = _series(pos, "GLOBAL_POSITION_INT.relative_alt", pos.f64("relative_alt") / 1000.0,
                                 "m", s, w)
        log.velocity_ned_mps = _series(pos, "GLOBAL_POSITION_INT.v", pos.f64("vx", "vy", "vz") / 100.0,
                                       "m/s", s, w, ("VN", "VE", "VD"))
    elif hud is not None:
        log.altitude_m = _series(hud, "VFR_HUD.alt", hud.f64("alt"), "m", s, w)
    if att is not None:
        log.attitude_deg = _series(att, "ATTITUDE", np.degrees(att.f64("roll", "pitch", "yaw")), "deg", s, w,
                                   ("Roll", "Pitch", "Yaw"))
    if (servo := tables.get("SERVO_OUTPUT_RAW")) is not None:  # port 0 carries outputs 1-8
        pwm = servo.f64(*(f"servo{i}_raw" for i in range(1, 9)))
        channels = tuple(f"C{i}" for i in range(1, 9))
        port0 = servo.cols["port"] == 0
        log.motors_pwm = _series(servo, "SERVO_OUTPUT_RAW", pwm, "us", s, w, channels, port0)
    if (vibe := tables.get("VIBRATION")) is not None:
        names = ("vibration_x", "vibration_y", "vibration_z", "clipping_0", "clipping_1", "clipping_2")
        series = _series(vibe, "VIBRATION", vibe.f64(*names), "m/s/s", s, w,
                         ("VibeX", "VibeY", "VibeZ", "Clip0", "Clip1", "Clip2"))
        log.vibration = [series] if series is not None else []
    if (params := tables.get("PARAM_VALUE")) is not None:
        ids = [_text(b) for b in params.cols["param_id"].tolist()]
        log.params = dict(zip(ids, params.f64("param_value").tolist(), strict=True))
    if log.throttle is None:
        w.append("no throttle (VFR_HUD)")
    if log.altitude_m is None:
        w.append("no altitude (GLOBAL_POSITION_INT, VFR_HUD)")


def _modes(
    hb: _Table, identity: Identity, start_us: int, end_s: float, warnings: list[str]
) -> tuple[list[ModeInterval], list[Interval]]:
    keep = clean("HEARTBEAT", hb.t_us, hb.f64("custom_mode"), warnings)
    t = seconds_since(hb.t_us[keep], start_us)
    number = hb.cols["custom_mode"].astype(np.int64)[keep]
    vehicle = identity.vehicle_type or "copter"
    def name(n: int) -> str:
        if identity.autopilot == "px4":
            return px4_custom_mode_name(n)
        return ardupilot_mode_name(n, vehicle) if identity.autopilot == "ardupilot" else f"MODE{n}"

    modes = [ModeInterval(s, e, n, name(n)) for s, e, n, _ in state_runs(t, number, end_s)]
    armed = (hb.cols["base_mode"].astype(np.int64)[keep] & _SAFETY_ARMED) != 0
    return modes, [Interval(s, e) for s, e, on, _ in state_runs(t, armed.astype(np.int64), end_s) if on]


def _text(raw: bytes) -> str:
    return raw.split(b"\0", 1)[0].decode("utf-8", "replace").strip()


def _identity(tables: dict[str, _Table], sysid: int, vehicle: str | None) -> Identity:
    """Banner, board and frame from the autopilot's STATUSTEXT, as DataFlash MSG; the rest from HEARTBEAT."""
    st = tables.get("STATUSTEXT")
    found = identity_from_text([_text(b) for b in st.cols["text"].tolist()] if st is not None else [],
                               None, sysid)
    hb = tables.get("HEARTBEAT")
    board_id = found.board_id
    version = tables.get("AUTOPILOT_VERSION")
    uid = [int(u) for u in version.cols["uid"].tolist() if u] if version is not None else []
    if board_id is None and uid:
        board_id = f"{uid[0]:016X}"
    return replace(
        found,
        autopilot=_AUTOPILOTS.get(int(hb.cols["autopilot"][0]), "unknown") if hb is not None else "unknown",
        board_id=board_id,
        vehicle_type=vehicle or (found.vehicle_type if found.firmware else None),
    )


def _utc_start(system_time: _Table | None, start_us: int, first_record_us: int) -> datetime | None:
    """UTC of ``start_us``: from the autopilot's GPS clock when it had one, else the tlog's own clock."""
    utc_us = first_record_us
    if system_time is not None:
        unix = system_time.cols["time_unix_usec"].astype(np.int64)
        good = np.flatnonzero(unix > _MIN_UNIX_US)
        if good.size:
            utc_us = int(unix[good[0]]) - (int(system_time.t_us[good[0]]) - start_us)
    try:
        return datetime.fromtimestamp(utc_us / 1e6, tz=UTC)
    except (OverflowError, OSError, ValueError):
        return None
