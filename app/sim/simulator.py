"""One simulated flight from options to a DataFlash file: `propwatch simulate` without its arguments."""

from __future__ import annotations

from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Literal

import numpy as np

from app.errors import SimulationError
from app.sim.airframe import Airframe, FrameName, make_airframe, paper_airframe
from app.sim.flight_plan import HoverMode, make_plan
from app.sim.log_context import LogContext
from app.sim.log_file import build_log
from app.sim.paper_model import PaperModel
from app.sim.physics import Wind, fly
from app.sim.sensors import ACCEL_RANGE_MPS2, SensorChain
from app.sim.vibration import Damage, imbalance_kgm

ModelName = Literal["physical", "paper"]
IMU_RATES = (25, 50, 100, 200, 400)  # IMU is logged at 25 Hz, or on every tick of a 50..400 Hz loop
DEFAULT_START = datetime(2024, 6, 3, 9, 0, tzinfo=UTC)


@dataclass(frozen=True)
class FlightOptions:
    duration_s: float = 120.0
    seed: int = 0
    imbalance_gmm: float = 0.0  # extra static imbalance on ``rotor``, g*mm
    rotor: int = 1  # ArduPilot motor number
    model: ModelName = "physical"
    frame: FrameName = "quad"
    airframe: int = 1  # which airframe of the fleet drawn from fleet_seed (board serial, SYSID, props)
    fleet_seed: int = 0
    imu_rate_hz: int = 400
    batch: bool = False
    raw_imu: bool = False
    start_utc: datetime = DEFAULT_START
    altitude_m: float = 8.0
    hover_mode: HoverMode = "loiter"
    translate: bool = False
    wind_mps: float = 2.0
    mass_kg: float | None = None
    kf: float | None = None
    sample_rate_hz: float = 2000.0  # accelerometer backend rate (INS_FAST_SAMPLE), 1-8 kHz
    vibration_scale: float = 1.0  # times the airframe's broadband frame vibration: imbalance against noise


@dataclass(frozen=True)
class FlightSummary:
    path: str
    size_bytes: int
    messages: int
    duration_s: float
    airframe: str
    board_id: str
    sysid: int
    start_utc: datetime
    hovers_s: tuple[tuple[float, float], ...]  # planned hover stretches, seconds since log start
    hover_rotor_hz: tuple[float, ...]  # each rotor's mean speed in the first hover
    imbalance_gmm: float
    rotor: int
    model: ModelName

    def line(self) -> str:
        """The one-line report of `propwatch simulate`."""
        if self.model == "paper":
            state = "fault parameters" if self.imbalance_gmm else "healthy parameters"
        else:
            state = f"rotor {self.rotor} +{self.imbalance_gmm:g} g*mm" if self.imbalance_gmm else "healthy"
        hovers = ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in self.hovers_s)
        rotor_hz = self.hover_rotor_hz[self.rotor - 1]
        return (f"{self.path}: {self.size_bytes / 1e6:.1f} MB, {self.messages} messages, "
                f"{self.duration_s:.0f} s, {self.airframe} ({self.board_id}), {self.model} model, {state}, "
                f"hover {hovers}, rotor {self.rotor} at {rotor_hz:.1f} Hz")


def _check(options: FlightOptions, airframe: Airframe) -> None:
    if options.imu_rate_hz not in IMU_RATES:
        rates = ", ".join(map(str, IMU_RATES))
        raise SimulationError(f"--imu-rate {options.imu_rate_hz}: must be one of {rates}")
    rotors = airframe.frame.rotors
    if not 1 <= options.rotor <= rotors:
        raise SimulationError(f"--rotor {options.rotor}: a {airframe.frame.name} has motors 1..{rotors}")
    if options.imbalance_gmm < 0:
        raise SimulationError("--imbalance must be >= 0 g*mm")
    if not 1000 <= options.sample_rate_hz <= 8000:
        raise SimulationError("--sample-rate must be 1000..8000 Hz")
    if not 0 <= options.wind_mps <= 10:
        raise SimulationError("--wind must be 0..10 m/s")
    if not 0 <= options.vibration_scale <= 10:
        raise SimulationError("vibration_scale must be 0..10")
    if not 0.15 <= airframe.hover_throttle <= 0.75:
        share = 100 * airframe.hover_throttle
        raise SimulationError(f"this airframe needs {share:.0f} % of its thrust to hover (15-75 % flies): "
                              "change --mass or --kf")
    # the raw accelerometer must stay within its +-16 g: the rotating force of the worst rotor plus 1 g
    peak = np.abs(imbalance_kgm(airframe, Damage(options.rotor, options.imbalance_gmm))).max()
    if peak * airframe.hover_omega_rad_s**2 / airframe.mass_kg * 1.5 + 9.81 > ACCEL_RANGE_MPS2:
        raise SimulationError(f"--imbalance {options.imbalance_gmm:g} g*mm would shake the accelerometer "
                              "past its +-16 g range")


def simulate_flight(
    path: str | Path, options: FlightOptions, airframe: Airframe | None = None
) -> FlightSummary:
    """Simulate one flight and write it to ``path``. ``airframe`` overrides the one the options name."""
    if airframe is None:
        if options.model == "paper":
            if options.frame != "quad" or options.mass_kg is not None or options.kf is not None:
                raise SimulationError("--model paper flies the paper's quad (m = 1.5 kg, K_f = 1e-6): "
                                      "--frame, --mass and --kf do not apply")
            airframe = paper_airframe(options.sample_rate_hz)
        else:
            airframe = make_airframe(
                options.frame, number=options.airframe, fleet_seed=options.fleet_seed,
                mass_kg=options.mass_kg, kf=options.kf, sample_rate_hz=options.sample_rate_hz,
            )
    _check(options, airframe)
    if options.vibration_scale != 1.0:  # left alone at 1.0: the default flight stays byte for byte the same
        x, y, z, k = (*airframe.frame_noise_density, options.vibration_scale)
        airframe = replace(airframe, frame_noise_density=(x * k, y * k, z * k))
    streams = np.random.SeedSequence([options.seed, 0xF17E]).spawn(4)
    plan_rng, wind_rng, flight_rng, log_rng = (np.random.default_rng(s) for s in streams)
    plan = make_plan(plan_rng, options.duration_s, altitude_m=options.altitude_m,
                     hover_mode=options.hover_mode, translate=options.translate)
    wind = Wind(options.wind_mps * wind_rng.uniform(0.7, 1.0), wind_rng.uniform(0, 2 * np.pi),
                0.15 + 0.2 * options.wind_mps * wind_rng.uniform(0.7, 1.0))
    damage = Damage(options.rotor, options.imbalance_gmm, float(flight_rng.uniform(0, 2 * np.pi)))
    state = fly(airframe, plan, wind, flight_rng)
    paper = PaperModel(faulty=options.imbalance_gmm > 0) if options.model == "paper" else None
    chain = SensorChain(state, airframe, plan, damage, paper, flight_rng)
    boot_us = int(2_500_000 + log_rng.integers(0, 1_000_000))
    ctx = LogContext(airframe, plan, state, chain, log_rng, boot_us, options.start_utc, options.imu_rate_hz,
                     options.batch, options.raw_imu)
    writer = build_log(ctx)
    size = writer.write(path)
    first = plan.hovers[0]
    inside = (state.t_s >= first[0]) & (state.t_s < first[1])
    rotor_hz = tuple((state.omega_rad_s[inside].mean(axis=0) / (2 * np.pi)).round(2).tolist())
    return FlightSummary(
        str(path), size, sum(writer.message_counts().values()), plan.duration_s, airframe.name,
        airframe.board_serial.replace(" ", ""), airframe.sysid, options.start_utc, plan.hovers, rotor_hz,
        options.imbalance_gmm, options.rotor, options.model,
    )
