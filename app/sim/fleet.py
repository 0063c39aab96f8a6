"""A simulated fleet: several airframes, each flown many times over weeks, with a ``truth.json`` label per
flight. Airframe 1 stays healthy, airframe 2 chips a propeller at flight k and it gets worse, airframe 3
gets a new set of props (a new healthy state); any further airframes stay healthy."""

from __future__ import annotations

import json
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import SimulationError
from app.sim.airframe import draw_props, make_airframe
from app.sim.flight_plan import HoverMode
from app.sim.simulator import DEFAULT_START, FlightOptions, FlightSummary, simulate_flight

HEALTHY, CHIPPED, SWAPPED = "stays healthy", "chipped propeller", "props swapped"


@dataclass(frozen=True)
class FleetSummary:
    directory: str
    flights: list[FlightSummary]
    truth: dict[str, Any]

    def line(self) -> str:
        scenarios = ", ".join(f"{a['name']} {a['scenario']}" for a in self.truth["airframes"])
        size = sum(f.size_bytes for f in self.flights) / 1e6
        return (f"{self.directory}: {len(self.flights)} flights of {len(self.truth['airframes'])} airframes "
                f"({size:.0f} MB; {scenarios}), labels in truth.json")


def _role(index: int) -> str:
    return {1: CHIPPED, 2: SWAPPED}.get(index, HEALTHY)


def simulate_fleet(
    directory: str | Path, airframes: int, flights: int, seed: int = 0, *, duration_s: float = 90.0,
    imu_rate_hz: int = 400, batch: bool = False, start_utc: datetime = DEFAULT_START,
) -> FleetSummary:
    """Write ``airframes`` x ``flights`` logs and ``truth.json`` into ``directory``."""
    if not 1 <= airframes <= 255:
        raise SimulationError("--airframes must be 1..255")
    if not 1 <= flights <= 1000:
        raise SimulationError("--flights must be 1..1000")
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise SimulationError(f"cannot create {out}: {err.strerror}") from None
    event_flight = min(flights - 1, max(1, flights // 2))  # the chip or the prop swap happens here
    records, summaries, frames = [], [], []
    for index in range(airframes):
        role = _role(index)
        rng = np.random.default_rng([seed, index, 0xF1EE7])
        airframe = make_airframe("quad", number=index + 1, fleet_seed=seed)
        frames.append({"name": airframe.name, "sysid": airframe.sysid,
                       "board_id": airframe.board_serial.replace(" ", ""),
                       "frame": f"{airframe.frame.label}/X", "scenario": role})
        rotor = int(rng.integers(1, airframe.frame.rotors + 1))
        # a few-mm chip of a tip: 12-20 g*mm; smaller ones hide in how healthy flights differ (docs/method.md)
        first_chip = float(rng.uniform(12.0, 20.0))
        day = float(rng.uniform(0, 2))
        hover_mode: HoverMode = "poshold" if rng.random() < 0.3 else "loiter"  # the pilot's habit
        for flight in range(flights):
            notes: list[str] = []
            if role == SWAPPED and flight == event_flight:
                airframe = airframe.with_props(draw_props(rng, airframe.frame.rotors))
                notes.append("props swapped: a new set of healthy props")
            imbalance = 0.0
            if role == CHIPPED and flight >= event_flight:
                imbalance = round(min(60.0, first_chip * 1.35 ** (flight - event_flight)), 2)
                notes.append("propeller chipped" if flight == event_flight else "chipped propeller, worse")
            start = start_utc + timedelta(days=day, hours=float(rng.uniform(0, 9)))
            day += float(rng.uniform(1.5, 4.5))  # flights spread over weeks
            options = FlightOptions(
                duration_s=round(duration_s * float(rng.uniform(0.9, 1.25)), 1),
                seed=int(rng.integers(2**31)),
                imbalance_gmm=imbalance, rotor=rotor, imu_rate_hz=imu_rate_hz, batch=batch,
                start_utc=start.replace(microsecond=0), altitude_m=round(float(rng.uniform(5, 12)), 1),
                hover_mode=hover_mode, translate=bool(rng.random() < 0.3) and duration_s >= 90,
                wind_mps=round(float(rng.uniform(0.5, 3.0)), 1),
            )
            name = f"{airframe.name}_{flight + 1:03d}.bin"
            summary = simulate_flight(out / name, options, airframe)
            summaries.append(summary)
            records.append({
                "file": name, "airframe": airframe.name, "board_id": summary.board_id,
                "sysid": airframe.sysid, "flight": flight + 1, "start_utc": summary.start_utc.isoformat(),
                "label": "damaged" if imbalance else "healthy", "imbalance_gmm": imbalance,
                "rotor": rotor if imbalance else None, "notes": notes,
                "prop_imbalance_gmm": list(airframe.props.imbalance_gmm),
                "hover_windows_s": [[round(a, 2), round(b, 2)] for a, b in summary.hovers_s],
                "duration_s": summary.duration_s, "model": summary.model,
            })
    truth = {"generator": "propwatch simulate-fleet", "seed": seed, "imbalance_unit": "g*mm",
             "airframes": frames, "flights": records}
    (out / "truth.json").write_text(json.dumps(truth, indent=2) + "\n")
    return FleetSummary(str(out), summaries, truth)
