"""PX4 ULog files (.ulg) into a FlightLog.

Only the topics used here are decoded (``ulog_file``). Samples are then checked (``plausibility.clean``):
times must increase within a topic, values must be finite and accelerations within +-32 g; whatever is
dropped is counted in the warnings.
"""

from __future__ import annotations

import contextlib
from datetime import UTC, datetime, timedelta
from typing import Any

import numpy as np
import numpy.typing as npt

from app.errors import LogFormatError
from app.logs.model import AccelStream, FlightLog, FloatArray, Identity, Interval, ModeInterval, Series
from app.logs.modes import px4_mode_name
from app.logs.plausibility import ACCEL_LIMIT_MPS2, clean
from app.logs.timeline import seconds_since, state_runs
from app.logs.ulog_file import ULogFile, read_ulog_file

Data = dict[str, npt.NDArray[Any]]

TOPICS = (
    "sensor_combined", "sensor_accel", "vehicle_status", "actuator_controls_0", "vehicle_thrust_setpoint",
    "vehicle_local_position", "vehicle_attitude", "actuator_outputs", "vehicle_gps_position", "sensor_gps",
)
ARMED = 2  # vehicle_status.arming_state
# MAV_TYPE parameter -> the vehicle names used for ArduPilot logs (modes.vehicle_from_firmware)
_MAV_TYPES = {1: "plane", 2: "copter", 3: "copter", 4: "copter", 10: "rover", 12: "sub", 13: "copter",
              14: "copter", 15: "copter", 19: "vtol", 20: "vtol", 21: "vtol", 22: "vtol", 23: "vtol"}
_RELEASE_TYPES = {0: "dev", 64: "alpha", 128: "beta", 192: "rc"}


def _quat_to_euler_deg(q: FloatArray) -> FloatArray:
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    # yaw in [0, 360) like ArduPilot's ATT.Yaw, so both autopilots give the analysis one convention
    return np.column_stack([np.degrees(roll), np.degrees(pitch), np.degrees(yaw) % 360.0])


def _firmware(info: dict[str, Any]) -> str | None:
    release, git = info.get("ver_sw_release"), info.get("ver_sw")
    parts = []
    if isinstance(release, int) and release > 0:
        kind = _RELEASE_TYPES.get(release & 0xFF, "")
        version = f"v{release >> 24 & 0xFF}.{release >> 16 & 0xFF}.{release >> 8 & 0xFF}"
        parts.append(f"PX4 {version}" + (f"-{kind}" if kind else ""))
    if isinstance(git, str) and git:
        parts.append(f"({git[:8]})" if parts else f"PX4 {git[:8]}")
    return " ".join(parts) or None


def _int_param(params: dict[str, float], key: str) -> int | None:
    value = params.get(key)
    return int(value) if value is not None and np.isfinite(value) else None


def _text(info: dict[str, Any], key: str) -> str | None:
    value = info.get(key)
    return (value.strip() or None) if isinstance(value, str) else None


class _Reader:
    """Samples of the topics, checked, on the log's time base; what was dropped goes to ``warnings``."""

    def __init__(self, ulog: ULogFile) -> None:
        self.ulog = ulog
        self.start_us = ulog.start_us
        self.warnings: list[str] = []
        self.last_s = 0.0

    def topic(self, name: str) -> Data | None:
        """The data of the lowest instance of a topic."""
        sets = [d for d in self.ulog.topics if d.name == name]
        return min(sets, key=lambda d: d.multi_id).data if sets else None

    def samples(self, data: Data, label: str, fields: list[str], limit: float | None = None,
                valid: tuple[str, ...] = ()) -> tuple[FloatArray, FloatArray] | None:
        """Times (s since the log start) and values (n, fields) of the samples that pass the checks; None
        when none do, so that a topic of only bad samples is absent rather than an empty stream."""
        missing = [f for f in ["timestamp", *fields] if f not in data]
        if missing:
            self.warnings.append(f"{label}: missing field(s) {', '.join(missing)}, not used")
            return None
        t_us = data["timestamp"].astype(np.int64)
        with np.errstate(invalid="ignore"):  # widening a signalling NaN (a bit flip) sets FE_INVALID
            values = np.column_stack([data[f].astype(np.float64) for f in fields])
        flagged = np.ones(t_us.size, np.bool_)
        for flag in valid:
            if flag in data:
                flagged &= data[flag] != 0
        if not flagged.all():
            self.warnings.append(f"{label}: dropped {int((~flagged).sum())} samples flagged not valid")
        t_us, values = t_us[flagged], values[flagged]
        if not t_us.size:
            return None
        keep = clean(label, t_us, values, self.warnings, limit)
        if not keep.any():
            return None
        t = seconds_since(t_us[keep], self.start_us)
        self.last_s = max(self.last_s, float(t[-1]))
        return t, values[keep]

    def series(self, topic: str, fields: list[str], unit: str, columns: tuple[str, ...] = (),
               valid: tuple[str, ...] = (), sign: float = 1.0) -> Series | None:
        data = self.topic(topic)
        name = f"{topic}.{','.join(fields)}"
        got = None if data is None else self.samples(data, name, fields, valid=valid)
        if got is None:
            return None
        t, values = got
        return Series(name, t, sign * (values if columns else values[:, 0]), unit, columns)

    def accel(self) -> list[AccelStream]:
        streams = []
        for d in self.ulog.topics:
            if d.name == "sensor_combined":
                fields = [f"accelerometer_m_s2[{i}]" for i in range(3)]
            elif d.name == "sensor_accel":
                fields = ["x", "y", "z"]
            else:
                continue
            label = f"{d.name}[{d.multi_id}]"
            clipped = d.data.get("accelerometer_clipping")
            if clipped is not None and clipped.any():
                self.warnings.append(f"{label}: {int((clipped != 0).sum())} of {clipped.size} samples "
                                     "flagged accelerometer_clipping (kept: real, saturated readings)")
            got = self.samples(d.data, label, fields, limit=ACCEL_LIMIT_MPS2)
            if got is not None:
                streams.append(AccelStream(d.name, int(d.multi_id), got[0], got[1].astype(np.float32)))
        return streams

    def status(self) -> tuple[FloatArray, npt.NDArray[np.int64] | None, npt.NDArray[np.int64] | None]:
        """Times, nav_state and arming_state of vehicle_status; None for what is not logged."""
        data = self.topic("vehicle_status")
        if data is None:
            self.warnings.append("no vehicle_status: flight modes unknown, armed state unknown")
            return np.zeros(0), None, None
        fields: list[str] = [f for f in ("nav_state", "arming_state") if f in data]
        got = self.samples(data, "vehicle_status", fields) if fields else None
        if got is None or "nav_state" not in fields:
            self.warnings.append("vehicle_status has no usable nav_state: flight modes unknown")
        if got is None:
            return np.zeros(0), None, None
        t, values = got
        nav, arm = (values[:, fields.index(f)].astype(np.int64) if f in fields else None
                    for f in ("nav_state", "arming_state"))
        return t, nav, arm

    def throttle(self) -> Series | None:
        s = self.series("actuator_controls_0", ["control[3]"], "1")
        if s is None:  # PX4 >= 1.14 logs the thrust setpoint instead; -z is upward thrust, 0..1
            s = self.series("vehicle_thrust_setpoint", ["xyz[2]"], "1", sign=-1.0)
        if s is None:
            self.warnings.append("no actuator_controls_0 or vehicle_thrust_setpoint: throttle unknown")
        return s

    def motors(self) -> Series | None:
        data = self.topic("actuator_outputs")
        if data is None:
            self.warnings.append("no actuator_outputs: motor outputs unknown")
            return None
        used = data.get("noutputs")
        n = int(np.clip(used.max(), 1, 8)) if used is not None and used.size else 8
        return self.series("actuator_outputs", [f"output[{i}]" for i in range(n)], "us",
                           tuple(f"M{i + 1}" for i in range(n)))

    def utc_start(self) -> datetime | None:
        """UTC at the log start, from the first GPS sample that carries UTC time.

        Not from the ``time_ref_utc`` info: PX4 writes the time zone offset there (SDLOG_UTC_OFFSET)."""
        for topic in ("vehicle_gps_position", "sensor_gps"):
            data = self.topic(topic)
            got = None if data is None else self.samples(data, topic, ["time_utc_usec"])
            if got is None:
                continue
            t, utc = got[0], got[1][:, 0]
            fixed = np.flatnonzero((utc > 946_684_800e6) & (utc < 4_102_444_800e6))  # years 2000..2100
            if fixed.size:
                i = int(fixed[0])
                with contextlib.suppress(OverflowError):  # a corrupt timestamp can leave the calendar
                    return datetime.fromtimestamp(utc[i] / 1e6, UTC) - timedelta(seconds=float(t[i]))
        return None


def _identity(info: dict[str, Any], params: dict[str, float]) -> Identity:
    """The board's id is its ``sys_uuid`` alone: ``ver_hw_subtype`` is a hardware revision ("V2") that
    every board of a kind shares, and would make one airframe of them all."""
    sysid, mav_type = (_int_param(params, k) for k in ("MAV_SYS_ID", "MAV_TYPE"))
    return Identity(
        autopilot="px4",
        firmware=_firmware(info),
        board_type=_text(info, "ver_hw"),
        board_id=_text(info, "sys_uuid"),
        vehicle_type=_MAV_TYPES.get(mav_type) if mav_type is not None else None,
        sysid=sysid,
    )


def _messages(ulog: ULogFile) -> list[tuple[float | None, str]]:
    return [(round((t_us - ulog.start_us) / 1e6, 3) + 0.0, text.strip()) for t_us, text in ulog.messages]


def read_ulog(path: str) -> FlightLog:
    """A FlightLog from a PX4 ULog file. Raises LogFormatError when the file yields no data."""
    ulog = read_ulog_file(path, TOPICS)
    if not ulog.topics:
        raise LogFormatError("ULog file has no data for any topic propwatch reads")
    r = _Reader(ulog)
    info: dict[str, Any] = dict(ulog.info)
    params: dict[str, float] = {}
    for key, value in [*ulog.initial_params.items(), *ulog.changed_params]:
        with contextlib.suppress(TypeError, ValueError):
            params[str(key)] = float(value)

    accel = r.accel()
    if not accel:
        r.warnings.append("no sensor_combined or sensor_accel: no accelerometer data")
    st, nav, arm = r.status()
    throttle = r.throttle()
    if r.topic("vehicle_local_position") is None:
        r.warnings.append("no vehicle_local_position: no altitude or velocity")
    altitude = r.series("vehicle_local_position", ["z"], "m", valid=("z_valid",), sign=-1.0)
    climb = r.series("vehicle_local_position", ["vz"], "m/s", valid=("v_z_valid",), sign=-1.0)
    velocity = r.series("vehicle_local_position", ["vx", "vy", "vz"], "m/s",
                        ("VN", "VE", "VD"), valid=("v_xy_valid", "v_z_valid"))
    ground = None if velocity is None else Series(
        "vehicle_local_position.hypot(vx,vy)", velocity.t_s, np.hypot(*velocity.values[:, :2].T), "m/s"
    )
    attitude = r.series("vehicle_attitude", [f"q[{i}]" for i in range(4)], "deg",
                        ("Roll", "Pitch", "Yaw"))
    if attitude is None:
        r.warnings.append("no vehicle_attitude: attitude unknown")
    else:
        attitude = Series(attitude.name, attitude.t_s, _quat_to_euler_deg(attitude.values), "deg",
                          attitude.columns)
    motors = r.motors()
    utc = r.utc_start()
    if ulog.corrupt:
        r.warnings.append("file corruption detected: damaged data skipped")
    if ulog.dropouts_ms:
        lost = sum(ulog.dropouts_ms) / 1000
        r.warnings.append(f"{len(ulog.dropouts_ms)} logging dropouts, {lost:.3f} s of data lost")

    duration = max(r.last_s, 0.0)
    modes = [] if nav is None else [
        ModeInterval(s, e, n, px4_mode_name(n)) for s, e, n, _ in state_runs(st, nav, duration)
    ]
    armed = None if arm is None else [
        Interval(s, e) for s, e, a, _ in state_runs(st, (arm == ARMED).astype(np.int64), duration) if a
    ]
    identity = _identity(info, params)
    return FlightLog(
        path=path, format="ulog", start_us=r.start_us, duration_s=duration, identity=identity, accel=accel,
        modes=modes, armed=armed, throttle=throttle, altitude_m=altitude, climb_rate_mps=climb,
        velocity_ned_mps=velocity, ground_speed_mps=ground, attitude_deg=attitude, motors_pwm=motors,
        params=params, messages=_messages(ulog), utc_start=utc, warnings=r.warnings,
    )
