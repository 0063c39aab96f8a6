"""The IMU chain as ArduPilot has it: raw samples at the backend rate, the 2nd-order low-pass at
INS_ACCEL_FILTER / INS_GYRO_FILTER, and the main loop picking the newest filtered sample to log.

Nothing here runs a filter sample by sample. The rotor lines are sinusoids, so their filtered value is the
filter's complex response at the rotor frequency times the line, evaluated at the exact raw-sample times
the loop picks: that is how a 96 Hz line aliases to a few hertz at a 25 Hz IMU rate. Smooth flight
signals are filtered in the frequency domain on the flight's grid; noise is made with the spectrum the
filter and the decimation give it (aliases folded in).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cached_property

import numpy as np
import numpy.typing as npt

from app.sim.airframe import GRAVITY, Airframe
from app.sim.flight_plan import FlightPlan
from app.sim.noise import colored, through
from app.sim.paper_model import PaperModel
from app.sim.physics import GRID_HZ, FlightState
from app.sim.vibration import Damage, Vibration, vibration_at

F64 = npt.NDArray[np.float64]
C128 = npt.NDArray[np.complex128]

ACCEL_RANGE_MPS2 = 16 * GRAVITY  # +-16 g
ACCEL_LSB_MPS2 = ACCEL_RANGE_MPS2 / 32768
GYRO_LSB_RAD_S = np.radians(2000.0) / 32768
VIBE_FLOOR_HZ = 5.0  # ArduPilot's vibration level: RMS of accel minus its 5 Hz low-pass
LINE_CHUNK = 8192  # samples per pass of the rotor-line sum: its temporaries fit in the CPU cache


class LowPass2p:
    """ArduPilot's LowPassFilter2p (DigitalBiquadFilter::compute_params) as a frequency response.

    Its biquad is the bilinear transform of a 2nd-order Butterworth prewarped at the cutoff, so
    H(f) = 1 / (1 - u^2 + j sqrt(2) u) with u = tan(pi f / fs) / tan(pi fc / fs), exactly.
    """

    def __init__(self, cutoff_hz: float, sample_hz: float) -> None:
        self.sample_hz = sample_hz
        self._ohm = np.tan(np.pi * cutoff_hz / sample_hz)

    def parts(self, f: F64) -> tuple[F64, F64]:
        """Real and imaginary part of H at frequencies ``f`` (Hz, below sample_hz / 2)."""
        u = np.tan(np.pi * f / self.sample_hz) / self._ohm
        real = 1.0 - u * u
        den = real * real + 2.0 * u * u
        return real / den, -np.sqrt(2.0) * u / den

    def __call__(self, f: F64) -> C128:
        re, im = self.parts(np.abs(f))
        out: C128 = re + 1j * np.sign(f) * im
        return out


def folded_psd(response: LowPass2p, sample_hz: float, rate_hz: float) -> Callable[[F64], F64]:
    """PSD of unit white noise (1 per sqrt(Hz) up to sample_hz / 2), filtered, then picked at rate_hz."""
    table_f = np.linspace(0.0, rate_hz / 2, 2049)
    total = np.zeros_like(table_f)
    for k in range(int(sample_hz / rate_hz) + 2):
        for alias in (k * rate_hz + table_f, k * rate_hz - table_f) if k else (table_f,):
            inside = (alias >= 0) & (alias <= sample_hz / 2)
            re, im = response.parts(np.clip(np.abs(alias), 0, sample_hz / 2 * 0.999))
            total += np.where(inside, re * re + im * im, 0.0)
    return lambda f: np.interp(f, table_f, total)


class _Points:
    """Where arbitrary times (seconds since log start) fall on the grid."""

    def __init__(self, t_s: F64, n_grid: int) -> None:
        x = np.clip(t_s * GRID_HZ, 0.0, n_grid - 1.000001)
        self.i = x.astype(np.int64)
        self.w = (x - self.i)[:, None]
        self.nearest = np.rint(x).astype(np.int64)

    def at(self, grid: F64) -> F64:
        """Linear interpolation of grid columns, in cache-sized chunks."""
        out = np.empty((self.i.size, *grid.shape[1:]))
        for start in range(0, self.i.size, LINE_CHUNK):
            i, w = self.i[start : start + LINE_CHUNK], self.w[start : start + LINE_CHUNK]
            out[start : start + LINE_CHUNK] = grid[i] * (1.0 - w) + grid[i + 1] * w
        return out


class SensorChain:
    """Accelerometer and gyro values of every IMU of one simulated flight, filtered or raw."""

    def __init__(self, state: FlightState, airframe: Airframe, plan: FlightPlan, damage: Damage | None,
                 paper: PaperModel | None, rng: np.random.Generator) -> None:
        self.state, self.airframe, self.plan, self.paper, self.rng = state, airframe, plan, paper, rng
        self.sample_hz = float(np.mean([imu.rate_hz for imu in airframe.imus]))
        self.lpf = LowPass2p(airframe.imu_filter_hz, self.sample_hz)
        self.vibration: list[Vibration] = []
        for imu in airframe.imus:  # each chip's mount passes its own share of the board's vibration
            rigid = vibration_at(airframe, damage, imu.position_m)
            self.vibration.append(Vibration(rigid.accel * np.asarray(imu.vibration_gain), rigid.gyro))
        # broadband vibration (props, motors, airflow) grows with the power the rotors make
        self.frame_level = state.rotor_thrust_n.sum(axis=1, keepdims=True) / (airframe.mass_kg * GRAVITY)
        self._envelopes: dict[bool, npt.NDArray[np.float32]] = {}

    def _lever(self, instance: int) -> F64:
        """Extra specific force at an IMU off the centre of gravity from the body's rotation."""
        r = np.asarray(self.airframe.imus[instance].position_m)
        w = self.state.rates_rad_s
        out: F64 = np.cross(self.state.ang_acc_rad_s2, r) + np.cross(w, np.cross(w, r))
        return out

    @cached_property
    def _slow_filtered(self) -> F64:
        """Specific force at the centre of gravity and body rates (n, 6), low-passed, on the grid."""
        return through(np.hstack([self.state.specific_force, self.state.rates_rad_s]), GRID_HZ, self.lpf)

    @cached_property
    def _rotors(self) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        """Rotor angle (mod 2 pi) and speed on the grid, rotor-major (rotors, n) for fast row access."""
        return (np.ascontiguousarray(np.mod(self.state.phase_rad, 2 * np.pi).T, np.float32),
                np.ascontiguousarray(self.state.omega_rad_s.T, np.float32))

    def _envelope(self, filtered: bool) -> npt.NDArray[np.float32]:
        """(2 harmonics, 2, rotors, n): omega^2 H(h f) on the grid, real and imaginary part; H is the
        low-pass (filtered) or 1 (raw). Shared by every IMU."""
        if filtered not in self._envelopes:
            omega = self.state.omega_rad_s.T
            harmonics = []
            for h in (1, 2):
                f_hz = np.minimum(h * omega / (2 * np.pi), 0.499 * self.sample_hz)
                re, im = self.lpf.parts(f_hz) if filtered else (np.ones_like(omega), np.zeros_like(omega))
                harmonics.append([omega**2 * re, omega**2 * im])
            self._envelopes[filtered] = np.asarray(harmonics, np.float32)
        return self._envelopes[filtered]

    def _lines(self, t_s: F64, instance: int, filtered: bool) -> tuple[F64, F64]:
        """Sum of all rotor lines (accel, gyro), each (n, 3), at ``t_s``; in float32, which is plenty, and in
        chunks that stay in the CPU cache (several times faster than whole-flight temporaries)."""
        accel, gyro = np.empty((t_s.size, 3)), np.empty((t_s.size, 3))
        for start in range(0, t_s.size, LINE_CHUNK):
            part = slice(start, start + LINE_CHUNK)
            points = _Points(t_s[part], self.state.t_s.size)
            accel[part], gyro[part] = self._lines_at(points, instance, filtered)
        return accel, gyro

    def _lines_at(self, points: _Points, instance: int, filtered: bool) -> tuple[F64, F64]:
        phase, omega = self._rotors
        i, dt = points.i, (points.w[:, 0] / GRID_HZ).astype(np.float32)
        o0, o1 = omega[:, i], omega[:, i + 1]
        # exact angle for a rotor speed varying linearly between grid points
        phi = phase[:, i] + o0 * dt + (o1 - o0) * (dt * dt * np.float32(GRID_HZ / 2))
        c1, s1 = np.cos(phi), np.sin(phi)
        waves = ((c1, s1), (c1 * c1 - s1 * s1, 2 * c1 * s1))
        env = np.take(self._envelope(filtered), points.nearest, axis=-1)  # smooth: the nearest point will do
        vib = self.vibration[instance]
        parts, coef_a, coef_g = [], [], []
        for h, ((c, s), (re, im)) in enumerate(zip(waves, env, strict=True)):
            parts += [c * re - s * im, c * im + s * re]  # Re and Im of e^{i h phi} * omega^2 H
            coef_a += [vib.accel[h].real.T, -vib.accel[h].imag.T]
            coef_g += [vib.gyro[h].real.T, -vib.gyro[h].imag.T]
        stacked = np.concatenate(parts)
        accel = np.concatenate(coef_a, axis=1).astype(np.float32) @ stacked
        speed = np.maximum(o0 + (o1 - o0) * (dt * np.float32(GRID_HZ)), np.float32(1.0))  # stopped: no lines
        stacked.reshape(len(parts), *speed.shape)[:] /= speed  # gyro lines go as omega, not omega^2
        gyro = np.concatenate(coef_g, axis=1).astype(np.float32) @ stacked
        return accel.T, gyro.T

    def imu(self, ticks_s: F64, sample_s: list[F64], rate_hz: float) -> tuple[F64, F64]:
        """What IMU messages log on loop ticks ``ticks_s`` (at ``rate_hz``): low-passed accel and gyro of
        every IMU, each (ticks, imus, 3), from its newest raw sample before the tick (``sample_s[i]``).

        The smooth parts (flight, lever arm, the broadband level) are taken at the tick for every IMU:
        they do not change in the millisecond between the IMUs' samples. The rotor lines are not smooth,
        so they are evaluated at each IMU's own sample times.
        """
        imus = self.airframe.imus
        ticks = _Points(ticks_s, self.state.t_s.size)
        levers = [self._lever(i) for i in range(len(imus))]
        slow = ticks.at(np.hstack([self._slow_filtered, *levers, self.frame_level]))
        psd = folded_psd(self.lpf, self.sample_hz, rate_hz)
        # one broadband realisation for all: the board shakes every IMU on it alike
        frame = colored(self.rng, ticks_s.size, rate_hz, psd, 3, np.float32) * slow[:, -1:]
        frame *= np.asarray(self.airframe.frame_noise_density)
        accel, gyro = np.empty((ticks_s.size, len(imus), 3)), np.empty((ticks_s.size, len(imus), 3))
        for i, (imu, t_s) in enumerate(zip(imus, sample_s, strict=True)):
            points = _Points(t_s, self.state.t_s.size)
            lines_a, lines_g = self._lines(t_s, i, filtered=True)
            noise = colored(self.rng, t_s.size, rate_hz, psd, 6, np.float32)
            lever = slow[:, 6 + 3 * i : 9 + 3 * i]
            shaking = lines_a + frame * imu.vibration_gain + noise[:, :3] * imu.accel_noise_density
            a = slow[:, :3] + lever + shaking
            accel[:, i] = self._paper_in_flight(i, points, t_s, a + imu.accel_bias_mps2)
            gyro[:, i] = slow[:, 3:6] + lines_g + noise[:, 3:] * imu.gyro_noise_density + imu.gyro_bias_rad_s
        return accel, gyro

    def raw(self, instance: int, t_s: F64) -> tuple[F64, F64]:
        """Raw sensor samples before any filter (batch sampler, raw IMU logging), quantised and clipped."""
        imu = self.airframe.imus[instance]
        slow_grid = np.hstack([self.state.specific_force + self._lever(instance), self.state.rates_rad_s,
                               self.frame_level])
        density = np.asarray(self.airframe.frame_noise_density) * imu.vibration_gain
        accel, gyro = np.empty((t_s.size, 3)), np.empty((t_s.size, 3))
        for start in range(0, t_s.size, LINE_CHUNK):
            part = slice(start, start + LINE_CHUNK)
            points = _Points(t_s[part], self.state.t_s.size)
            lines_a, lines_g = self._lines_at(points, instance, filtered=False)
            slow = points.at(slow_grid)
            white = self.rng.standard_normal((slow.shape[0], 9), dtype=np.float32)
            white *= np.float32(np.sqrt(self.sample_hz / 2))  # white up to the Nyquist frequency
            shaking = white[:, :3] * density * slow[:, 6:] + white[:, 3:6] * imu.accel_noise_density
            a = slow[:, :3] + lines_a + shaking
            g = slow[:, 3:6] + lines_g + white[:, 6:] * imu.gyro_noise_density + imu.gyro_bias_rad_s
            accel[part] = np.clip(np.rint((a + imu.accel_bias_mps2) / ACCEL_LSB_MPS2), -32768, 32767)
            gyro[part] = np.clip(np.rint(g / GYRO_LSB_RAD_S), -32768, 32767)
        accel *= ACCEL_LSB_MPS2
        gyro *= GYRO_LSB_RAD_S
        return self._paper_in_flight(instance, _Points(t_s, self.state.t_s.size), t_s, accel), gyro

    def _paper_in_flight(self, instance: int, points: _Points, t_s: F64, accel: F64) -> F64:
        """With the paper's model, its eq 17 replaces the accelerometer while airborne."""
        if self.paper is None:
            return accel
        flying = self.plan.airborne(t_s)
        thrust = points.at(self.state.rotor_thrust_n.sum(axis=1, keepdims=True))[flying, 0]
        starts = tuple(start for start, _ in self.plan.hovers)
        bias = self.airframe.imus[instance].accel_bias_mps2  # the sensor's, so that take-off shows no step
        accel[flying] = self.paper.accel(self.rng, t_s[flying], thrust, starts) + bias
        return accel

    def vibe(self, instance: int, t_s: F64) -> F64:
        """VIBE levels: the RMS of raw accel above ArduPilot's 5 Hz floor filter, per axis, (n, 3)."""
        imu = self.airframe.imus[instance]
        points = _Points(t_s, self.state.t_s.size)
        band = self.sample_hz / 2 - VIBE_FLOOR_HZ
        omega4 = points.at(self.state.omega_rad_s) ** 4
        vib = self.vibration[instance]
        lines = [((np.abs(vib.accel[h]) ** 2)[None] * omega4[:, :, None]).sum(axis=1) / 2 for h in range(2)]
        power = lines[0] + lines[1]
        density = np.asarray(self.airframe.frame_noise_density) * imu.vibration_gain
        power += (density * points.at(self.frame_level)) ** 2 * band
        power += imu.accel_noise_density**2 * band
        if self.paper is not None:
            power[self.plan.airborne(t_s)] = self.paper.variance()
        wobble = 1.0 + 0.03 * self.rng.standard_normal(power.shape)  # ArduPilot's 2 Hz RMS estimate
        out: F64 = np.sqrt(power) * wobble
        return out
