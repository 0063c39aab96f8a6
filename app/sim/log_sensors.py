"""Inertial messages: IMU (every instance on each logging tick), VIBE, the batch sampler's ISBH/ISBD,
and raw ACC/GYR at the sensor rate."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from app.sim.dataflash_writer import ARDUCOPTER_4_3 as F
from app.sim.dataflash_writer import DataFlashWriter
from app.sim.log_context import LOOP_HZ, LogContext

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
FIFO_LATENCY_US = 120.0  # the newest sample a loop tick can use is this old
BATCH_COUNT, BATCH_ROWS, PUSH_INTERVAL_US = 1024, 32, 20_000  # INS_LOG_BAT_CNT, 32 per ISBD, _LGIN
ACCEL, GYRO = 0, 1
BATCH_MUL = {ACCEL: 128, GYRO: 938}  # Invensense drivers: INT16_MAX / (26 g) and INT16_MAX / radians(2000)


def _raw_index(ctx: LogContext, instance: int, boot_us: F64) -> I64:
    """Index of each instance's newest raw sample at or before ``boot_us``."""
    imu = ctx.airframe.imus[instance]
    out: I64 = np.floor((boot_us - imu.phase_us) * imu.rate_hz / 1e6).astype(np.int64)
    return out


def _raw_time_s(ctx: LogContext, instance: int, index: I64) -> F64:
    imu = ctx.airframe.imus[instance]
    return np.asarray((imu.phase_us + index * (1e6 / imu.rate_hz) - ctx.boot_us) / 1e6, np.float64)


def add_imu(w: DataFlashWriter, ctx: LogContext) -> None:
    """IMU: the low-passed accel and gyro of every instance, all stamped with the tick that logs them."""
    ticks = ctx.ticks(ctx.imu_rate_hz)
    imus = ctx.airframe.imus
    tick_us = ctx.us(ticks).astype(np.float64)
    sample_s = [_raw_time_s(ctx, i, _raw_index(ctx, i, tick_us - FIFO_LATENCY_US)) for i in range(len(imus))]
    acc, gyr = ctx.chain.imu(ticks, sample_s, ctx.imu_rate_hz)
    warming = 2.0 * (1 - np.exp(-ticks / 300))  # the IMU heater and the electronics warm up
    temp = np.array([imu.temperature_c for imu in imus]) + warming[:, None]
    temp += ctx.rng.normal(0, 0.01, temp.shape)
    rate = np.array([imu.rate_hz for imu in imus])
    w.add_messages(F["IMU"], {
        "TimeUS": np.repeat(ctx.us(ticks), len(imus)), "I": np.tile(np.arange(len(imus)), ticks.size),
        "GyrX": gyr[..., 0].ravel(), "GyrY": gyr[..., 1].ravel(), "GyrZ": gyr[..., 2].ravel(),
        "AccX": acc[..., 0].ravel(), "AccY": acc[..., 1].ravel(), "AccZ": acc[..., 2].ravel(),
        "EG": 0, "EA": 0, "T": temp.ravel(), "GH": 1, "AH": 1,
        "GHz": np.tile(np.rint(4 * rate), ticks.size), "AHz": np.tile(np.rint(2 * rate), ticks.size),
    })


def add_vibe(w: DataFlashWriter, ctx: LogContext) -> None:
    t = ctx.ticks(10, start_s=0.0105)
    for i in range(len(ctx.airframe.imus)):
        vibe = ctx.chain.vibe(i, t)
        w.add_messages(F["VIBE"], {"TimeUS": ctx.us(t, 600 + i), "IMU": i, "VibeX": vibe[:, 0],
                                   "VibeY": vibe[:, 1], "VibeZ": vibe[:, 2], "Clip": 0})


def _batch_sequence(count: int, mask: int, instances: int) -> tuple[I64, I64]:
    """(type, instance) of each batch, in the order ArduPilot's BatchSampler rotates through them."""
    chosen = [i for i in range(instances) if mask & (1 << i)]
    kind, instance, kinds, owners = ACCEL, chosen[0], [], []
    for _ in range(count):
        if kind == ACCEL:  # after the accels of an instance come its gyros
            kind = GYRO
        else:
            kind, instance = ACCEL, chosen[(chosen.index(instance) + 1) % len(chosen)]
        kinds.append(kind)
        owners.append(instance)
    return np.array(kinds, np.int64), np.array(owners, np.int64)


def add_batches(w: DataFlashWriter, ctx: LogContext, mask: int = 1) -> None:
    """ISBH/ISBD: 1024 raw (pre-filter) samples of one sensor, pushed 32 to an ISBD every 20 ms.

    A batch is collected from the first sample after the previous batch's last push; its header goes
    out once 32 samples are in, so batches follow each other every 32 pushes.
    """
    # a push needs 32 new samples and 20 ms since the last one; pushes happen on loop ticks
    slowest = min(imu.rate_hz for imu in ctx.airframe.imus)
    tick_us = 1e6 / LOOP_HZ
    row_us = max(PUSH_INTERVAL_US, int(np.ceil(BATCH_ROWS * 1e6 / slowest / tick_us) * tick_us))
    period_us = BATCH_ROWS * row_us
    first_us = 1_000_000.0
    count = int((ctx.plan.duration_s * 1e6 - first_us - period_us) // period_us)
    if count <= 0:
        return
    kinds, owners = _batch_sequence(count, mask, len(ctx.airframe.imus))
    starts = np.asarray(ctx.boot_us + first_us + np.arange(count) * float(period_us), np.float64)
    heads_s, sample_us, rates = np.empty(count), np.empty(count, np.int64), np.empty(count)
    x, y, z = (np.empty((count, BATCH_COUNT)) for _ in range(3))
    for i in np.unique(owners).tolist():
        mine = np.flatnonzero(owners == i)
        first = _raw_index(ctx, i, starts[mine]) + 1
        t_s = _raw_time_s(ctx, i, (first[:, None] + np.arange(BATCH_COUNT)).ravel()).reshape(mine.size, -1)
        accel, gyro = (v.reshape(mine.size, BATCH_COUNT, 3) for v in ctx.chain.raw(i, t_s.ravel()))
        is_accel = (kinds[mine] == ACCEL)[:, None, None]
        values = np.where(is_accel, accel * BATCH_MUL[ACCEL], gyro * BATCH_MUL[GYRO])
        x[mine], y[mine], z[mine] = values[..., 0], values[..., 1], values[..., 2]
        sample_us[mine] = np.rint(t_s[:, 0] * 1e6 + ctx.boot_us).astype(np.int64)
        heads_s[mine] = np.ceil(t_s[:, BATCH_ROWS] * LOOP_HZ) / LOOP_HZ  # the tick after 32 samples are in
        rates[mine] = ctx.airframe.imus[i].rate_hz
    seq = np.arange(count) % 65536
    w.add_messages(F["ISBH"], {"TimeUS": ctx.us(heads_s), "N": seq, "type": kinds, "instance": owners,
                               "mul": [BATCH_MUL[k] for k in kinds.tolist()], "smp_cnt": BATCH_COUNT,
                               "SampleUS": sample_us, "smp_rate": rates})
    row = np.arange(BATCH_ROWS)
    rows_us = ctx.us(heads_s)[:, None] + 5 + (row * row_us).astype(np.uint64)

    def packed(v: F64) -> npt.NDArray[np.int16]:
        # the sampler stores multiplier * value in an int16_t: truncation toward zero
        return np.clip(np.trunc(v), -32768, 32767).astype(np.int16).reshape(count * BATCH_ROWS, 32)

    w.add_messages(F["ISBD"], {"TimeUS": rows_us.ravel(), "N": np.repeat(seq, BATCH_ROWS),
                               "seqno": np.tile(row, count), "x": packed(x), "y": packed(y),
                               "z": packed(z)})


def add_raw(w: DataFlashWriter, ctx: LogContext) -> None:
    """ACC and GYR: every raw sample of every IMU (LOG_BITMASK IMU_RAW), stamped when read (1 kHz)."""
    for i, imu in enumerate(ctx.airframe.imus):
        n = int(ctx.plan.duration_s * imu.rate_hz) - 2
        index = _raw_index(ctx, i, np.array([ctx.boot_us + 1e3])) + 1 + np.arange(n)
        t_s = _raw_time_s(ctx, i, index)
        accel, gyro = ctx.chain.raw(i, t_s)
        sample_us = ctx.us(t_s)
        read_us = (np.ceil(sample_us / 1000) * 1000 + 40 + 3 * i).astype(np.uint64)
        for fmt, values, cols in ((F["ACC"], accel, ("AccX", "AccY", "AccZ")),
                                  (F["GYR"], gyro, ("GyrX", "GyrY", "GyrZ"))):
            w.add_messages(fmt, {"TimeUS": read_us, "I": i, "SampleUS": sample_us,
                                 **{c: values[:, k] for k, c in enumerate(cols)}})
