"""A second opinion on the rotors from what else a log records: motor outputs, the vibration spectrum,
VIBE and accel level.

A cut propeller makes less thrust at the same command, so the controller drives its motor harder: that
motor's share of the total output rises. Healthy airframes are never perfectly balanced (centre of gravity,
motor and ESC spread), so shares are compared with the same airframe's baseline, never with 1. A damaged
propeller also shakes the frame at its rotor's frequency: a line in the spectrum (``spectrum``). These
signals are shown next to the snowflake verdict with their numbers; none lowers it, and only a motor far
above its share or a strong vibration line raises a healthy verdict to suspect (``raising_signals``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from app.analysis.hover import HoverWindow
from app.analysis.segments import Segments, cut_segments, segment_length
from app.analysis.spectrum import Spectrum, strongest_line
from app.analysis.spectrum import combine as combine_spectra
from app.analysis.spectrum import spectrum as spectrum_of
from app.logs.model import AccelStream, FlightLog, Series

F64 = npt.NDArray[np.float64]
Says = Literal["damage", "healthy", "no_data"]
SignalName = Literal["motor_outputs", "rotor_line", "vibe", "accel_level"]

SEGMENT_S = 2.0  # the SDP segment: accel level is the spread around each segment's own mean
# An output channel is a driven motor when its mean over the windows lies here: unused channels sit at
# 0 or ~1000 us, and unconnected ones of old logs hold constants far outside the PWM range.
LIVE_PWM_US = (1100.0, 2200.0)
# Thresholds from the labelled real flights (realdata/propcut quad: 3 healthy, 5 cut; realdata/octo),
# each flight compared with every baseline of one or two healthy flights over whole steady windows.
# Hottest motor's share change: healthy flights reach +3.1 %, the 25 mm cuts +3.9..+5.9 % (motor 1);
# the 20 mm cut's +1.4..+3.1 % lies inside the healthy range, so this signal cannot see it.
MOTOR_DAMAGE_PCT = 3.5
# Above this the motor outputs alone raise a flight the snowflakes call healthy to suspect (never to
# fault): healthy pairs of flights reach +3.1 %, halves of one healthy flight +1.7 %, the simulated
# healthy flights +0.2 %; the 5 and 10 mm cuts reach +4.3..+4.6 % against three baselines where the
# snowflakes miss them (docs/method.md).
MOTOR_RAISE_PCT = 4.0
# A motor is named only above this rise: the two steadiest healthy flights differ by 0.7 %, below which
# the order of the motors means nothing; the 20 mm cut's motor 1 rises by 1.4 % or more.
MOTOR_NAME_PCT = 1.0
# A line in the spectrum this many times the baseline's strongest nearby amplitude says damage and, like
# a motor far above its share, raises a flight the snowflakes call healthy to suspect (bench/rotor_lines.py).
# Healthy pairs of flights reach 1.38 (real: propcut, halves of the CSV and octo flights) and 1.79
# (simulated fleets with payload, wind and vibration varied); the octo's 35 mm cut gives 2.88-3.10, the
# CSV hexacopter's chip 2.87-3.68, the CSV quads' 4.7-6.9, simulated 5-20 g*mm chips at 400 Hz 4.4-34.
# The propcut quad's cuts stay at or below 1.29: its 25 Hz stream hides the rotors' lines.
LINE_DAMAGE_RATIO = 2.0
# Largest per-axis VIBE ratio: healthy vs healthy up to 1.5x (propcut), the 35 mm octo cut 8-9x (x).
VIBE_DAMAGE_RATIO = 2.0
# Largest per-axis accel std ratio: healthy vs healthy up to 1.8x (propcut), the 35 mm octo cut 8x (x).
ACCEL_DAMAGE_RATIO = 2.0
AXES = ("x", "y", "z")
# ArduPilot SERVOn_FUNCTION: 33..40 drive motors 1..8, 82..85 motors 9..12.
_MOTOR_FUNCTIONS = {**{33 + i: 1 + i for i in range(8)}, **{82 + i: 9 + i for i in range(4)}}
_FRAME_CLASS_MOTORS = {1: 4, 2: 6, 3: 8, 4: 8, 5: 6, 7: 3, 12: 12, 14: 10}
_FRAME_NAME_MOTORS = {"QUAD": 4, "HEXA": 6, "OCTA": 8, "OCTAQUAD": 8, "Y6": 6, "X8": 8, "TRI": 3,
                      "DECA": 10, "DODECAHEXA": 12}
_SERVO_FUNCTION = re.compile(r"SERVO(\d+)_FUNCTION")


def _triple(v: Any) -> tuple[float, float, float]:
    x, y, z = (float(a) for a in v)
    return x, y, z


@dataclass(frozen=True)
class RotorSummary:
    """What one flight's (or a baseline's) steady stretches say about the rotors."""

    seconds: float  # steady time the numbers come from
    motor_share: tuple[float, ...] | None  # motor k's mean output / the mean over motors; None: no outputs
    vibe: tuple[float, float, float] | None  # VIBE x, y, z median (m/s^2), first IMU; None: no VIBE
    accel_std: tuple[float, float, float]  # per axis, around each 2 s segment's mean (m/s^2); 0: no data
    spectrum: Spectrum | None = None  # of the scored stream's steady segments; None: none, or an older engine

    def to_dict(self) -> dict[str, Any]:
        return {"seconds": self.seconds,
                "motor_share": None if self.motor_share is None else list(self.motor_share),
                "vibe": None if self.vibe is None else list(self.vibe), "accel_std": list(self.accel_std),
                "spectrum": None if self.spectrum is None else self.spectrum.to_dict()}

    @staticmethod
    def from_dict(d: dict[str, Any]) -> RotorSummary:
        share, vibe, spec = d.get("motor_share"), d.get("vibe"), d.get("spectrum")
        return RotorSummary(float(d["seconds"]), None if share is None else tuple(float(x) for x in share),
                            None if vibe is None else _triple(vibe), _triple(d["accel_std"]),
                            None if spec is None else Spectrum.from_dict(spec))


@dataclass(frozen=True)
class Signal:
    name: SignalName
    value: float | None  # hottest motor's share change (%), or the largest per-axis ratio to the baseline
    baseline: float | None  # the baseline's level there: that motor's share, VIBE or accel std (m/s^2)
    says: Says
    text: str


@dataclass(frozen=True)
class SecondOpinion:
    signals: tuple[Signal, ...]
    suspect_rotor: int | None  # 1-based, ArduPilot numbering (SERVOn_FUNCTION, else RCOU Cn = motor n)
    rotor_text: str


def motor_count(log: FlightLog) -> int | None:
    """Motors of the airframe from FRAME_CLASS, else from the frame name the autopilot logged at boot."""
    count = _FRAME_CLASS_MOTORS.get(int(log.params.get("FRAME_CLASS", 0)))
    if count is None and log.identity.frame:
        count = _FRAME_NAME_MOTORS.get(log.identity.frame.split("/")[0].strip().upper())
    return count


def _rows(series: Series, windows: list[HoverWindow]) -> F64:
    """The samples of ``series`` inside the windows, (n, channels)."""
    edges = np.searchsorted(series.t_s, [(w.start_s, w.end_s) for w in windows]).reshape(-1, 2)
    values = series.values if series.values.ndim == 2 else series.values[:, None]
    parts = [values[lo:hi] for lo, hi in edges.tolist() if hi > lo]
    return np.concatenate(parts).astype(np.float64) if parts else np.empty((0, values.shape[1]))


def _motor_columns(log: FlightLog, columns: tuple[str, ...], live: npt.NDArray[np.bool_]) -> list[int] | None:
    """Column of motors 1..N, or None when a motor's channel is missing or not driven: shares over only
    some of the motors would name the wrong one."""
    index = {int(m.group(1)): i for i, c in enumerate(columns) if (m := re.search(r"(\d+)$", c))}
    mapped: dict[int, int] = {}  # motor -> output channel (the lowest, if a motor drives several)
    for name, value in log.params.items():
        if (m := _SERVO_FUNCTION.fullmatch(name)) and (motor := _MOTOR_FUNCTIONS.get(int(value))):
            mapped[motor] = min(mapped.get(motor, 99), int(m.group(1)))

    def column(motor: int) -> int | None:
        col = index.get(mapped.get(motor, 0) if mapped else motor)
        return col if col is not None and live[col] else None

    count = motor_count(log)
    if count is None:  # unknown frame: as many as are driven without a gap from motor 1
        count = 0
        while column(count + 1) is not None:
            count += 1
    cols = [column(k) for k in range(1, count + 1)]
    return [c for c in cols if c is not None] if cols and None not in cols else None


def _motor_share(log: FlightLog, windows: list[HoverWindow]) -> tuple[float, ...] | None:
    pwm = log.motors_pwm
    if pwm is None or not windows:
        return None
    rows = _rows(pwm, windows)
    if not rows.shape[0]:
        return None
    means = rows.mean(axis=0)
    cols = _motor_columns(log, pwm.columns, (means > LIVE_PWM_US[0]) & (means < LIVE_PWM_US[1]))
    return None if cols is None else tuple((means[cols] / means[cols].mean()).tolist())


def _vibe(log: FlightLog, windows: list[HoverWindow]) -> tuple[float, float, float] | None:
    names = ("VibeX", "VibeY", "VibeZ")
    if not log.vibration or not windows or not set(names) <= set(log.vibration[0].columns):
        return None
    vibe = log.vibration[0]
    rows = _rows(vibe, windows)[:, [vibe.columns.index(c) for c in names]]
    return _triple(np.median(rows, axis=0)) if rows.shape[0] else None


def _accel_std(accel: AccelStream, windows: list[HoverWindow]) -> tuple[float, float, float]:
    """Spread around each whole 2 s segment's mean, so that drift and trim changes do not count."""
    ss, samples, segments = np.zeros(3), 0, 0
    for w in windows:
        full = int(w.duration_s // SEGMENT_S)
        edges = np.searchsorted(accel.t_s, w.start_s + SEGMENT_S * np.arange(full + 1))
        starts = edges[:-1][np.diff(edges) > 0]  # a gap in the stream can leave a segment empty
        if not starts.size:
            continue
        # axes as rows, contiguous: the sums below run several times faster than over (n, 3) columns
        a = np.ascontiguousarray(accel.accel_mps2[edges[0]:edges[-1]].T, dtype=np.float64)
        sums = np.add.reduceat(a, starts - edges[0], axis=1)
        counts = np.diff(np.append(starts, edges[-1]))
        ss += np.einsum("ij,ij->i", a, a) - (sums**2 / counts).sum(axis=1)  # sum of squares about the means
        samples, segments = samples + a.shape[1], segments + starts.size
    if samples <= segments:
        return 0.0, 0.0, 0.0
    return _triple(np.sqrt(np.maximum(ss, 0.0) / (samples - segments)))  # one dof per segment mean


def summarize(log: FlightLog, windows: list[HoverWindow], accel: AccelStream,
              segments: Segments | None = None) -> RotorSummary:
    """The rotor numbers of one flight's steady windows; ``accel`` is the stream the SDP scores and
    ``segments`` its segments when the caller has cut them (else they are cut here, 2 s each)."""
    seconds = float(sum(max(w.duration_s, 0.0) for w in windows))
    if segments is None:
        segments = cut_segments(accel, windows, segment_length(accel, SEGMENT_S))
    return RotorSummary(seconds, _motor_share(log, windows), _vibe(log, windows), _accel_std(accel, windows),
                        spectrum_of(segments))


def _weighted(pairs: Sequence[tuple[Sequence[float], float]]) -> F64:
    weights = [w for _, w in pairs]
    out: F64 = np.average([v for v, _ in pairs], axis=0, weights=weights if sum(weights) > 0 else None)
    return out


def combine(summaries: list[RotorSummary]) -> RotorSummary:
    """A baseline's summary from its flights, each weighted by its steady seconds."""
    if not summaries:
        raise ValueError("combine needs at least one summary")
    if len(summaries) == 1:
        return summaries[0]
    shares = [(s.motor_share, s.seconds) for s in summaries if s.motor_share is not None]
    share = None
    if shares and len({len(v) for v, _ in shares}) == 1:  # flights with different motors don't mix
        mean = _weighted(shares)
        share = tuple((mean / mean.mean()).tolist())
    vibes = [(s.vibe, s.seconds) for s in summaries if s.vibe is not None]
    stds = [(tuple(x * x for x in s.accel_std), s.seconds) for s in summaries if any(s.accel_std)]
    spectra = [(s.spectrum, s.seconds) for s in summaries if s.spectrum is not None]
    return RotorSummary(float(sum(s.seconds for s in summaries)), share,
                        _triple(_weighted(vibes)) if vibes else None,
                        _triple(np.sqrt(_weighted(stds))) if stds else (0.0, 0.0, 0.0),  # pooled variance
                        combine_spectra(spectra) if len(spectra) == len(summaries) else None)


def _motor_signal(flight: RotorSummary, base: RotorSummary,
                  motors: int | None) -> tuple[Signal, int | None, str]:
    share, ref = flight.motor_share, base.motor_share
    if share is None or ref is None or len(ref) != len(share) or motors not in (None, len(share)):
        if share is None:
            why = "the log has no motor outputs (RCOU)"
        elif ref is None:
            why = "the baseline has no motor outputs (RCOU)"
        else:
            why = f"the log has outputs for {len(share)} motors, the baseline for {len(ref)}" + (
                f" and the frame has {motors}" if motors is not None else "")
        return Signal("motor_outputs", None, None, "no_data", why), None, f"{why}, so no rotor can be named"
    change = (np.asarray(share) / np.asarray(ref) - 1.0) * 100.0
    hot = int(np.argmax(change))
    top, others = float(change[hot]), np.delete(change, hot)
    says: Says = "damage" if top > MOTOR_DAMAGE_PCT else "healthy"
    text = (f"motor {hot + 1} works {top:.1f} % harder than in the baseline "
            f"(the others {others.min():+.1f} to {others.max():+.1f} %)")
    if says == "healthy":
        text += f": inside the healthy range (up to {MOTOR_DAMAGE_PCT:g} %)"
    signal = Signal("motor_outputs", top, float(ref[hot]), says, text)
    if top < MOTOR_NAME_PCT:
        spread = float(np.max(np.abs(change)))
        return signal, None, f"no motor stands out (all within {spread:.1f} % of their baseline shares)"
    return signal, hot + 1, f"motor {hot + 1} (runs {top:.1f} % above its baseline share)"


def _ratio_signal(name: SignalName, label: str, flight: tuple[float, ...] | None,
                  base: tuple[float, ...] | None, limit: float) -> Signal:
    """The axis where the flight rose most above the baseline: a cut can show on any one axis."""
    if not flight or not any(flight):
        return Signal(name, None, None, "no_data", f"the log has no {label}")
    if not base or not any(b > 0 for b in base):
        return Signal(name, None, None, "no_data", f"the baseline has no {label}")
    ratio, i = max((f / b, i) for i, (f, b) in enumerate(zip(flight, base, strict=True)) if b > 0)
    says: Says = "damage" if ratio > limit else "healthy"
    text = f"{label} {AXES[i]} is {ratio:.1f} x the baseline ({flight[i]:.2f} vs {base[i]:.2f} m/s^2)"
    return Signal(name, ratio, base[i], says,
                  text if says == "damage" else f"{text}: inside the healthy range (up to {limit:g} x)")


def _line_signal(flight: Spectrum | None, base: Spectrum | None) -> Signal:
    if flight is None:
        return Signal("rotor_line", None, None, "no_data", "the flight has no vibration spectrum")
    if base is None:
        return Signal("rotor_line", None, None, "no_data",
                      "the baseline has no vibration spectrum (built by an older engine: build it again)")
    line = strongest_line(flight, base)
    if line is None:
        return Signal("rotor_line", None, None, "no_data",
                      "the flight's accelerometer is logged at another rate than the baseline's, so their "
                      "spectra do not compare")
    says: Says = "damage" if line.ratio > LINE_DAMAGE_RATIO else "healthy"
    text = (f"the vibration at {line.freq_hz:.1f} Hz ({line.axis}) is {line.ratio:.1f} x the baseline's "
            f"strongest near there ({line.level:.3g} vs {line.baseline:.3g} m/s^2/sqrt(Hz), each over the "
            "baseline's background)")
    if says == "healthy":
        text = (f"no vibration line stands out: the largest rise, at {line.freq_hz:.1f} Hz ({line.axis}), "
                f"is {line.ratio:.1f} x the baseline's, inside the healthy range "
                f"(up to {LINE_DAMAGE_RATIO:g} x)")
    return Signal("rotor_line", line.ratio, line.baseline, says, text)


def second_opinion(flight: RotorSummary, baseline: RotorSummary | None, motors: int | None) -> SecondOpinion:
    """What motor outputs, the vibration spectrum, VIBE and accel level say against the baseline, and the
    rotor to inspect first.

    ``suspect_rotor`` is the motor whose share rose most, named once it rose by ``MOTOR_NAME_PCT``
    whether or not the motor signal says damage: it is where to look when the flight is judged damaged.
    ``motors`` is the airframe's motor count (``motor_count``), None when unknown.
    """
    if flight.seconds <= 0 or baseline is None:
        why = "no steady stretch in the flight" if flight.seconds <= 0 else "no baseline to compare with"
        names: tuple[SignalName, ...] = ("motor_outputs", "rotor_line", "vibe", "accel_level")
        return SecondOpinion(tuple(Signal(n, None, None, "no_data", why) for n in names), None,
                             f"{why}, so no rotor can be named")
    motor, rotor, rotor_text = _motor_signal(flight, baseline, motors)
    line = _line_signal(flight.spectrum, baseline.spectrum)
    vibe = _ratio_signal("vibe", "VIBE", flight.vibe, baseline.vibe, VIBE_DAMAGE_RATIO)
    accel = _ratio_signal("accel_level", "accel spread", flight.accel_std, baseline.accel_std,
                          ACCEL_DAMAGE_RATIO)
    return SecondOpinion((motor, line, vibe, accel), rotor, rotor_text)


_RAISE_ABOVE: dict[SignalName, float] = {"motor_outputs": MOTOR_RAISE_PCT, "rotor_line": LINE_DAMAGE_RATIO}


def raising_signals(opinion: SecondOpinion) -> list[Signal]:
    """The signals strong enough to raise a suspicion on their own: a motor far above its share, a
    vibration line the baseline does not have."""
    return [s for s in opinion.signals
            if s.name in _RAISE_ABOVE and s.value is not None and s.value > _RAISE_ABOVE[s.name]]
