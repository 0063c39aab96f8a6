"""Hover windows: each rule on a hand-built flight, then the windows of real flights.

The synthetic flight hovers at 10 m from 10 s to 90 s of a 100 s log, with every other signal hover-like
all along, so the altitude rule alone sets the bounds and a test changes one signal to see one rule act.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt
import pytest

from app.analysis.hover import GRID_HZ, HoverConfig, HoverWindow, hover_report, hover_windows
from app.logs import read_log
from app.logs.model import AccelStream, FlightLog, Identity, Interval, ModeInterval, Series
from tests.conftest import PROPCUT_BINARIES, realdata_path

F64 = npt.NDArray[np.float64]
Signal = Callable[[F64], F64]
Bounds = list[tuple[float, float]]

STEP = 1.0 / GRID_HZ
DURATION_S = 100.0
ALL_RULES = ("altitude-holding mode; armed; altitude > 1 m; throttle > 0.1; |vz| < 1 m/s; "
             "horizontal speed < 3 m/s; tilt within 5 deg of trim; trim < 15 deg; throttle steady")


def _between(t: F64, start: float, end: float) -> npt.NDArray[np.bool_]:
    return (t >= start) & (t < end)


def _altitude(t: F64) -> F64:
    return np.where(_between(t, 10.0, 90.0), 10.0, 0.0)


def _zeros3(t: F64) -> F64:  # standing still (NED velocity), or level (roll, pitch, yaw)
    return np.zeros((t.size, 3))


def _mid_throttle(t: F64) -> F64:
    return np.full(t.size, 0.45)


def _attitude(roll: F64, pitch: F64) -> F64:
    return np.column_stack([roll, pitch, np.zeros(roll.size)])


def _lean(roll_deg: float, pitch_deg: float) -> Signal:
    return lambda t: _attitude(np.full(t.size, roll_deg), np.full(t.size, pitch_deg))


def _series(name: str, rate_hz: float, signal: Signal | None, offset_s: float = 0.0) -> Series | None:
    if signal is None:
        return None
    t = offset_s + np.arange(0.0, DURATION_S - offset_s, 1.0 / rate_hz)
    return Series(name=name, t_s=t, values=np.asarray(signal(t), dtype=np.float64), unit="")


def _flight(
    modes: Sequence[tuple[str, float]] = (("POSHOLD", 0.0),),
    armed: Sequence[tuple[float, float]] | None = ((0.0, DURATION_S),),
    altitude: Signal | None = _altitude,
    velocity: Signal | None = _zeros3,
    attitude: Signal | None = _zeros3,
    throttle: Signal | None = _mid_throttle,
    ground_speed: Signal | None = None,
    climb_rate: Signal | None = None,
) -> FlightLog:
    """A 100 s log; ``modes`` are (name, start) pairs, each held until the next. None drops a signal."""
    ends = [start for _, start in modes[1:]] + [DURATION_S] if modes else []
    intervals = [ModeInterval(start, end, n, name)
                 for n, ((name, start), end) in enumerate(zip(modes, ends, strict=True))]
    # Rates as a DataFlash log has them, none on the 10 Hz grid's phase, so the grid's sample-and-hold acts.
    t_acc = np.arange(0.0, DURATION_S, 1.0 / 25.0)
    accel = np.random.default_rng(0).normal(0.0, 0.5, (t_acc.size, 3)).astype(np.float32)
    return FlightLog(
        path="synthetic.bin", format="dataflash-bin", start_us=0, duration_s=DURATION_S, identity=Identity(),
        accel=[AccelStream(source="IMU", instance=0, t_s=t_acc, accel_mps2=accel)],
        modes=intervals,
        armed=None if armed is None else [Interval(s, e) for s, e in armed],
        altitude_m=_series("Alt", 10.0, altitude, 0.03),
        velocity_ned_mps=_series("VelNED", 5.0, velocity),
        attitude_deg=_series("ATT", 25.0, attitude),
        throttle=_series("ThO", 10.0, throttle, 0.03),
        ground_speed_mps=_series("Spd", 5.0, ground_speed),
        climb_rate_mps=_series("CRt", 10.0, climb_rate, 0.03),
    )


def _bounds(windows: list[HoverWindow]) -> Bounds:
    return [(w.start_s, w.end_s) for w in windows]


def _assert_bounds(windows: list[HoverWindow], expected: Bounds, tol: float = STEP) -> None:
    actual = _bounds(windows)
    assert len(actual) == len(expected), actual
    for (s, e), (xs, xe) in zip(actual, expected, strict=True):
        assert abs(s - xs) <= tol + 1e-9 and abs(e - xe) <= tol + 1e-9, actual


def test_a_steady_hover_is_one_window_set_by_altitude_with_every_rule_applied() -> None:
    windows = hover_windows(_flight())
    _assert_bounds(windows, [(10.0, 90.0)])
    assert windows[0].reason == ALL_RULES


@pytest.mark.parametrize(("roll", "pitch"), [(8.0, 0.0), (0.0, -8.0), (-5.0, 6.0), (14.0, 0.0)])
def test_a_steady_lean_from_wind_is_still_hover(roll: float, pitch: float) -> None:
    _assert_bounds(hover_windows(_flight(attitude=_lean(roll, pitch))), [(10.0, 90.0)])


@pytest.mark.parametrize(("roll", "pitch"), [(16.0, 0.0), (0.0, 16.0), (11.0, 11.0)])  # 11 and 11 make 15.5
def test_a_trim_beyond_15_deg_is_not_hover(roll: float, pitch: float) -> None:
    assert hover_windows(_flight(attitude=_lean(roll, pitch))) == []


def _swing(amplitude_deg: float) -> Signal:
    """Roll swinging with a 6 s period around a 3 deg trim between 30 s and 60 s, level 3 deg elsewhere."""
    def signal(t: F64) -> F64:
        swing = amplitude_deg * np.sin(2 * np.pi * (t - 30.0) / 6.0)
        return _attitude(3.0 + np.where(_between(t, 30.0, 60.0), swing, 0.0), np.zeros(t.size))
    return signal


def test_a_lean_swinging_more_than_5_deg_around_its_trim_is_not_hover() -> None:
    windows = _bounds(hover_windows(_flight(attitude=_swing(8.0))))
    # The swing first passes 5 deg at 30.64 s and last at 59.36 s; the rolling trim moves these a little.
    assert len(windows) == 2, windows
    (s0, e0), (s1, e1) = windows
    assert abs(s0 - 10.0) <= STEP and 30.0 < e0 <= 31.0, windows
    assert 59.0 <= s1 < 60.0 and abs(e1 - 90.0) <= STEP, windows


def test_a_lean_swinging_within_5_deg_of_its_trim_is_still_hover() -> None:
    _assert_bounds(hover_windows(_flight(attitude=_swing(4.0))), [(10.0, 90.0)])


def _climb(rate_mps: float) -> tuple[Signal, Signal]:
    """Altitude and NED velocity of a climb at ``rate_mps`` from 40 s to 60 s inside the hover."""
    def altitude(t: F64) -> F64:
        climbed: F64 = rate_mps * (np.clip(t, 40.0, 60.0) - 40.0)
        return np.where(_between(t, 10.0, 90.0), _altitude(t) + climbed, 0.0)

    def velocity(t: F64) -> F64:
        vd = np.where(_between(t, 40.0, 60.0), -rate_mps, 0.0)
        return np.column_stack([np.zeros(t.size), np.zeros(t.size), vd])
    return altitude, velocity


def test_climbing_at_1_5_mps_is_not_steady() -> None:
    altitude, velocity = _climb(1.5)
    _assert_bounds(hover_windows(_flight(altitude=altitude, velocity=velocity)), [(10.0, 40.0), (60.0, 90.0)])


def test_climbing_at_0_8_mps_is_still_steady() -> None:
    altitude, velocity = _climb(0.8)
    _assert_bounds(hover_windows(_flight(altitude=altitude, velocity=velocity)), [(10.0, 90.0)])


def test_a_switch_to_stabilize_cuts_the_window_and_the_2_s_after_switching_back_are_dropped() -> None:
    log = _flight(modes=[("POSHOLD", 0.0), ("STABILIZE", 40.0), ("POSHOLD", 55.0)])
    _assert_bounds(hover_windows(log), [(10.0, 40.0), (57.0, 90.0)])


def test_the_settle_time_is_configurable() -> None:
    log = _flight(modes=[("POSHOLD", 0.0), ("STABILIZE", 40.0), ("POSHOLD", 55.0)])
    windows = hover_windows(log, HoverConfig(settle_after_mode_change_s=5.0))
    _assert_bounds(windows, [(10.0, 40.0), (60.0, 90.0)])


def test_land_is_not_hover() -> None:
    _assert_bounds(hover_windows(_flight(modes=[("POSHOLD", 0.0), ("LAND", 60.0)])), [(10.0, 60.0)])


def test_auto_counts_only_while_stationary() -> None:
    def transit(t: F64) -> F64:  # 5 m/s (3 north, 4 east) to the next waypoint from 30 s to 50 s
        moving = _between(t, 30.0, 50.0)
        return np.column_stack([np.where(moving, 3.0, 0.0), np.where(moving, 4.0, 0.0), np.zeros(t.size)])
    windows = hover_windows(_flight(modes=[("AUTO", 0.0)], velocity=transit))
    _assert_bounds(windows, [(10.0, 30.0), (50.0, 90.0)])


def test_a_3_s_hover_is_too_short_by_default_and_accepted_with_min_duration_2_s() -> None:
    log = _flight(altitude=lambda t: np.where(_between(t, 10.0, 13.0), 10.0, 0.0))
    assert hover_windows(log) == []
    report = hover_report(log)
    assert report.too_short_s == pytest.approx(3.0, abs=0.11) and report.steady_s == 0.0
    _assert_bounds(hover_windows(log, HoverConfig(min_duration_s=2.0)), [(10.0, 13.0)])


def test_the_report_says_which_rule_removed_how_much() -> None:
    log = _flight(altitude=lambda t: np.where(_between(t, 10.0, 40.0), 10.0, 0.0))
    report = hover_report(log)
    _assert_bounds(report.windows, [(10.0, 40.0)])
    # the mode rule goes first and takes the 2 s it lets the vehicle settle; altitude the rest
    assert report.rejected_s["altitude-holding mode"] == pytest.approx(2.0, abs=0.11)
    assert report.rejected_s["altitude > 1 m"] == pytest.approx(log.duration_s - 32.0, abs=0.11)
    assert report.main_obstacle() == "altitude > 1 m"


def _throttle_dip(t: F64) -> F64:
    return np.where(_between(t, 40.0, 60.0), 0.05, 0.45)


def _throttle_pumping(t: F64) -> F64:  # mean 0.45, but +-0.1 from sample to sample
    return np.where(_between(t, 40.0, 60.0), 0.45 + 0.1 * (-1.0) ** np.round(t * 10.0), 0.45)


@pytest.mark.parametrize(("flight", "tol"), [
    (lambda: _flight(armed=[(0.0, 40.0), (60.0, DURATION_S)]), STEP),
    (lambda: _flight(altitude=lambda t: np.where(_between(t, 40.0, 60.0), 0.5, _altitude(t))), STEP),
    # A throttle step also fails the 2 s steadiness window for up to a second on each side.
    (lambda: _flight(throttle=_throttle_dip), 1.0 + STEP),
    (lambda: _flight(throttle=_throttle_pumping), 1.0 + STEP),
], ids=["disarmed", "below-1-m", "throttle-0.05", "throttle-unsteady"])
def test_each_other_rule_cuts_its_own_violation_out(flight: Callable[[], FlightLog], tol: float) -> None:
    windows = hover_windows(flight())
    _assert_bounds(windows, [(10.0, 40.0), (60.0, 90.0)], tol)
    assert all(w.end_s <= 40.0 + STEP or w.start_s >= 60.0 - STEP for w in windows), _bounds(windows)


def test_without_ned_velocity_ground_speed_and_climb_rate_stand_in() -> None:
    log = _flight(velocity=None,
                  ground_speed=lambda t: np.where(_between(t, 30.0, 40.0), 4.0, 0.0),
                  climb_rate=lambda t: np.where(_between(t, 60.0, 70.0), -1.5, 0.0))
    windows = hover_windows(log)
    _assert_bounds(windows, [(10.0, 30.0), (40.0, 60.0), (70.0, 90.0)])
    assert windows[0].reason == ALL_RULES


def test_attitude_that_starts_late_only_delays_the_window() -> None:
    # Attitude from 20 s on: the trim's first windows hold no sample at all, which must not raise a warning.
    log = _flight()
    assert log.attitude_deg is not None
    late = log.attitude_deg.t_s >= 20.0
    log.attitude_deg = Series("ATT", log.attitude_deg.t_s[late], log.attitude_deg.values[late], "deg")
    _assert_bounds(hover_windows(log), [(20.0, 90.0)])


def test_a_log_without_modes_still_yields_windows_and_says_modes_were_not_checked() -> None:
    windows = hover_windows(_flight(modes=[]))
    _assert_bounds(windows, [(10.0, 90.0)])
    no_mode_rule = ALL_RULES.removeprefix("altitude-holding mode; ")
    assert windows[0].reason == no_mode_rule + "; not checked: no flight modes"


def test_a_log_without_modes_or_position_still_yields_windows_and_says_what_was_not_checked() -> None:
    log = _flight(modes=[], armed=None, altitude=None, velocity=None,
                  throttle=lambda t: np.where(_between(t, 10.0, 90.0), 0.45, 0.0))
    windows = hover_windows(log)
    # The throttle step at either end fails the 2 s steadiness window for up to a second.
    assert len(windows) == 1, _bounds(windows)
    assert 10.0 <= windows[0].start_s <= 11.0 + STEP and 89.0 - STEP <= windows[0].end_s <= 90.0
    assert windows[0].reason == (
        "throttle > 0.1; tilt within 5 deg of trim; trim < 15 deg; throttle steady; not checked: "
        "no flight modes, no arming state, no altitude, no vertical speed, no horizontal speed")


def test_a_log_without_accelerometer_has_no_windows() -> None:
    log = _flight()
    log.accel = []
    assert hover_windows(log) == []


# ---- real flights -----------------------------------------------------------------------------------------

# Measured: the one window of each propcut flight (all flown in POSHOLD from the log's start). Altitude and
# vertical speed set these bounds. The 10 mm cut flight leans 4-5 deg all hover long (median 4.0 deg, trim
# 2.9-4.6 deg, peaks 5.7 deg): an absolute 5 deg limit would leave only 30.5-42.7 s of it, while the rule
# relative to trim accepts the whole hover.
PROPCUT_WINDOWS = {
    "propcut/good_prop_hover_1.BIN": (23.4, 71.7),
    "propcut/good_prop_hover_2.BIN": (24.5, 85.8),
    "propcut/5_mm_cut_hover_1.BIN": (25.7, 84.0),  # from the end of the climb, below 1 m/s
    "propcut/10_mm_cut_hover_1.BIN": (24.9, 77.7),
    "propcut/20_mm_cut_hover_1.BIN": (28.3, 78.2),
    "propcut/25_mm_cut_hover_1.BIN": (23.8, 70.3),
}


def _read(relative: str) -> FlightLog:
    return read_log(realdata_path(relative))


def _inside(window: HoverWindow, intervals: Sequence[ModeInterval | Interval]) -> bool:
    # A window ends one grid step after its last grid point, so it may pass an interval's end by < 0.1 s.
    return any(iv.start_s <= window.start_s and window.end_s <= iv.end_s + STEP for iv in intervals)


def test_every_propcut_flight_is_listed() -> None:
    assert sorted(PROPCUT_WINDOWS) == sorted(PROPCUT_BINARIES)


@pytest.mark.realdata
@pytest.mark.parametrize("relative", PROPCUT_BINARIES)
def test_each_propcut_flight_has_one_long_hover_window_inside_its_poshold_flight(relative: str) -> None:
    log = _read(relative)
    windows = hover_windows(log)
    assert len(windows) == 1, _bounds(windows)
    window = windows[0]
    assert window.duration_s >= 35.0
    start, end = PROPCUT_WINDOWS[relative]
    assert abs(window.start_s - start) <= 1.0, window.start_s
    assert abs(window.end_s - end) <= 1.0, window.end_s
    assert _inside(window, [m for m in log.modes if m.name == "POSHOLD"])
    assert log.armed is not None and _inside(window, log.armed)
    assert window.reason == ALL_RULES


@pytest.mark.realdata
def test_a_stabilize_only_flight_has_no_hover() -> None:
    log = _read("parser/erlebrain_APM_22.BIN")
    assert {m.name for m in log.modes} == {"STABILIZE"}
    assert hover_windows(log) == []


@pytest.mark.realdata
def test_log171_hovers_only_inside_loiter() -> None:
    log = _read("parser/log171.bin")
    windows = hover_windows(log)
    assert {m.name for m in log.modes} == {"LOITER", "ACRO"}
    assert windows and all(_inside(w, [m for m in log.modes if m.name == "LOITER"]) for w in windows), \
        _bounds(windows)
    # Measured: 186.4-205.8 s, and two shorter LOITER stretches (95.4-100.8, 117.3-126.1 s) between the
    # moves that are too fast. ACRO begins at 205.75 s.
    assert len(windows) == 3, _bounds(windows)
    assert abs(windows[-1].start_s - 186.4) <= 1.0 and abs(windows[-1].end_s - 205.8) <= 1.0, _bounds(windows)


@pytest.mark.realdata
def test_a_ulog_without_modes_or_position_yields_windows_that_say_what_was_not_checked() -> None:
    log = _read("ulog/13.ulg")
    assert not log.modes and log.altitude_m is None and log.velocity_ned_mps is None
    windows = hover_windows(log)
    # Measured: one window of 2.7-71.8 s from throttle alone.
    assert len(windows) == 1, _bounds(windows)
    assert abs(windows[0].start_s - 2.7) <= 1.0 and abs(windows[0].end_s - 71.8) <= 1.0, _bounds(windows)
    assert windows[0].reason == (
        "throttle > 0.1; throttle steady; not checked: no flight modes, no arming state, no altitude, "
        "no vertical speed, no horizontal speed, no attitude")


def _accel_only(thrust_step: tuple[float, float] | None = None) -> FlightLog:
    """An IMU CSV as a log: gravity and sensor noise with the motors off for the first 10 s, then the
    rotors' vibration; ``thrust_step`` adds 2 m/s^2 of specific force (a climb) between two times."""
    t = np.arange(0.0, DURATION_S, 1.0 / 200.0)
    rng = np.random.default_rng(3)
    running = t >= 10.0
    rotors = np.where(running[:, None], rng.normal(0.0, 1.5, (t.size, 3)), 0.0)
    accel = rng.normal(0.0, 0.02, (t.size, 3)) + rotors
    accel[:, 2] -= 9.81
    if thrust_step is not None:
        accel[_between(t, *thrust_step), 2] -= 2.0
    stream = AccelStream(source="CSV", instance=0, t_s=t, accel_mps2=accel.astype(np.float32))
    return FlightLog(path="imu.csv", format="imu-csv", start_us=0, duration_s=DURATION_S, identity=Identity(),
                     accel=[stream])


def test_an_accelerometer_alone_finds_the_rotors_running_and_a_steady_thrust() -> None:
    report = hover_report(_accel_only())
    bounds = _bounds(report.windows)
    assert len(bounds) == 1 and abs(bounds[0][0] - 10.0) <= 1.0 and bounds[0][1] >= 99.0, bounds
    assert "rotors running" in report.windows[0].reason and "thrust steady" in report.windows[0].reason
    assert "not checked: no flight modes" in report.windows[0].reason


def test_a_thrust_change_splits_the_windows_of_an_accelerometer_only_log() -> None:
    windows = _bounds(hover_windows(_accel_only(thrust_step=(50.0, 55.0))))
    assert len(windows) == 2, windows
    assert windows[0][1] <= 50.5 and windows[1][0] >= 54.5, windows


@pytest.mark.realdata
@pytest.mark.parametrize("name", ["quadcarbono_M1_Hnominal_corto_inertial", "hexaF550_M1_Hnominal_inertial"])
def test_the_labelled_imu_csv_flights_are_mostly_steady(name: str) -> None:
    report = hover_report(_read(f"csv/{name}.csv"))
    # Measured: 87 s of 129 s and 86 s of 111 s, in 7-9 stretches; the rest is take-off, landing and
    # thrust changes.
    assert 0.6 * report.log_s <= report.steady_s <= report.log_s and len(report.windows) >= 2


def test_without_altitude_the_climb_from_the_vertical_speed_tells_ground_from_air() -> None:
    """Armed and idle on the ground for 20 s, a climb of 10 m, a hover: only the hover is steady flight."""
    def velocity(t: F64) -> F64:
        down = np.where(_between(t, 20.0, 25.0), -2.0, 0.0) + np.where(_between(t, 92.0, 97.0), 2.0, 0.0)
        return np.column_stack([np.zeros(t.size), np.zeros(t.size), down])
    report = hover_report(_flight(altitude=None, velocity=velocity))
    bounds = _bounds(report.windows)
    assert len(bounds) == 1 and 25.0 <= bounds[0][0] <= 26.0 and 91.0 <= bounds[0][1] <= 92.5, bounds
    assert "altitude > 1 m (from the vertical speed)" in report.windows[0].reason
