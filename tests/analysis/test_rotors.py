"""The second opinion on the rotors: hand-built flights for each rule, then the labelled real flights.

A synthetic flight steadies from 10 s to 50 s of a 60 s log: RCOU at 10 Hz with each motor at 1500 us
times its share, VIBE at 10 Hz, and 400 Hz accelerometer noise of a chosen spread.
"""

from __future__ import annotations

import itertools
import json
from functools import cache

import numpy as np
import pytest

from app.analysis.hover import HoverWindow, hover_windows
from app.analysis.rotors import (
    LINE_DAMAGE_RATIO,
    MOTOR_DAMAGE_PCT,
    VIBE_DAMAGE_RATIO,
    RotorSummary,
    SecondOpinion,
    combine,
    motor_count,
    second_opinion,
    summarize,
)
from app.logs import read_log
from app.logs.model import AccelStream, FlightLog, Identity, Series
from tests.conftest import realdata_path

WINDOWS = [HoverWindow(10.0, 50.0, "test")]
HEALTHY = ("good_prop_hover_1", "good_prop_hover_2", "good_prop_straight_line_1")
BIG_CUTS = ("20_mm_cut_hover_1", "25_mm_cut_hover_1", "25_mm_cut_straight_line_1")
NO_RCOU = "the log has no motor outputs (RCOU), so no rotor can be named"


def _log(shares: tuple[float, ...] | None = (1.0, 1.0, 1.0, 1.0),
         vibe: tuple[float, float, float] = (2, 3, 4), spread: float = 0.3,
         channels: tuple[int, ...] | None = None, params: dict[str, float] | None = None,
         frame: str | None = "QUAD/X", seed: int = 0) -> FlightLog:
    """``channels[k]``: the RCOU channel (1-based) that drives motor k+1; default Ck = motor k."""
    rng = np.random.default_rng(seed)
    t10 = np.arange(0.0, 60.0, 0.1)
    motors = None
    if shares is not None:
        pwm = np.zeros((t10.size, 14))
        for k, share in enumerate(shares):
            ch = (channels[k] if channels else k + 1) - 1
            pwm[:, ch] = 1500.0 * share + rng.normal(0.0, 5.0, t10.size)
        motors = Series("RCOU", t10, pwm, "us", tuple(f"C{i}" for i in range(1, 15)))
    v = np.column_stack([np.full(t10.size, x) for x in vibe] + [np.zeros(t10.size)])
    t = np.arange(0.0, 60.0, 1 / 400)
    acc = rng.normal(0.0, spread, (t.size, 3)) + [0.0, 0.0, -9.81]
    stream = AccelStream("IMU", 0, t, acc.astype(np.float32))
    return FlightLog("synthetic.bin", "dataflash-bin", 0, 60.0, Identity(frame=frame), accel=[stream],
                     motors_pwm=motors, params=params or {},
                     vibration=[Series("VIBE[0]", t10, v, "m/s/s", ("VibeX", "VibeY", "VibeZ", "Clip"))])


def _summary(log: FlightLog) -> RotorSummary:
    return summarize(log, WINDOWS, log.accel[0])


def _opinion(flight: FlightLog, base: FlightLog) -> SecondOpinion:
    return second_opinion(_summary(flight), _summary(base), motor_count(flight))


def _signal(op: SecondOpinion, name: str) -> tuple[str, float | None, str]:
    s = next(s for s in op.signals if s.name == name)
    return s.says, s.value, s.text


BASE_SHARES = (1.02, 0.99, 0.995, 0.995)  # a healthy airframe is never balanced


def test_the_hot_motor_is_named() -> None:
    hot = (1.02, 0.99, 0.995 * 1.06, 0.995)
    op = _opinion(_log(hot), _log(BASE_SHARES, seed=1))
    assert op.suspect_rotor == 3
    says, value, text = _signal(op, "motor_outputs")
    assert says == "damage" and value is not None and 4.0 < value < 5.0  # +6 % before renormalising
    assert text.startswith("motor 3 works 4.") and "harder than in the baseline" in text
    assert op.rotor_text.startswith("motor 3 (runs 4.")


def test_a_balanced_flight_against_a_balanced_baseline_names_no_motor() -> None:
    op = _opinion(_log(), _log(seed=1))
    assert op.suspect_rotor is None
    assert _signal(op, "motor_outputs")[0] == "healthy"
    assert op.rotor_text.startswith("no motor stands out")
    # and the unbalanced airframe against its own unbalanced baseline: shares are relative to the baseline
    assert _opinion(_log(BASE_SHARES), _log(BASE_SHARES, seed=1)).suspect_rotor is None


def test_without_motor_outputs_no_rotor_is_named() -> None:
    flight = _summary(_log(None))
    assert flight.motor_share is None
    op = second_opinion(flight, _summary(_log()), 4)
    assert op.suspect_rotor is None and op.rotor_text == NO_RCOU
    assert _signal(op, "motor_outputs")[:2] == ("no_data", None)
    assert _signal(op, "vibe")[0] == "healthy"  # the other signals still speak
    no_base = second_opinion(_summary(_log()), flight, 4)
    assert no_base.suspect_rotor is None and "baseline has no motor outputs" in no_base.rotor_text


def test_vibe_ratio_rule() -> None:
    base = _log(vibe=(2.0, 3.0, 4.0))
    says, value, text = _signal(_opinion(_log(vibe=(2.0, 3.0 * 2.5, 4.0)), base), "vibe")
    assert says == "damage" and value == pytest.approx(2.5)
    assert text.startswith("VIBE y is 2.5 x the baseline (7.50 vs 3.00 m/s^2)")
    says, value, _ = _signal(_opinion(_log(vibe=(2.0 * 1.5, 3.0, 4.0 * 0.5)), base), "vibe")
    assert says == "healthy" and value == pytest.approx(1.5) and 1.5 < VIBE_DAMAGE_RATIO
    no_vibe = _log()
    no_vibe.vibration = []
    assert _signal(_opinion(no_vibe, base), "vibe")[0] == "no_data"


def test_accel_spread_is_measured_around_each_segments_mean() -> None:
    log = _log(spread=0.3)
    step = np.repeat(np.arange(30) % 2 * 5.0, 800)  # a 5 m/s^2 jump every other 2 s segment, 10 s to 40 s
    log.accel[0].accel_mps2[4000:16000, 2] += step[:12000].astype(np.float32)
    std = _summary(log).accel_std
    assert std == pytest.approx((0.3, 0.3, 0.3), rel=0.03)
    says, value, _ = _signal(_opinion(_log(spread=0.9), log), "accel_level")
    assert says == "damage" and value == pytest.approx(3.0, rel=0.05)


def test_servo_function_maps_channels_to_motors() -> None:
    # as on a real CubeOrange quad: SERVO1/8/5/4_FUNCTION = 33/34/35/36, so motor 2 is RCOU C8
    params = {"SERVO1_FUNCTION": 33.0, "SERVO8_FUNCTION": 34.0, "SERVO5_FUNCTION": 35.0,
              "SERVO4_FUNCTION": 36.0, "SERVO2_FUNCTION": 0.0, "FRAME_CLASS": 1.0}
    hot = _log((1.0, 1.06, 1.0, 1.0), channels=(1, 8, 5, 4), params=params)
    base = _log(channels=(1, 8, 5, 4), params=params, seed=1)
    assert _opinion(hot, base).suspect_rotor == 2
    # without the parameters C1..C4 would be the motors, and C2 and C3 never run: no shares at all
    assert _summary(_log(channels=(1, 8, 5, 4))).motor_share is None


def test_motor_count_and_channels_that_never_run() -> None:
    assert motor_count(_log(params={"FRAME_CLASS": 4.0}, frame=None)) == 8
    assert motor_count(_log(frame="HEXA/X")) == 6
    assert motor_count(_log(frame="OCTAQUAD/X")) == 8
    unknown = _log((1.0, 1.0, 1.0, 1.0, 1.0, 1.0), frame=None)  # C7..C14 sit at 0 us: not motors
    assert motor_count(unknown) is None
    share = _summary(unknown).motor_share
    assert share is not None and len(share) == 6


def test_summary_round_trips_through_json() -> None:
    for summary in (_summary(_log(BASE_SHARES)), _summary(_log(None)),
                    RotorSummary(0.0, None, None, (0.0, 0.0, 0.0))):
        back = RotorSummary.from_dict(json.loads(json.dumps(summary.to_dict())))
        assert back == summary


def test_combine_weights_flights_by_their_steady_seconds() -> None:
    a = RotorSummary(30.0, (1.1, 0.9), (2.0, 2.0, 2.0), (0.2, 0.2, 0.2))
    b = RotorSummary(10.0, (0.9, 1.1), None, (0.4, 0.4, 0.4))
    c = combine([a, b])
    assert c.seconds == 40.0
    assert c.motor_share == pytest.approx((1.05, 0.95))
    assert c.vibe == pytest.approx((2.0, 2.0, 2.0))  # b has no VIBE: a's alone
    assert c.accel_std == pytest.approx((np.sqrt(0.75 * 0.04 + 0.25 * 0.16),) * 3)
    assert combine([a]) == a


def test_no_steady_stretch_or_no_baseline_says_no_data() -> None:
    empty = summarize(_log(), [], _log().accel[0])
    for op in (second_opinion(empty, _summary(_log()), 4), second_opinion(_summary(_log()), None, 4)):
        assert op.suspect_rotor is None and {s.says for s in op.signals} == {"no_data"}


# Real flights. Windows are whatever hover_windows finds: the numbers below hold with margin for any
# steady stretches of these flights (measured also on halves of them), not for one exact choice.

@cache
def _real(name: str) -> tuple[RotorSummary, int | None]:
    folder = "octo" if name.startswith("octo") else "propcut"
    log = read_log(realdata_path(f"{folder}/{name}.BIN"))
    windows = hover_windows(log)
    assert windows, f"{name}: no steady stretch"
    return summarize(log, windows, log.accel[0]), motor_count(log)


BASELINES = [(h,) for h in HEALTHY] + list(itertools.combinations(HEALTHY, 2))


def _real_opinion(flight: str, baseline: tuple[str, ...]) -> SecondOpinion:
    summary, motors = _real(flight)
    return second_opinion(summary, combine([_real(b)[0] for b in baseline]), motors)


@pytest.mark.realdata
@pytest.mark.parametrize("baseline", BASELINES, ids="+".join)
def test_the_20_and_25_mm_cuts_name_the_same_motor_against_every_healthy_baseline(
        baseline: tuple[str, ...]) -> None:
    ops = {cut: _real_opinion(cut, baseline) for cut in BIG_CUTS}
    named = {op.suspect_rotor for op in ops.values()}
    assert len(named) == 1 and None not in named, {c: op.rotor_text for c, op in ops.items()}
    assert named == {1}  # as measured; which motor carried the cut is not recorded
    for cut in ("25_mm_cut_hover_1", "25_mm_cut_straight_line_1"):  # 20 mm is within the healthy range
        assert _signal(ops[cut], "motor_outputs")[0] == "damage", ops[cut].signals[0].text


@pytest.mark.realdata
@pytest.mark.parametrize("baseline", BASELINES, ids="+".join)
def test_healthy_flights_stay_within_the_healthy_range(baseline: tuple[str, ...]) -> None:
    for flight in set(HEALTHY) - set(baseline):
        op = _real_opinion(flight, baseline)
        assert [s.says for s in op.signals] == ["healthy"] * 4, [s.text for s in op.signals]
        value = op.signals[0].value
        assert value is not None and value < MOTOR_DAMAGE_PCT


@pytest.mark.realdata
def test_the_octo_has_no_motor_outputs_but_vibe_sees_the_cut() -> None:
    op = _real_opinion("octo_cut35mm_07", ("octo_healthy_02",))
    assert op.suspect_rotor is None and op.rotor_text == NO_RCOU
    says, value, text = _signal(op, "vibe")
    assert says == "damage" and value is not None and value > 2 * VIBE_DAMAGE_RATIO, text
    assert _signal(op, "accel_level")[0] == "damage"
    says, value, text = _signal(op, "rotor_line")
    assert says == "damage" and value is not None and value > LINE_DAMAGE_RATIO, text
    assert _real("octo_cut35mm_07")[1] == 8
