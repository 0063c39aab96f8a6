"""The labelled airframes the evaluation and the prior are measured on: real ones from realdata, and a
simulated fleet whose flights differ the way real ones do (wind, payload, air density, vibration,
regime).

An airframe with a single healthy flight gets its halves as two healthy flights (the accelerometer of
each half only): they show the spread within one flight, not between flights, and are labelled so.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from app.logs import FlightLog, read_log
from app.logs.model import AccelStream

REAL = {
    "propcut": (
        ["propcut/good_prop_hover_1.BIN", "propcut/good_prop_hover_2.BIN",
         "propcut/good_prop_straight_line_1.BIN"],
        ["propcut/5_mm_cut_hover_1.BIN", "propcut/10_mm_cut_hover_1.BIN", "propcut/20_mm_cut_hover_1.BIN",
         "propcut/25_mm_cut_hover_1.BIN", "propcut/25_mm_cut_straight_line_1.BIN"],
    ),
    "octo": (["octo/octo_healthy_02.BIN"], ["octo/octo_cut35mm_07.BIN"]),
    "csv quad": (["csv/quadcarbono_M1_Hnominal_corto_inertial.csv"],
                 ["csv/quadcarbono_M1_Hasymm164_inertial.csv"]),
    "csv quad 1 kg": (["csv/quadcarbono_1000_M1_Hnominal_1000g_inertial.csv"],
                      ["csv/quadcarbono_1000_M1_Hasymm164_1000g_inertial.csv"]),
    "csv hexa": (["csv/hexaF550_M1_Hnominal_inertial.csv"], ["csv/hexaF550_M1_Hasymm10_inertial.csv"]),
}


@dataclass
class Airframe:
    name: str
    healthy: dict[str, FlightLog]
    damaged: dict[str, FlightLog]
    halves: bool = False  # the healthy flights are the two halves of one flight
    whole: dict[str, FlightLog] = field(default_factory=dict)  # that flight, a baseline for the damaged ones
    notes: list[str] = field(default_factory=list)


def _crop(log: FlightLog, start_s: float, end_s: float) -> FlightLog:
    """The log with its accelerometer kept between the two times only."""
    def cut(stream: AccelStream) -> AccelStream:
        keep = (stream.t_s >= start_s) & (stream.t_s < end_s)
        return replace(stream, t_s=stream.t_s[keep], accel_mps2=stream.accel_mps2[keep])
    return replace(log, accel=[cut(s) for s in log.accel])


def halves(log: FlightLog, name: str, steady: list[tuple[float, float]]) -> dict[str, FlightLog]:
    """Two logs of one flight, split where half of its steady time has passed."""
    total = sum(b - a for a, b in steady)
    seen, split = 0.0, log.duration_s / 2
    for a, b in steady:
        if seen + (b - a) >= total / 2:
            split = a + (total / 2 - seen)
            break
        seen += b - a
    return {f"{name} (first half)": _crop(log, 0.0, split),
            f"{name} (second half)": _crop(log, split, log.duration_s + 1.0)}


def real_airframes(realdata: Path) -> list[Airframe]:
    from app.analysis.hover import hover_windows

    out = []
    for name, (healthy, damaged) in REAL.items():
        hl = {Path(p).stem: read_log(realdata / p) for p in healthy}
        dl = {Path(p).stem: read_log(realdata / p) for p in damaged}
        frame = Airframe(name, hl, dl)
        if len(hl) == 1:
            (stem, log), = hl.items()
            steady = [(w.start_s, w.end_s) for w in hover_windows(log)]
            frame.healthy, frame.halves, frame.whole = halves(log, stem, steady), True, hl
        out.append(frame)
    return out


def sim_airframe(flights: int, seed: int, imu_rate_hz: int, folder: Path) -> Airframe:
    """One simulated quad: ``flights`` healthy flights and as many with a chipped prop (5-20 g*mm on one
    rotor), each flight with its own wind, payload, air density, frame vibration and regime; the logs are
    written to ``folder`` once and read from there after."""
    from app.sim.simulator import FlightOptions, simulate_flight

    rng = np.random.default_rng(seed)
    where = folder
    where.mkdir(parents=True, exist_ok=True)
    healthy, damaged = {}, {}
    for k in range(2 * flights):
        is_damaged = k >= flights
        options = FlightOptions(
            duration_s=90.0, seed=seed * 1000 + k, airframe=1, fleet_seed=seed, imu_rate_hz=imu_rate_hz,
            wind_mps=round(float(rng.uniform(0.5, 6.0)), 1),
            mass_kg=round(float(1.5 * rng.uniform(0.9, 1.25)), 3),  # payload and battery
            kf=float(1e-5 * rng.uniform(0.95, 1.05)),  # air density: temperature and altitude
            vibration_scale=round(float(rng.uniform(0.75, 1.35)), 2),  # mounts, battery, temperature
            translate=bool(rng.random() < 0.5),
            imbalance_gmm=round(float(rng.uniform(5.0, 20.0)), 1) if is_damaged else 0.0,
            rotor=int(rng.integers(1, 5)),
        )
        path = where / f"sim{seed}_{imu_rate_hz}hz_{k:02d}.bin"
        if not path.exists():
            simulate_flight(path, options)
        name = f"{'damaged' if is_damaged else 'healthy'} {k:02d} ({options.imbalance_gmm:g} g*mm)"
        (damaged if is_damaged else healthy)[name] = read_log(path)
    return Airframe(f"sim quad {imu_rate_hz} Hz, fleet {seed}", healthy, damaged)


def sim_fleets(flights: int, seeds: list[int], folder: Path) -> list[Airframe]:
    """A simulated quad at 25 and at 400 Hz per seed (each seed its own airframe and conditions)."""
    return [sim_airframe(flights, seed, rate, folder) for seed in seeds for rate in (25, 400)]


def seed_list(text: str) -> list[int]:
    """``1-6`` or ``1,2,7``: the simulated fleets to use."""
    out: list[int] = []
    for part in text.split(","):
        first, _, last = part.partition("-")
        out += list(range(int(first), int(last or first) + 1))
    return out
