"""Write a large ArduCopter-4.3-like DataFlash log at vibration-logging rates, as a benchmark input.

    .venv/bin/python bench/make_vibration_log.py OUT.bin [--minutes M] [--seed S] [--check [MB]]

The default 4.5 minutes give a log of about 48 MB in a few seconds. It holds IMU x3 at 400 Hz, raw ACC x3 at
1 kHz (INS_RAW_LOG_OPT), the batch sampler's ISBH/ISBD for accel (1024 samples per batch at ~1975 Hz, the
three IMUs in turn), and CTUN, ATT, XKF1 x3, GPS, VIBE x3, RCOU, BAT, MODE, PARM, MSG, VER at their usual
rates. The vehicle takes off, hovers at 10 m and lands. Accel is gravity plus noise plus rotor vibration at
the rotor and blade-pass rates, growing with throttle: plausible and valid values, not physics.

``--check`` walks every message header of the written file, then reads its first MB megabytes (default 8)
with pymavlink and fails on any skipped or unparsable byte.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.sim.dataflash_writer import ARDUCOPTER_4_3 as F
from app.sim.dataflash_writer import HEAD1, HEAD2, DataFlashWriter

G = 9.80665
T0_US = 42_000_000  # logging starts 42 s after boot
HOVER_THROTTLE = 0.42
HOME = (-35.363261, 149.165230, 584.0)  # ArduPilot SITL's default home (lat, lng, alt m)
BATCH_SAMPLES, BATCH_RATE_HZ, BATCH_PERIOD_S, BATCH_MUL = 1024, 1975.02, 0.65, 209  # mul: int16 per m/s^2

Array = NDArray[Any]


def stamps(rng: np.random.Generator, rate_hz: float, duration_s: float, offset_us: int = 0) -> Array:
    """Boot-clock microseconds of a stream at ``rate_hz``, with the few microseconds of scheduler jitter."""
    n = int(duration_s * rate_hz)
    nominal = np.rint(np.arange(n) * 1e6 / rate_hz).astype(np.uint64)
    jitter: Array = rng.integers(0, 7, n).astype(np.uint64)
    stamped: Array = nominal + jitter + np.uint64(T0_US + offset_us)
    return stamped


class Flight:
    """Throttle, altitude and rotor phase as functions of boot time in microseconds."""

    def __init__(self, duration_s: float) -> None:
        d = duration_s
        self.knots = np.array([0, 5, 5.01, 8, 9, 17, 18, d - 20, d - 19, d - 9, d - 8, d - 5, d - 4.99, d])
        hover = HOVER_THROTTLE
        self.thr = np.array([0, 0, 0.1, 0.1, 0.55, 0.55, hover, hover, 0.35, 0.35, 0.1, 0.1, 0, 0])
        self.alt_knots = np.array([0, 8.5, 17.5, d - 19.5, d - 8.5, d])
        self.alt = np.array([0, 0, 10, 10, 0, 0])
        grid_s = np.arange(0, d + 0.01, 1 / 4000)  # rotor phase integrated on a 4 kHz grid
        rotor_hz = 25 + 170 * self.throttle_at_s(grid_s)
        self.grid_s, self.phase = grid_s, 2 * np.pi * np.cumsum(rotor_hz) / 4000

    @staticmethod
    def seconds(t_us: Array) -> Array:
        return (t_us.astype(np.float64) - T0_US) / 1e6

    def throttle_at_s(self, t_s: Array) -> Array:
        thr: Array = np.interp(t_s, self.knots, self.thr)
        return thr

    def throttle(self, t_us: Array) -> Array:
        return self.throttle_at_s(self.seconds(t_us))

    def altitude(self, t_us: Array) -> Array:
        alt: Array = np.interp(self.seconds(t_us), self.alt_knots, self.alt)
        return alt

    def climb(self, t_us: Array) -> Array:
        slope = np.diff(self.alt) / np.diff(self.alt_knots)
        idx = np.clip(np.searchsorted(self.alt_knots, self.seconds(t_us)) - 1, 0, slope.size - 1)
        return slope[idx]

    def accel(self, rng: np.random.Generator, t_us: Array, instance: int) -> Array:
        """(n, 3) body-frame m/s^2: gravity, noise and vibration at 1x and 2x (blade pass) rotor rate."""
        phase = np.interp(self.seconds(t_us), self.grid_s, self.phase)
        gain = (1.0, 0.8, 1.25)[instance] * self.throttle(t_us)
        one, two = 1.5 * gain * np.sin(phase + 0.2), 6.0 * gain * np.sin(2 * phase)
        noise = rng.normal(0, (0.25, 0.25, 0.35), (t_us.size, 3))
        return np.stack([0.4 * one + 0.5 * two, 0.5 * one - 0.4 * two, one + two - G], axis=1) + noise


def add_inertial(w: DataFlashWriter, rng: np.random.Generator, flight: Flight, duration_s: float) -> None:
    for i in range(3):
        t = stamps(rng, 400, duration_s, offset_us=2 * i)
        acc, gyr = flight.accel(rng, t, i), rng.normal(0, 0.01, (t.size, 3))
        w.add_messages(F["IMU"], {
            "TimeUS": t, "I": i, "GyrX": gyr[:, 0], "GyrY": gyr[:, 1], "GyrZ": gyr[:, 2],
            "AccX": acc[:, 0], "AccY": acc[:, 1], "AccZ": acc[:, 2], "EG": 0, "EA": 0,
            "T": 45.0 + i + 0.002 * flight.seconds(t), "GH": 1, "AH": 1, "GHz": 8000, "AHz": 4000,
        })
    for i in range(3):
        t = stamps(rng, 1000, duration_s, offset_us=300 + 2 * i)
        acc = flight.accel(rng, t - 250, i)
        w.add_messages(F["ACC"], {"TimeUS": t, "I": i, "SampleUS": t - 250,
                                  "AccX": acc[:, 0], "AccY": acc[:, 1], "AccZ": acc[:, 2]})
    # Batch sampler: collect 1024 samples of one IMU, then post them as 32 ISBD messages; IMUs in turn.
    n_batch = int((duration_s - 2) / BATCH_PERIOD_S)
    start_us = T0_US + 1_000_000 + np.rint(np.arange(n_batch) * BATCH_PERIOD_S * 1e6).astype(np.uint64)
    head_us = start_us + int(BATCH_SAMPLES / BATCH_RATE_HZ * 1e6) + 500
    batch, instance = np.arange(n_batch), np.arange(n_batch) % 3
    w.add_messages(F["ISBH"], {"TimeUS": head_us, "N": batch % 65536, "type": 0, "instance": instance,
                               "mul": BATCH_MUL, "smp_cnt": BATCH_SAMPLES, "SampleUS": start_us,
                               "smp_rate": BATCH_RATE_HZ})
    per_msg = BATCH_SAMPLES // 32
    sample_us = start_us[:, None] + np.rint(np.arange(BATCH_SAMPLES) * 1e6 / BATCH_RATE_HZ).astype(np.uint64)
    acc = np.empty((n_batch, BATCH_SAMPLES, 3))
    for i in range(3):
        mine = instance == i
        acc[mine] = flight.accel(rng, sample_us[mine].ravel(), i).reshape(-1, BATCH_SAMPLES, 3)
    raw = np.clip(np.rint(acc * BATCH_MUL), -32768, 32767).reshape(n_batch * per_msg, 32, 3)
    seq = np.tile(np.arange(per_msg), n_batch)
    w.add_messages(F["ISBD"], {"TimeUS": np.repeat(head_us, per_msg) + 5 + seq.astype(np.uint64) * 3000,
                               "N": np.repeat(batch % 65536, per_msg), "seqno": seq,
                               "x": raw[:, :, 0], "y": raw[:, :, 1], "z": raw[:, :, 2]})


def add_slow(w: DataFlashWriter, rng: np.random.Generator, flight: Flight, duration_s: float) -> None:
    t = stamps(rng, 25, duration_s, offset_us=1200)
    roll = 1.5 * np.sin(flight.seconds(t) / 3) + rng.normal(0, 0.3, t.size)
    pitch = rng.normal(0.5, 0.4, t.size)
    yaw = (90 + 0.05 * flight.seconds(t)) % 360
    w.add_messages(F["ATT"], {"TimeUS": t, "DesRoll": roll + 0.1, "Roll": roll, "DesPitch": pitch - 0.1,
                              "Pitch": pitch, "DesYaw": yaw, "Yaw": yaw, "ErrRP": 0.05, "ErrYaw": 0.03,
                              "AEKF": 3})
    for core in range(3):
        tk = t + 40 + core
        w.add_messages(F["XKF1"], {
            "TimeUS": tk, "C": core, "Roll": roll, "Pitch": pitch, "Yaw": yaw,
            "VN": rng.normal(0, 0.05, t.size), "VE": rng.normal(0, 0.05, t.size), "VD": -flight.climb(tk),
            "dPD": -flight.climb(tk), "PN": 0.3 * np.sin(flight.seconds(tk) / 20), "PE": 0.2,
            "PD": -flight.altitude(tk), "GX": 0.01, "GY": -0.02, "GZ": 0.0, "OH": 0.0,
        })
    t = stamps(rng, 10, duration_s, offset_us=5000)
    thr, alt, climb_cms = flight.throttle(t), flight.altitude(t), 100 * flight.climb(t)
    w.add_messages(F["CTUN"], {"TimeUS": t, "ThI": thr, "ABst": 0.0, "ThO": thr, "ThH": HOVER_THROTTLE,
                               "DAlt": alt, "Alt": alt + rng.normal(0, 0.05, t.size),
                               "BAlt": alt + rng.normal(0, 0.2, t.size), "DSAlt": np.nan, "SAlt": 0.0,
                               "TAlt": alt, "DCRt": climb_cms, "CRt": climb_cms})
    pwm = np.where(thr > 0, 1100 + 800 * thr, 1000)
    motors = {f"C{m + 1}": pwm + off + rng.normal(0, 4, t.size) for m, off in enumerate((12, -9, 7, -10))}
    w.add_messages(F["RCOU"], {"TimeUS": t + 300, **motors, **{f"C{m}": 0 for m in range(5, 15)}})
    for i in range(3):
        vib = 0.25 + 3.5 * flight.throttle(t) * (1.0, 0.8, 1.25)[i]
        w.add_messages(F["VIBE"], {"TimeUS": t + 600 + i, "IMU": i, "VibeX": vib * 0.7, "VibeY": vib * 0.75,
                                   "VibeZ": vib + rng.normal(0, 0.05, t.size), "Clip": 0})
    curr = 1.2 + 40 * thr**1.5
    used_mah = np.cumsum(curr) * 0.1 / 3.6
    volt = 16.8 - 1.2 * used_mah / 5200 - 0.02 * curr
    used_wh, remaining_pct = np.cumsum(volt * curr) * 0.1 / 3600, np.rint(100 - 100 * used_mah / 5200)
    w.add_messages(F["BAT"], {"TimeUS": t + 900, "Instance": 0, "Volt": volt, "VoltR": volt + 0.02 * curr,
                              "Curr": curr, "CurrTot": used_mah, "EnrgTot": used_wh, "Temp": 0.0,
                              "Res": 0.02, "RemPct": remaining_pct})
    t = stamps(rng, 5, duration_s, offset_us=7000)
    north_m = 0.3 * np.sin(flight.seconds(t) / 20)
    w.add_messages(F["GPS"], {"TimeUS": t, "I": 0, "Status": 3, "GMS": 378_000_000 + (t - T0_US) // 1000,
                              "GWk": 2380, "NSats": 18, "HDop": 0.7, "Lat": HOME[0] + north_m / 111_320,
                              "Lng": HOME[1], "Alt": HOME[2] + flight.altitude(t), "Spd": 0.1, "GCrs": 12.0,
                              "VZ": -flight.climb(t), "Yaw": 0.0, "U": 1})
    modes = np.array([T0_US + 100_000, T0_US + 20_000_000, T0_US + int((duration_s - 20) * 1e6)])
    w.add_messages(F["MODE"], {"TimeUS": modes, "Mode": [0, 5, 9], "ModeNum": [0, 5, 9], "Rsn": [0, 1, 1]})


def add_startup(w: DataFlashWriter) -> None:
    w.add_params(T0_US + 10, {
        "FRAME_CLASS": 1, "FRAME_TYPE": 1, "SCHED_LOOP_RATE": 400, "LOG_BITMASK": 962558,
        "INS_GYRO_FILTER": 20, "INS_ACCEL_FILTER": 20, "INS_FAST_SAMPLE": 7, "INS_RAW_LOG_OPT": 1,
        "INS_LOG_BAT_MASK": 7, "INS_LOG_BAT_OPT": 0, "INS_LOG_BAT_CNT": BATCH_SAMPLES,
        "INS_LOG_BAT_LGIN": 20, "INS_LOG_BAT_LGCT": 32, "INS_HNTCH_ENABLE": 0,
        "MOT_THST_HOVER": HOVER_THROTTLE, "MOT_PWM_MIN": 1000, "MOT_PWM_MAX": 2000,
        "BATT_MONITOR": 4, "BATT_CAPACITY": 5200,
    }, {"LOG_BITMASK": 176126, "INS_LOG_BAT_MASK": 0, "INS_RAW_LOG_OPT": 0})
    fws = "ArduCopter V4.3.6 (0c5e999c)"
    texts = [fws, "ChibiOS: 66e5de0d", "CubeOrange 00000000 00000000 00000000", "RC Protocol: SBUS",
             "Frame: QUAD/X"] + [f"EKF3 IMU{i} is using GPS" for i in range(3)]
    for k, text in enumerate(texts):
        w.add_text(T0_US + 50_000 + k * 300_000 + (3_000_000 if "EKF" in text else 0), text)
    w.add_messages(F["VER"], {"TimeUS": [T0_US + 50_020], "BT": 10, "BST": 5009, "Maj": 4, "Min": 3, "Pat": 6,
                              "FWT": 255, "GH": 207_526_300, "FWS": fws, "APJ": 140})


def build_log(minutes: float, seed: int = 1) -> DataFlashWriter:
    duration_s = minutes * 60
    if duration_s < 60:
        raise ValueError("a flight needs at least one minute (take-off, hover, landing)")
    rng, flight, writer = np.random.default_rng(seed), Flight(duration_s), DataFlashWriter()
    add_startup(writer)
    add_inertial(writer, rng, flight, duration_s)
    add_slow(writer, rng, flight, duration_s)
    return writer


def check_log(path: Path, formats: dict[int, int], sample_mb: float) -> str:
    """Walk every header, then read the first ``sample_mb`` MB with pymavlink; raises on any defect."""
    from pymavlink import DFReader

    data, ofs, cut, n = path.read_bytes(), 0, 0, 0
    while ofs < len(data):
        if data[ofs] != HEAD1 or data[ofs + 1] != HEAD2 or data[ofs + 2] not in formats:
            raise RuntimeError(f"bad message header at offset {ofs}")
        ofs, n = ofs + formats[data[ofs + 2]], n + 1
        cut = ofs if ofs <= sample_mb * 1e6 else cut
    if ofs != len(data):
        raise RuntimeError("last message is truncated")
    with tempfile.TemporaryDirectory() as tmp:
        sample = Path(tmp) / "sample.bin"
        sample.write_bytes(data[:cut])
        noise, seen = io.StringIO(), 0
        with contextlib.redirect_stdout(noise), contextlib.redirect_stderr(noise):
            with DFReader.DFReader_binary(str(sample), zero_time_base=False) as reader:
                while (m := reader.recv_msg()) is not None:
                    seen += 1 if m.get_type() != "BAD_DATA" else 0
                end = reader.offset
    if noise.getvalue() or end != cut:
        raise RuntimeError(f"pymavlink complained: {noise.getvalue()[:500]!r} (stopped at {end} of {cut})")
    return f"{n} headers valid; pymavlink read {seen} messages of the first {cut} bytes, no bad data"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--minutes", type=float, default=4.5)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--check", type=float, nargs="?", const=8.0, default=None, metavar="MB")
    args = parser.parse_args(argv)
    if args.minutes < 1:
        parser.error("--minutes must be at least 1 (take-off, hover, landing)")
    started = time.perf_counter()
    writer = build_log(args.minutes, args.seed)
    built = time.perf_counter()
    size = writer.write(args.out)
    done = time.perf_counter()
    counts = writer.message_counts()
    print(f"{args.out}: {size} bytes ({size / 1e6:.1f} MB, {size / 2**20:.1f} MiB), "
          f"{sum(counts.values())} messages")
    print(f"built in {built - started:.2f} s, written in {done - built:.2f} s")
    print(" ".join(f"{name}={count}" for name, count in sorted(counts.items())))
    if args.check is not None:
        print(check_log(args.out, {f.type_id: f.length for f in writer.formats}, args.check))
    return 0


if __name__ == "__main__":
    sys.exit(main())
