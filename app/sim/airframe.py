"""Simulated airframes: motor layout, mass, propellers, IMUs and the identity their logs carry.

Geometry is body FRD (x forward, y right, z down), metres, with the origin at the centre of gravity.
Motor numbers, angles and spin directions are ArduPilot's (AP_MotorsMatrix, frame type X): motor k is
output channel k. Everything that differs between two airframes of one model (residual prop balance,
motor mount tilt, sensor noise and clocks, board serial) is drawn from the airframe's own seed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
FrameName = Literal["quad", "hexa", "octo"]
GRAVITY = 9.80665
PAPER_FLEET = 0x9A9E2  # the fleet seed the paper's quadrotor is drawn from: an airframe of its own


@dataclass(frozen=True)
class Frame:
    name: FrameName
    frame_class: int  # FRAME_CLASS; FRAME_TYPE is 1 (X) for all
    label: str  # as ArduPilot prints it in "Frame: QUAD/X"
    angles_deg: tuple[float, ...]  # motor k's bearing from the nose, positive to the right
    yaw_factors: tuple[int, ...]  # ArduPilot's: +1 the prop turns counter-clockwise seen from above

    @property
    def rotors(self) -> int:
        return len(self.angles_deg)


FRAMES: dict[str, Frame] = {
    "quad": Frame("quad", 1, "QUAD", (45, -135, -45, 135), (1, 1, -1, -1)),
    "hexa": Frame("hexa", 2, "HEXA", (90, -90, -30, 150, 30, -150), (-1, 1, -1, 1, 1, -1)),
    "octo": Frame("octo", 3, "OCTA", (22.5, -157.5, 67.5, 157.5, -22.5, -112.5, -67.5, 112.5),
                  (-1, -1, 1, 1, 1, 1, -1, -1)),
}


@dataclass(frozen=True)
class Model:
    """What all airframes of one type share (a 450 mm quad on 10" props, and larger siblings)."""

    mass_kg: float
    kf: float  # thrust coefficient K_f, N/(rad/s)^2 (paper eq 1)
    omega_max_rad_s: float  # full-throttle rotor speed: K_f * omega_max^2 is one rotor's maximum thrust
    arm_m: float  # motor axis to centre of gravity, horizontally
    hub_height_m: float  # rotor plane above the centre of gravity
    inertia_kgm2: tuple[float, float, float]
    drag_n_per_mps: float  # rotor and body drag per m/s of airspeed
    torque_ratio_m: float  # rotor drag torque per newton of thrust
    power_w_per_n15: float  # electrical power per rotor / thrust^1.5 (momentum theory, FM 0.55, 75 %)
    capacity_mah: float
    cells: int


MODELS: dict[str, Model] = {
    "quad": Model(1.5, 1.0e-5, 980.0, 0.225, 0.04, (0.015, 0.015, 0.028), 0.30, 0.016, 6.9, 5200, 3),
    "hexa": Model(2.6, 1.2e-5, 960.0, 0.275, 0.05, (0.045, 0.045, 0.085), 0.45, 0.017, 6.3, 8000, 4),
    "octo": Model(3.8, 1.4e-5, 940.0, 0.350, 0.06, (0.100, 0.100, 0.190), 0.60, 0.018, 5.6, 10000, 6),
}


@dataclass(frozen=True)
class Imu:
    """One accelerometer/gyro chip of the flight controller."""

    rate_hz: float  # the backend sample rate by the autopilot's clock (nominal times its clock error)
    position_m: tuple[float, float, float]  # relative to the centre of gravity
    vibration_gain: tuple[float, float, float]  # share of the board's vibration this chip's mount passes
    accel_noise_density: float  # m/s^2/sqrt(Hz), white
    gyro_noise_density: float  # rad/s/sqrt(Hz)
    accel_bias_mps2: tuple[float, float, float]
    gyro_bias_rad_s: tuple[float, float, float]
    temperature_c: float
    phase_us: float  # first raw sample after boot, microseconds


@dataclass(frozen=True)
class Props:
    """The propellers fitted: each rotor's residual static imbalance in g*mm and its angle on the hub."""

    imbalance_gmm: tuple[float, ...]
    angle_rad: tuple[float, ...]


@dataclass(frozen=True)
class Airframe:
    name: str
    sysid: int
    board: str
    board_serial: str  # three 8-digit hex words, as ArduPilot prints the MCU's unique id
    frame: Frame
    model: Model
    mass_kg: float
    kf: float
    motor_gain: tuple[float, ...]  # each motor+prop's K_f relative to the nominal one
    disk_tilt_rad: tuple[float, ...]  # rotor plane tilt: motor mount tolerance and arm dihedral
    disk_tilt_azimuth_rad: tuple[float, ...]
    blade_pass_ripple: float  # 2/rev thrust ripple of a 2-blade prop passing over its arm, fraction
    frame_noise_density: tuple[float, float, float]  # broadband vibration at hover per axis, m/s^2/sqrt(Hz)
    cg_offset_m: tuple[float, float]
    imus: tuple[Imu, ...]
    props: Props
    imu_filter_hz: float = 20.0  # INS_ACCEL_FILTER and INS_GYRO_FILTER (ArduPilot's default for both)

    @property
    def rotor_positions_m(self) -> F64:
        """(rotors, 3) hub positions relative to the centre of gravity."""
        a = np.radians(np.asarray(self.frame.angles_deg))
        pos = np.stack([self.model.arm_m * np.cos(a), self.model.arm_m * np.sin(a),
                        np.full(a.size, -self.model.hub_height_m)], axis=1)
        pos[:, :2] -= np.asarray(self.cg_offset_m)
        return pos

    @property
    def hover_omega_rad_s(self) -> float:
        """Mean rotor speed in hover, from weight and K_f (paper eq 1)."""
        return float(np.sqrt(self.mass_kg * GRAVITY / (self.frame.rotors * self.kf)))

    @property
    def hover_throttle(self) -> float:
        """Share of full thrust needed to hover (MOT_THST_HOVER)."""
        return (self.hover_omega_rad_s / self.model.omega_max_rad_s) ** 2

    def with_props(self, props: Props) -> Airframe:
        return replace(self, props=props)


def draw_props(rng: np.random.Generator, rotors: int) -> Props:
    """A set of new, balanced props: 0.1-0.4 g*mm each (a well-balanced 10" prop), random angles."""
    return Props(tuple(rng.uniform(0.1, 0.4, rotors).round(3).tolist()),
                 tuple(rng.uniform(0, 2 * np.pi, rotors).tolist()))


def _vector(rng: np.random.Generator, sigma: float) -> tuple[float, float, float]:
    x, y, z = rng.normal(0, sigma, 3).tolist()
    return (x, y, z)


def _vector_around(rng: np.random.Generator, base: tuple[float, float, float], spread: float
                   ) -> tuple[float, float, float]:
    x, y, z = (np.asarray(base) * rng.uniform(1 - spread, 1 + spread, 3)).tolist()
    return (x, y, z)


def _imus(rng: np.random.Generator, sample_rate_hz: float) -> tuple[Imu, ...]:
    board_xy = rng.uniform(-0.015, 0.015, 2)  # the flight controller is never exactly at the CG
    out = []
    for i, (accel_density, gyro_density) in enumerate(((1.0e-3, 7e-5), (2.3e-3, 1.2e-4), (2.8e-3, 1.5e-4))):
        scale = rng.uniform(0.8, 1.25)
        out.append(Imu(
            rate_hz=sample_rate_hz * (1 + rng.uniform(-0.015, 0.015)),  # sensor oscillator tolerance
            position_m=(float(board_xy[0] + 0.004 * i), float(board_xy[1] - 0.003 * i), -0.03),
            vibration_gain=_vector_around(rng, (1.0, 1.0, 1.0), 0.25),
            accel_noise_density=accel_density * scale, gyro_noise_density=gyro_density * scale,
            accel_bias_mps2=_vector(rng, 0.08), gyro_bias_rad_s=_vector(rng, 0.002),
            temperature_c=float(rng.uniform(38, 48)), phase_us=float(rng.uniform(0, 1e6 / sample_rate_hz)),
        ))
    return tuple(out)


def make_airframe(
    frame: FrameName = "quad", *, number: int = 1, fleet_seed: int = 0, mass_kg: float | None = None,
    kf: float | None = None, sample_rate_hz: float = 2000.0,
) -> Airframe:
    """Airframe ``number`` (1..255, also its SYSID_THISMAV) of the fleet drawn from ``fleet_seed``."""
    if not 1 <= number <= 255:
        raise ValueError("airframe number must be 1..255 (it is the MAVLink system id)")
    model = MODELS[frame]
    rng = np.random.default_rng([fleet_seed, number, list(FRAMES).index(frame), 0x5EED])
    rotors = FRAMES[frame].rotors
    serial = " ".join(f"{w:08X}" for w in rng.integers(0, 2**32, 3, dtype=np.uint64).tolist())
    return Airframe(
        name=f"{frame}-{number:02d}", sysid=number, board="CubeOrange", board_serial=serial,
        frame=FRAMES[frame], model=model, mass_kg=model.mass_kg if mass_kg is None else mass_kg,
        kf=model.kf if kf is None else kf,
        motor_gain=tuple((1 + rng.normal(0, 0.02, rotors)).tolist()),
        disk_tilt_rad=tuple(np.radians(rng.uniform(1.0, 3.0, rotors)).tolist()),
        disk_tilt_azimuth_rad=tuple(rng.uniform(0, 2 * np.pi, rotors).tolist()),
        blade_pass_ripple=float(rng.uniform(0.01, 0.03)),
        # z strongest, as in real hover logs (VIBE about 3, 5 and 9 m/s^2 on a healthy 450 mm quad)
        frame_noise_density=_vector_around(rng, (0.06, 0.08, 0.2), 0.2),
        cg_offset_m=(float(rng.normal(0, 0.004)), float(rng.normal(0, 0.003))),
        imus=_imus(rng, sample_rate_hz), props=draw_props(rng, rotors),
    )


def paper_airframe(sample_rate_hz: float = 2000.0) -> Airframe:
    """The quadrotor of the paper's Table 1: m = 1.5 kg, K_f = 1e-6 N/(rad/s)^2."""
    base = make_airframe("quad", number=1, fleet_seed=PAPER_FLEET, sample_rate_hz=sample_rate_hz)
    # K_f = 1e-6 puts hover at 1936 rad/s per rotor; full thrust at the quad's hover share of 0.38
    model = replace(base.model, omega_max_rad_s=1936.5 / np.sqrt(0.38), kf=1e-6)
    return replace(base, name="paper-quad", model=model, mass_kg=1.5, kf=1e-6)
