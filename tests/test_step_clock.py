"""A filter's ``step`` called faster than once per dt of real time is refused, whatever its time
stamps (cueing.washout.step_clock); jitter, hiccups, pauses and slow motion are not, nor a filter
made for offline use (real_time=False) or its run."""

import sys
from pathlib import Path

import numpy as np
import pytest

from cueing import HeadMotion, InputError
from cueing.motion import STANDARD_GRAVITY
from cueing.scoring.blackbox import CallableWashout, ExternalWashout
from cueing.washout import ClassicalParams, ClassicalWashout, step_clock
from cueing.washout.mpc import MPCWashout
from cueing.washout.step_clock import EARLY_CALLS, EARLY_RATIO, MIN_ADVANCE_RATIO, WINDOW, StepClock
from platforms import PoseTrajectory, load_platform

PLATFORM = load_platform("hexapod-1.2m")
DT = 0.01
REST = ([0.0, 0.0, -STANDARD_GRAVITY], [0.0, 0.0, 0.0])
PUSH = ([3.0, 1.0, -STANDARD_GRAVITY], [0.1, 0.0, 0.05])  # a 0.3-g surge and a roll: the legs move
PROGRAM = Path(__file__).parent / "data" / "external_filter.py"


class Loop:
    """The real time of a loop's calls: ``period`` [s] apart (or at the given times)."""

    def __init__(self, period=None, times=None):
        self.times = iter(times) if times is not None else None
        self.period, self.now = period, 1000.0

    def __call__(self):
        if self.times is not None:
            return float(next(self.times))
        self.now += self.period
        return self.now


@pytest.fixture
def loop_at(monkeypatch):
    """Make the filters built next see calls ``period`` [s] apart in real time."""
    def make(period):
        monkeypatch.setattr(step_clock, "_CLOCK", Loop(period))
    return make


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


def test_a_loop_at_ten_times_the_filter_rate_is_refused_at_its_eleventh_call(loop_at):
    # Without the check, this loop plays the filter's 0.01-s steps in 1 ms each: ten times its leg
    # speed limit. The first EARLY_CALLS calls are taken, the next is refused and so is every one after.
    loop_at(0.001)
    washout = ClassicalWashout(platform=PLATFORM)
    stamps = 100.0 + DT * np.arange(EARLY_CALLS + 10)  # it counts its own stamps, t += dt
    assert _refused_at(washout, stamps) == EARLY_CALLS
    for t in stamps[EARLY_CALLS + 1:EARLY_CALLS + 5]:
        with pytest.raises(InputError, match=r"^t: the last 10 calls came 0.001 s apart on average in real time, "
                                             r"under 0.2 of the filter's dt = 0.01 s.*10 times faster.*"
                                             r"real_time=False"):
            washout.step(float(t), *PUSH)


def test_a_refused_call_is_not_taken(loop_at):
    loop_at(0.001)
    refused, twin = ClassicalWashout(platform=PLATFORM), ClassicalWashout(platform=PLATFORM, real_time=False)
    stamps = DT * np.arange(EARLY_CALLS + 1)
    assert _refused_at(refused, stamps) == EARLY_CALLS
    for t in stamps[:EARLY_CALLS]:
        twin.step(float(t), *PUSH)
    # A call a second later lifts the window's mean over the line: both take it, from the same state.
    step_clock._CLOCK.now += 1.0
    a, b = refused.step(float(stamps[-1]), *PUSH), twin.step(float(stamps[-1]), *PUSH)
    assert np.array_equal(a.pose, b.pose) and a.seat_load_g == b.seat_load_g
    assert np.any(a.pose != 0.0)


@pytest.mark.parametrize("ratio, refused_at", [(0.15, EARLY_CALLS), (0.25, WINDOW), (0.45, WINDOW), (0.55, None),
                                               (1.0, None), (3.0, None)])
def test_the_lines_are_a_fifth_of_dt_over_ten_calls_and_half_over_fifty(ratio, refused_at):
    # A loop 1 / ratio times the filter's rate; its stamps say nothing (they count dt a call).
    assert (EARLY_RATIO, MIN_ADVANCE_RATIO) == (0.2, 0.5)
    clock = StepClock(DT, clock=Loop(ratio * DT))
    assert _refused_at(clock, DT * np.arange(200)) == refused_at


def test_jitter_of_twice_dt_either_way_is_never_refused():
    # A call off by e in (-2 dt, 2 dt) moves a ten-call mean by under 4 dt / 10: at least 0.6 dt.
    rng = np.random.default_rng(3)
    for jitter in (0.5, 1.0, 1.99):
        calls = np.sort(DT * (np.arange(20000) + rng.uniform(-jitter, jitter, 20000)))
        assert _refused_at(StepClock(DT, clock=Loop(times=calls)), DT * np.arange(20000)) is None, jitter
    # The worst case, alternately late and early:
    calls = DT * (np.arange(2000) + np.where(np.arange(2000) % 2 == 0, 0.45, -0.45))
    assert _refused_at(StepClock(DT, clock=Loop(times=calls)), DT * np.arange(2000)) is None


def test_a_loop_that_keeps_real_time_is_not_refused_whatever_its_stamps():
    k = np.arange(3000)
    paused = np.concatenate([DT * k[:100], np.full(300, DT * 99), DT * (99 + k[1:101])])  # at dt, held, at dt
    hiccups = DT * (k - np.clip(k % WINDOW - (WINDOW - 19), 0, None))  # held 19 calls of every 50
    slow_motion = 0.25 * DT * k  # a simulator's own time at a quarter of real time (once refused)
    coarse = np.floor(DT * k / 0.0156) * 0.0156  # held 1 or 2 calls, then 15.6 ms on
    constant, restarted, backwards = np.zeros(300), DT * (k % 5), -0.001 * k
    for stamps in (paused, hiccups, slow_motion, coarse, constant, restarted, backwards):
        assert _refused_at(StepClock(DT, clock=Loop(DT)), stamps) is None


@pytest.mark.parametrize("stamps", [
    DT * np.arange(3000),  # it counts its own stamps (t += dt): passed at any speed when the stamps were judged
    np.floor(np.arange(3000) * 0.001 / 0.002) * 0.002,  # on a 2-ms clock
    np.floor(np.arange(3000) * 0.001 * 30) / 30,  # stamped with a 30-Hz frame time (held 33 calls: a "pause")
    np.zeros(3000),  # t = 0 on every call
    np.floor(np.arange(3000) * 0.001),  # whole seconds
    0.001 * (np.arange(3000) - np.arange(3000) // 10),  # sending every tenth frame twice
], ids=["t += dt", "2-ms clock", "30-Hz frames", "t = 0", "whole seconds", "repeated frames"])
def test_a_1_khz_loop_is_refused_at_its_eleventh_call_whatever_its_stamps(stamps):
    # The stamps once decided: the first three passed (the legs at 10 times their speed limit), and so
    # did stamps that stand still or jump.
    assert _refused_at(StepClock(DT, clock=Loop(0.001)), stamps) == EARLY_CALLS


def test_offline_a_filter_made_with_real_time_false_and_run_are_not_checked(loop_at):
    loop_at(0.001)  # a loop ten times faster than real time, with no platform
    motion = HeadMotion(DT * np.arange(300), np.tile(PUSH[0], (300, 1)), np.tile(PUSH[1], (300, 1)))
    offline = ClassicalWashout(platform=PLATFORM, real_time=False)
    assert _refused_at(offline, motion.t) is None
    assert _refused_at(offline.with_params(ClassicalParams()), motion.t) is None  # kept by with_params
    checked = ClassicalWashout(platform=PLATFORM)
    assert _refused_at(checked, motion.t) == EARLY_CALLS
    run = checked.run(motion)
    fresh = ClassicalWashout(platform=PLATFORM, real_time=False)
    np.testing.assert_array_equal(run.pose, [fresh.step(float(t), *PUSH).pose for t in motion.t])
    mpc = MPCWashout(PLATFORM, dt=DT, time_limit=1.0)
    mpc.run(motion)  # steps itself, unchecked
    assert _refused_at(mpc, motion.t, REST) == EARLY_CALLS  # and its step is checked again after
    with pytest.raises(InputError, match=r"real_time: expected True or False, got 1"):
        ClassicalWashout(platform=PLATFORM, real_time=1)


def test_the_server_steps_its_filter_on_the_real_clock_unrefused(monkeypatch):
    # The rest of the suite runs the step clock on a slow fake (conftest.py); the server, on the real one.
    import socket
    import time

    from test_server import Receiver, Running, _config, _send_motion

    monkeypatch.setattr(step_clock, "_CLOCK", time.perf_counter)
    rx = Receiver()
    run = Running(_config(rx, filter_rate_hz=100.0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        _send_motion(tx, run.address, 0.0, 1.5, 0, scale=2.0)
        run.stop()
    finally:
        tx.close()
        rx.close()
    assert run.server.filter_error is None and run.server.stats.filter_errors == 0
    assert run.server.stats.filter_steps - run.server.stats.idle_steps > 100


def test_reset_forgets_the_calls(loop_at):
    loop_at(0.001)
    washout = ClassicalWashout(platform=PLATFORM)
    assert _refused_at(washout, DT * np.arange(EARLY_CALLS + 1)) == EARLY_CALLS
    washout.reset()
    assert _refused_at(washout, DT * np.arange(EARLY_CALLS)) is None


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
def test_every_filter_refuses_the_fast_loop(make, loop_at):
    loop_at(0.001)
    washout = make()
    assert _refused_at(washout, DT * np.arange(2 * WINDOW), REST) == EARLY_CALLS
    washout.reset()
    step_clock._CLOCK.period = DT  # once per dt of real time
    assert _refused_at(washout, DT * np.arange(2 * WINDOW), REST) is None


def test_an_external_program_is_not_sent_the_refused_sample(loop_at):
    loop_at(0.001)
    with ExternalWashout([sys.executable, str(PROGRAM), "--stream"], PLATFORM, DT, mode="stream") as washout:
        assert _refused_at(washout, DT * np.arange(2 * WINDOW), REST) == EARLY_CALLS
        # The program is still the same one, in step with the calls it was sent: it answers the
        # next call (a second later: over the line) without a protocol error.
        step_clock._CLOCK.now += 1.0
        command = washout.step(DT * EARLY_CALLS, *REST)
        assert command.valid_input and np.all(np.isfinite(command.pose))
