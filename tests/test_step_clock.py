"""A filter's ``step`` called faster than once per dt is refused, from its time stamps
(cueing.washout.step_clock); jitter, hiccups, pauses and restarts of the stamps are not."""

import sys
from pathlib import Path

import numpy as np
import pytest

from cueing import InputError
from cueing.motion import STANDARD_GRAVITY
from cueing.scoring.blackbox import CallableWashout, ExternalWashout
from cueing.washout import ClassicalWashout
from cueing.washout.mpc import MPCWashout
from cueing.washout.step_clock import MIN_ADVANCE_RATIO, PAUSE_CALLS, WINDOW, StepClock
from platforms import PoseTrajectory, load_platform

PLATFORM = load_platform("hexapod-1.2m")
DT = 0.01
REST = ([0.0, 0.0, -STANDARD_GRAVITY], [0.0, 0.0, 0.0])
PUSH = ([3.0, 1.0, -STANDARD_GRAVITY], [0.1, 0.0, 0.05])  # a 0.3-g surge and a roll: the legs move
PROGRAM = Path(__file__).parent / "data" / "external_filter.py"


def _refused_at(clock_or_filter, stamps, sample=PUSH) -> int | None:
    """The index of the first stamp refused (None: all taken)."""
    for k, t in enumerate(stamps):
        try:
            if isinstance(clock_or_filter, StepClock):
                clock_or_filter.check(float(t))
            else:
                clock_or_filter.step(float(t), *sample)
        except InputError as error:
            assert str(error).startswith("t: "), error
            return k
    return None


def test_a_loop_at_ten_times_the_filter_rate_is_refused_at_its_eleventh_call():
    # Without the check, this loop plays the filter's 0.01-s steps in 1 ms each: ten times its leg
    # speed limit. The first WINDOW calls are taken, the next is refused and so is every one after.
    washout = ClassicalWashout(platform=PLATFORM)
    stamps = 100.0 + 0.001 * np.arange(WINDOW + 10)
    assert _refused_at(washout, stamps) == WINDOW
    for t in stamps[WINDOW + 1:WINDOW + 5]:
        with pytest.raises(InputError, match=r"advanced t by 0.001 s a call on average, under half the filter's "
                                             r"dt = 0.01 s.*10 times faster.*dt=0.001"):
            washout.step(float(t), *PUSH)


def test_a_refused_call_is_not_taken():
    refused, twin = ClassicalWashout(platform=PLATFORM), ClassicalWashout(platform=PLATFORM)
    stamps = 0.001 * np.arange(WINDOW + 1)
    assert _refused_at(refused, stamps) == WINDOW
    for t in stamps[:WINDOW]:
        twin.step(float(t), *PUSH)
    # A stamp a second later lifts the window's mean over the line: both take it, from the same state.
    a, b = refused.step(float(stamps[WINDOW]) + 1.0, *PUSH), twin.step(float(stamps[WINDOW]) + 1.0, *PUSH)
    assert np.array_equal(a.pose, b.pose) and a.seat_load_g == b.seat_load_g
    assert np.any(a.pose != 0.0)


@pytest.mark.parametrize("ratio, refused", [(0.45, True), (0.55, False), (1.0, False), (3.0, False)])
def test_the_line_is_half_the_filter_dt(ratio, refused):
    assert MIN_ADVANCE_RATIO == 0.5
    clock = StepClock(DT)
    stamps = ratio * DT * np.arange(200)
    assert _refused_at(clock, stamps) == (WINDOW if refused else None)


def test_jitter_of_twice_dt_either_way_is_never_refused():
    # A stamp off by e in (-2 dt, 2 dt) moves a ten-call mean by under 4 dt / 10: at least 0.6 dt.
    rng = np.random.default_rng(3)
    for jitter in (0.5, 1.0, 1.99):
        stamps = DT * (np.arange(20000) + rng.uniform(-jitter, jitter, 20000))
        assert _refused_at(StepClock(DT), stamps) is None, jitter
    # The worst case, alternately late and early, with every stamp still rising:
    stamps = DT * (np.arange(2000) + np.where(np.arange(2000) % 2 == 0, 0.45, -0.45))
    assert np.all(np.diff(stamps) > 0)
    assert _refused_at(StepClock(DT), stamps) is None


def test_stamps_that_carry_no_rate_are_not_judged():
    k = np.arange(300)
    constant = np.zeros(300)  # t = 0 on every call
    paused = np.concatenate([DT * k[:100], np.full(300, DT * 99), DT * (99 + k[1:101])])  # at dt, held, at dt
    hiccups = DT * (k - np.clip(k % WINDOW - (WINDOW - PAUSE_CALLS), 0, None))  # held 19 calls of every 50
    assert np.diff(hiccups).min() == 0 and np.max(np.bincount(np.unique(hiccups, return_inverse=True)[1])) == PAUSE_CALLS
    restarted = DT * (k % 100)  # a simulator time reset every 100 calls
    backwards = -0.001 * k
    for stamps in (constant, paused, hiccups, restarted, backwards):
        assert _refused_at(StepClock(DT), stamps) is None


@pytest.mark.parametrize("stamps", [
    np.floor(np.arange(300) * 0.001 / 0.002) * 0.002,  # a 1-kHz loop on a 2-ms clock
    np.floor(np.arange(300) * 0.001 / 0.0156) * 0.0156,  # ... on a 15.6-ms clock (held 15 or 16 calls)
    0.001 * (np.arange(300) - np.arange(300) // 10),  # ... sending every tenth frame twice
], ids=["2-ms clock", "15.6-ms clock", "repeated frames"])
def test_a_fast_loop_with_repeated_stamps_is_refused(stamps):
    # Each repeat once restarted the count of rising stamps, and the check never ran: the 2-ms
    # clock's run on the classical washout asked 4.1 times the leg speed limit and 79 times its
    # acceleration limit.
    assert _refused_at(StepClock(DT), stamps) is not None


def test_a_100_hz_loop_on_a_coarse_clock_is_not_refused():
    stamps = np.floor(DT * np.arange(3000) / 0.0156) * 0.0156  # held 1 or 2 calls, then 15.6 ms on
    assert _refused_at(StepClock(DT), stamps) is None


def test_reset_forgets_the_stamps():
    washout = ClassicalWashout(platform=PLATFORM)
    assert _refused_at(washout, 0.001 * np.arange(WINDOW + 1)) == WINDOW
    washout.reset()
    assert _refused_at(washout, 0.001 * WINDOW + DT * np.arange(2 * WINDOW)) is None


def test_the_limits_hold_on_the_stamps_once_the_calls_come_once_per_dt():
    # The check is what makes the limiter's guarantee one in real time: commands taken at the
    # stamps they were given for, at the filter's rate, stay inside the legs' limits.
    washout = ClassicalWashout(platform=PLATFORM)
    stamps = DT * np.arange(600) + np.random.default_rng(0).uniform(-0.3, 0.3, 600) * DT
    poses = [washout.step(float(t), *PUSH).pose for t in stamps]
    poses = np.array([np.zeros(6), np.zeros(6)] + poses)
    report = PLATFORM.check(PoseTrajectory(DT * np.arange(len(poses)), poses))
    assert report.ok, report.violations[:3]


def _callable():
    return CallableWashout(lambda t, sample: [0.0] * 6, PLATFORM, DT)


@pytest.mark.parametrize("make", [lambda: MPCWashout(PLATFORM, dt=DT), _callable], ids=["mpc", "callable"])
def test_every_filter_refuses_the_fast_loop(make):
    washout = make()
    assert _refused_at(washout, 0.001 * np.arange(2 * WINDOW), REST) == WINDOW
    washout.reset()
    assert _refused_at(washout, DT * np.arange(2 * WINDOW), REST) is None


def test_an_external_program_is_not_sent_the_refused_sample():
    with ExternalWashout([sys.executable, str(PROGRAM), "--stream"], PLATFORM, DT, mode="stream") as washout:
        assert _refused_at(washout, 0.001 * np.arange(2 * WINDOW), REST) == WINDOW
        # The program is still the same one, in step with the calls it was sent: it answers the
        # next call (a second later: over the line) without a protocol error.
        command = washout.step(0.001 * WINDOW + 1.0, *REST)
        assert command.valid_input and np.all(np.isfinite(command.pose))
