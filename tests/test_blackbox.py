"""Black-box washout wrappers: a team's Python callable or external program behind the washout protocol.

The external program is tests/data/external_filter.py (a known recursion, see its docstring);
``Reference`` below re-implements it, so the wrappers' plumbing (CSV layout, column order, time
base, stream protocol) must be exact for the trajectories to agree to the last bit.
"""

import gc
import math
import os
import re
import signal
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from cueing import STANDARD_GRAVITY, HeadMotion, InputError, SolverError, maneuvers
from cueing.evaluation import evaluate
from cueing.scoring import blackbox
from cueing.scoring.blackbox import CallableWashout, ExternalWashout, MotionSample
from cueing.washout import ClassicalWashout, WashoutCommand
from platforms import PoseTrajectory, load_platform

PROGRAM = Path(__file__).parent / "data" / "external_filter.py"
BATCH = [sys.executable, str(PROGRAM)]
STREAM = [sys.executable, str(PROGRAM), "--stream"]
PLATFORM = load_platform("hexapod-1.2m")
DT = 0.01


class Reference:
    """tests/data/external_filter.py's recursion, re-implemented from its docstring (same float order)."""

    G, K_T, OMEGA, ZETA, K_R, LEAK = 9.80665, 0.5, 2.0, 1.0, 0.5, 0.5

    def __init__(self, dt=DT):
        self.dt = dt
        self.reset()

    def reset(self):
        self.p, self.v = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        self.r = self.phi = self.theta = 0.0

    def __call__(self, t, sample):
        fx, fy, fz = map(float, sample.specific_force)
        wy = float(sample.angular_velocity[1])
        ax = float(sample.angular_acceleration[0])
        dt, out = self.dt, []
        for i, u in enumerate((self.K_T * fx, self.K_T * fy, self.K_T * (fz + self.G))):
            a = u - 2.0 * self.ZETA * self.OMEGA * self.v[i] - self.OMEGA * self.OMEGA * self.p[i]
            self.v[i] += a * dt
            self.p[i] += self.v[i] * dt
            out.append(self.p[i])
        self.r += (self.K_R * ax - self.LEAK * self.r) * dt
        self.phi += (self.r - self.LEAK * self.phi) * dt
        self.theta += (self.K_R * wy - self.LEAK * self.theta) * dt
        return out + [self.phi, self.theta, 0.0]


def _children() -> dict[int, str]:
    """{pid: state} of this process's children, from /proc (Z = zombie)."""
    me, out = os.getpid(), {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == me:
                out[int(entry)] = fields[0]
    return out


@pytest.fixture(autouse=True)
def no_leftover_processes():
    """Every test: no child process (running or zombie) left behind that was not there before."""
    before = set(_children())
    yield
    gc.collect()
    left = {pid: state for pid, state in _children().items() if pid not in before}
    assert not left, f"leftover child processes (pid: state): {left}"


def _short_motion(seconds=2.0, wild=False):
    t = np.round(np.arange(0.0, seconds + DT / 2, DT), 10)
    f = np.column_stack([0.8 * np.sin(2.0 * t), 0.3 * np.sin(1.3 * t), -STANDARD_GRAVITY + 0.5 * np.sin(0.7 * t)])
    w = np.column_stack([0.2 * np.sin(1.1 * t), 0.1 * np.cos(0.9 * t), 0.05 * np.sin(0.5 * t)])
    return HeadMotion(t, f, w)


@pytest.fixture(scope="module")
def impulse():
    return maneuvers.load("seed-otolith-impulse")


@pytest.fixture(scope="module")
def dutch_roll():
    return maneuvers.load("jsbsim-c172x-dutch-roll")


@pytest.fixture(scope="module")
def short():
    return _short_motion()


# ---------------------------------------------------------------------- the three agree exactly

@pytest.mark.parametrize("name", ["seed-otolith-impulse", "jsbsim-c172x-dutch-roll"])
def test_callable_batch_and_stream_agree_to_the_bit(name, impulse, dutch_roll):
    motion = {"seed-otolith-impulse": impulse, "jsbsim-c172x-dutch-roll": dutch_roll}[name]
    expected = CallableWashout(Reference(), PLATFORM, DT).run(motion)
    batch = ExternalWashout(BATCH, PLATFORM, DT).run(motion)
    with ExternalWashout(STREAM, PLATFORM, DT, mode="stream") as stream:
        streamed = stream.run(motion)
    for got in (batch, streamed):
        np.testing.assert_array_equal(got.t, motion.t)
        np.testing.assert_allclose(got.pose, expected.pose, rtol=0, atol=1e-12)
    # The maneuver actually drives the filter (a wrapper returning zeros would agree with nothing).
    moving = np.abs(expected.pose).max(axis=0) > 1e-4
    assert moving.sum() >= (1 if name.startswith("seed") else 3), np.abs(expected.pose).max(axis=0)


def test_placeholders_give_the_same_as_stdin_stdout(short):
    piped = ExternalWashout(BATCH, PLATFORM, DT).run(short)
    as_files = ExternalWashout(BATCH + ["--input", "{input}", "--output", "{output}"], PLATFORM, DT).run(short)
    as_string = ExternalWashout(f"{sys.executable} {PROGRAM} --input={{input}}", PLATFORM, DT).run(short)
    np.testing.assert_array_equal(as_files.pose, piped.pose)
    np.testing.assert_array_equal(as_string.pose, piped.pose)
    assert np.abs(piped.pose[:, :5]).min(axis=0).max() > 0 and np.abs(piped.pose[:, 5]).max() == 0


def test_callable_around_classical_step_reproduces_classical_run(dutch_roll):
    classical = ClassicalWashout(platform=PLATFORM, dt=DT)
    inner = ClassicalWashout(platform=PLATFORM, dt=DT)
    # A filter's reset keeps its limiter's state (a platform's, moving or not): a replay on the
    # inner filter's virtual platform resets that too.
    wrapped = CallableWashout(lambda t, s: inner.step(t, s.specific_force, s.angular_velocity).pose,
                              PLATFORM, DT, name="classical.step", reset=lambda: (inner.reset(), inner.limiter.reset()))
    first = wrapped.run(dutch_roll)
    inner.step(0.0, [5.0, 0, -9.0], [0.3, 0, 0])  # dirty the inner state: run must reset it
    again = wrapped.run(dutch_roll)
    reference = classical.run(dutch_roll)
    np.testing.assert_array_equal(first.pose, reference.pose)
    np.testing.assert_array_equal(again.pose, reference.pose)
    assert np.abs(reference.pose).max() > 1e-3


def test_evaluate_on_external_program_equals_its_callable_twin(impulse):
    external = evaluate(ExternalWashout(BATCH, PLATFORM, DT), "seed-otolith-impulse")
    twin = evaluate(CallableWashout(Reference(), PLATFORM, DT), "seed-otolith-impulse")
    classical = evaluate(ClassicalWashout(platform=PLATFORM, dt=DT), "seed-otolith-impulse")
    assert math.isfinite(external.cost.total) and external.cost.total > 0
    assert external.cost.total == pytest.approx(twin.cost.total, rel=1e-12, abs=0)
    assert external.cost.total != pytest.approx(classical.cost.total, rel=1e-3)  # a different filter
    assert external.envelope.ok == twin.envelope.ok


# ---------------------------------------------------------------------- real-time step

def test_stream_step_matches_run_and_reset_restarts(short):
    with ExternalWashout(STREAM, PLATFORM, DT, mode="stream") as washout:
        poses = washout.run(short).pose
        first = washout.process
        washout.reset()
        assert first.poll() is not None and washout.process is not first  # restarted, old one reaped
        a = short.angular_acceleration
        commands = [washout.step(t, f, w, aa) for t, f, w, aa in
                    zip(short.t[:50], short.specific_force, short.angular_velocity, a)]
        assert all(isinstance(c, WashoutCommand) and c.valid_input and not c.limited for c in commands)
        np.testing.assert_array_equal(np.array([c.pose for c in commands]), poses[:50])
        assert [c.t for c in commands] == short.t[:50].tolist()
        process = washout.process
    assert process.poll() is not None and washout.process is None


def test_callable_step_equals_run_and_backward_difference_default(short):
    washout = CallableWashout(Reference(), PLATFORM, DT)
    run = washout.run(short).pose
    washout.reset()
    stepped = np.array([washout.step(t, f, w, a).pose for t, f, w, a in
                        zip(short.t, short.specific_force, short.angular_velocity, short.angular_acceleration)])
    np.testing.assert_array_equal(stepped, run)

    seen = []
    recorder = CallableWashout(lambda t, s: seen.append(s) or np.zeros(6), PLATFORM, DT)
    recorder.step(0.0, [0, 0, -9.8], [0.1, 0.2, 0.3])
    recorder.step(0.01, [0, 0, -9.8], [0.2, 0.2, 0.0])
    np.testing.assert_allclose(seen[0].angular_acceleration, [10.0, 20.0, 30.0])  # from rest after reset
    np.testing.assert_allclose(seen[1].angular_acceleration, [10.0, 0.0, -30.0])
    assert all(isinstance(s, MotionSample) for s in seen)


def test_a_filter_that_starts_away_from_neutral_is_scored_as_the_jump_it_is():
    # The platform starts at neutral at rest: a team's filter whose first command is 0.15 m of
    # sway asks for it in one sample. Checked from the first pose, the run scored envelope-ok.
    held = CallableWashout(lambda t, s: [0.0, 0.15, 0.0, 0.0, 0.0, 0.0], PLATFORM, DT)
    report = evaluate(held, "seed-otolith-impulse").envelope
    assert not report.ok
    assert {v.kind for v in report.violations if v.index <= 1} >= {"speed", "acceleration"}
    assert all(v.time <= DT for v in report.violations)  # the jump only: then it holds still
    assert evaluate(CallableWashout(Reference(), PLATFORM, DT), "seed-otolith-impulse").envelope.ok


def test_invalid_input_sample_is_rest_and_flagged():
    seen = []
    washout = CallableWashout(lambda t, s: seen.append(s) or np.zeros(6), PLATFORM, DT)
    command = washout.step(0.0, [math.nan, 0, -9.8], [0, 0, 0])
    assert not command.valid_input and washout.invalid_samples == 1
    np.testing.assert_array_equal(seen[0].specific_force, [0.0, 0.0, -STANDARD_GRAVITY])
    assert washout.step(0.01, [0, 0, -9.8], [0, 0, 0]).valid_input
    # Beyond the plausible (50 g, 50 rad/s) as for the filters; a bad time is an error, before
    # the function is called.
    assert not washout.step(0.02, [1e300, 0, -9.8], [0, 0, 0]).valid_input
    assert not washout.step(0.03, [0, 0, -9.8], [0, 60.0, 0]).valid_input
    assert washout.invalid_samples == 3 and len(seen) == 4
    np.testing.assert_array_equal(seen[3].angular_velocity, [0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="t: expected a finite number"):
        washout.step(None, [0, 0, -9.8], [0, 0, 0])
    assert len(seen) == 4


def test_run_hands_the_function_a_sample_beyond_the_plausible_as_rest():
    # As step does (test_invalid_input_sample_is_rest_and_flagged), so that run equals repeated step.
    t = np.round(np.arange(0, 0.2, DT), 10)
    f = np.tile([1.0, 0.0, -STANDARD_GRAVITY], (t.size, 1))
    f[7, 1] = 1e6
    seen = []
    washout = CallableWashout(lambda t, s: seen.append((s.specific_force.copy(), s.angular_velocity.copy()))
                              or np.zeros(6), PLATFORM, DT)
    washout.run(HeadMotion(t, f, np.zeros((t.size, 3))))
    np.testing.assert_array_equal(seen[7][0], [0.0, 0.0, -STANDARD_GRAVITY])
    np.testing.assert_array_equal(seen[6][0], [1.0, 0.0, -STANDARD_GRAVITY])
    assert len(seen) == t.size


def test_sample_is_read_only(short):
    def writer(t, sample):
        sample.specific_force[0] = 1.0
        return np.zeros(6)

    for call in (lambda w: w.run(short), lambda w: w.step(0.0, [0, 0, -9.8], [0, 0, 0])):
        with pytest.raises(SolverError, match=r"function 'writer', sample 0 \(t = 0\.0 s\).*read-only") as info:
            call(CallableWashout(writer, PLATFORM, DT))
        assert isinstance(info.value.__cause__, ValueError)


class Counter:
    """A stateful filter: x grows by 1 mm per sample; reset() puts it back."""

    def __init__(self):
        self.n = 0
        self.resets = 0

    def __call__(self, t, sample):
        self.n += 1
        return [1e-3 * self.n, 0, 0, 0, 0, 0]

    def reset(self):
        self.n = 0
        self.resets += 1


def test_reset_hook_forms(short):
    counter = Counter()
    washout = CallableWashout(counter, PLATFORM, DT)  # an object with __call__ and reset
    assert washout.name == "Counter"
    first, second = washout.run(short).pose, washout.run(short).pose
    np.testing.assert_array_equal(first, second)
    assert first[-1, 0] == pytest.approx(1e-3 * len(short)) and counter.resets == 3  # init + two runs

    other = Counter()
    plain = CallableWashout(lambda t, s: other(t, s), PLATFORM, DT, reset=other)  # object with reset()
    plain.run(short)
    assert plain.run(short).pose[-1, 0] == pytest.approx(1e-3 * len(short))
    calls = []
    CallableWashout(lambda t, s: np.zeros(6), PLATFORM, DT, reset=lambda: calls.append(1)).reset()
    assert calls == [1, 1]
    with pytest.raises(InputError, match="reset: expected a callable or an object with reset"):
        CallableWashout(lambda t, s: np.zeros(6), PLATFORM, DT, reset=3)
    with pytest.raises(InputError, match="function: expected a callable"):
        CallableWashout("not callable", PLATFORM, DT)


# ---------------------------------------------------------------------- a broken callable

@pytest.mark.parametrize("bad, came", [
    (np.zeros(5), r"shape \(5,\)"),
    ([0, 0, 0, 0, math.nan, 0], r"non-finite: pitch"),
    ([0, math.inf, 0, 0, 0, 0], r"non-finite: y"),
    ("abc", r"'abc' \(str\)"),
    (None, r"shape \(\)"),
    (np.zeros((6, 1)), r"shape \(6, 1\)"),
])
def test_broken_callable_output_is_a_clear_error(bad, came, short):
    def team_filter(t, sample):
        return bad if t >= 0.03 - 1e-9 else np.zeros(6)

    washout = CallableWashout(team_filter, PLATFORM, DT)
    with pytest.raises(InputError, match=r"function 'team_filter', sample 3 \(t = 0\.03 s\): expected a .*pose.*"
                                         + came):
        washout.run(short)
    washout.reset()
    for k in range(3):
        washout.step(short.t[k], [0, 0, -9.8], [0, 0, 0])
    with pytest.raises(InputError, match=r"sample 3 \(t = 0\.03 s\)"):
        washout.step(short.t[3], [0, 0, -9.8], [0, 0, 0])


def test_callable_that_raises_is_a_solver_error(short):
    def explode(t, sample):
        if t > 0.1:
            raise ZeroDivisionError("boom")
        return np.zeros(6)

    with pytest.raises(SolverError, match=r"sample 11 \(t = 0\.11 s\).*ZeroDivisionError: boom"):
        CallableWashout(explode, PLATFORM, DT).run(short)


# ---------------------------------------------------------------------- a broken program

@pytest.mark.parametrize("mode", ["batch", "stream"])
def test_nan_at_sample_k_names_k_its_time_and_the_cell(mode, short):
    command = (STREAM if mode == "stream" else BATCH) + ["--nan-at", "37"]
    line = 37 + (1 if mode == "stream" else 2) + 1  # after the header (and batch's comment line)
    washout = ExternalWashout(command, PLATFORM, DT, mode=mode)
    with pytest.raises(InputError, match=rf"line {line} \(the pose for sample 37, t = 0\.37 s\), column 2 \(x_m\): "
                                         r"expected a finite number, got 'nan'"):
        washout.run(short)
    assert washout.process is None


@pytest.mark.parametrize("mode", ["batch", "stream"])
def test_exit_code_is_reported_with_stderr_tail(mode, short):
    command = (STREAM if mode == "stream" else BATCH) + ["--exit-code", "3"]
    washout = ExternalWashout(command, PLATFORM, DT, mode=mode)
    with pytest.raises(SolverError, match=r"exit status 3\)?; its stderr ends with:\n\s+external_filter: failing "
                                          r"on purpose with exit code 3"):
        washout.run(short)
    assert washout.process is None


def test_short_output_names_the_missing_line(short):
    n = len(short)
    with pytest.raises(InputError, match=rf"stdout, line {n + 2}: expected {n} pose rows \(one per input sample\), "
                                         rf"got {n - 1}: .*row for sample {n - 1} \(t = 2\.0 s\)"):
        ExternalWashout(BATCH + ["--short"], PLATFORM, DT).run(short)


def test_times_must_match_the_input_sample_for_sample(short, tmp_path):
    program = tmp_path / "skipper.py"  # echoes the filter's output without the row of sample 5
    program.write_text("import subprocess, sys\n"
                       f"out = subprocess.run([sys.executable, {str(PROGRAM)!r}], stdin=sys.stdin, "
                       "capture_output=True, text=True).stdout.splitlines()\n"
                       "print('\\n'.join(out[:7] + out[8:]))\n")
    with pytest.raises(InputError, match=r"stdout, line 8, column time_s: expected "
                                         r"the pose for sample 5 at t = 0\.05 s, got t = 0\.06 s"):
        ExternalWashout([sys.executable, str(program)], PLATFORM, DT).run(short)


@pytest.mark.parametrize("mode", ["batch", "stream"])
def test_bad_header_is_named(mode, short):
    command = (STREAM if mode == "stream" else BATCH) + ["--bad-header"]
    with pytest.raises(InputError, match=r"column 5: expected a column name out of "
                                         r"time_s, x_m, y_m, z_m, roll_rad, pitch_rad, yaw_rad, got 'roll_deg'"):
        ExternalWashout(command, PLATFORM, DT, mode=mode).run(short)


@pytest.mark.parametrize("mode", ["batch", "stream"])
def test_timeout_kills_the_program(mode, short):
    command = (STREAM if mode == "stream" else BATCH) + ["--sleep", "30"]
    washout = ExternalWashout(command, PLATFORM, DT, mode=mode, timeout_s=0.5)
    start = time.monotonic()
    with pytest.raises(SolverError, match=r"within timeout_s = 0\.5 s, got none \(killed it\)"):
        washout.run(short)
    assert time.monotonic() - start < 20  # not the program's 30 s (a loose bound, not a benchmark)
    assert washout.last_pid not in _children()


def test_timeout_also_ends_what_the_program_started(tmp_path, short):
    program = tmp_path / "spawner.py"
    program.write_text("import subprocess, sys, time\n"
                       "p = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])\n"
                       "print('grandchild', p.pid, file=sys.stderr, flush=True)\n"
                       "time.sleep(60)\n")
    with pytest.raises(SolverError, match=r"grandchild (\d+)") as info:
        ExternalWashout([sys.executable, str(program)], PLATFORM, DT, timeout_s=1.5).run(short)
    grandchild = int(re.search(r"grandchild (\d+)", str(info.value)).group(1))
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:  # killed, then reaped by init: gone (or a zombie until then)
        try:
            with open(f"/proc/{grandchild}/stat") as f:
                state = f.read().rsplit(")", 1)[1].split()[0]
        except OSError:
            break
        if state in "ZX":
            break
        time.sleep(0.02)
    else:
        pytest.fail(f"grandchild {grandchild} still running after the timeout")


# ---------------------------------------------------------------------- process life cycle

def test_close_gc_and_errors_leave_no_process(short, monkeypatch):
    monkeypatch.setattr(blackbox, "CLOSE_GRACE_S", 0.3)  # the stubborn program's wait, shortened
    washout = ExternalWashout(STREAM, PLATFORM, DT, mode="stream")
    washout.step(0.0, [0, 0, -9.8], [0, 0, 0])
    process = washout.process
    assert process.poll() is None and process.pid in _children()
    washout.close()
    washout.close()  # idempotent
    assert process.returncode == 0 and process.pid not in _children()  # exited by itself on EOF, reaped

    stubborn = ExternalWashout(STREAM + ["--linger", "60"], PLATFORM, DT, mode="stream")
    stubborn.step(0.0, [0, 0, -9.8], [0, 0, 0])
    process = stubborn.process
    stubborn.close()  # ignores the end of its input: killed after the grace period
    assert process.returncode == -9 and process.pid not in _children()

    forgotten = ExternalWashout(STREAM, PLATFORM, DT, mode="stream")
    forgotten.step(0.0, [0, 0, -9.8], [0, 0, 0])
    process = forgotten.process
    del forgotten
    gc.collect()
    assert process.returncode is not None and process.pid not in _children()

    broken = ExternalWashout(STREAM + ["--nan-at", "1"], PLATFORM, DT, mode="stream")
    broken.step(0.0, [0, 0, -9.8], [0, 0, 0])
    process = broken.process
    with pytest.raises(InputError):
        broken.step(0.01, [0, 0, -9.8], [0, 0, 0])
    assert process.returncode is not None and broken.process is None
    assert np.all(broken.step(0.0, [0, 0, -STANDARD_GRAVITY], [0, 0, 0]).pose == 0)  # a new program, from rest
    assert broken.process is not process
    broken.close()


def test_argument_errors():
    with pytest.raises(InputError, match="mode: expected 'batch' or 'stream'"):
        ExternalWashout(BATCH, PLATFORM, DT, mode="live")
    with pytest.raises(InputError, match="no {input} / {output} placeholder in stream mode"):
        ExternalWashout(STREAM + ["{input}"], PLATFORM, DT, mode="stream")
    with pytest.raises(InputError, match="step: expected mode='stream'"):
        ExternalWashout(BATCH, PLATFORM, DT).step(0.0, [0, 0, -9.8], [0, 0, 0])
    with pytest.raises(InputError, match="command: expected a program that can be started"):
        ExternalWashout(["/nonexistent/filter"], PLATFORM, DT).run(_short_motion(0.1))
    with pytest.raises(InputError, match="motion: expected dt = 0.01 s"):
        ExternalWashout(BATCH, PLATFORM, DT).run(HeadMotion.at_rest(np.arange(0, 1, 0.02)))



@pytest.mark.parametrize("command, why", [(f'{sys.executable} "unclosed', "No closing quotation"),
                                          ("./my filter\\", "No escaped character")])
def test_unbalanced_quotes_in_the_command_are_an_input_error(command, why):
    # Not shlex's bare ValueError (a traceback from the CLI): the argument, what was expected, what came.
    with pytest.raises(InputError, match=rf"^command: expected a command line with balanced quotes.*, "
                                         rf"got {re.escape(repr(command))}: {why}$"):
        ExternalWashout(command, PLATFORM, DT)


class _Hung(Exception):
    """Raised by :func:`_watchdog`: the code under test blocked past its own timeout."""


@contextmanager
def _watchdog(seconds):
    """Interrupt a blocking system call (SIGALRM) after ``seconds``, so that a hang fails the test."""
    def fire(signum, frame):
        raise _Hung(f"still blocked after {seconds} s")

    previous = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def test_stream_program_that_never_reads_its_stdin_times_out(tmp_path):
    # It answers every sample without reading one: the wrapper's writes fill the stdin pipe (64 KiB,
    # some 600 samples) and then must time out as a read does, not block for ever.
    program = tmp_path / "deaf.py"
    program.write_text("import sys\n"
                       "print('time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad', flush=True)\n"
                       "k = 0\n"
                       "while True:\n"
                       "    print(f'{k * 0.01!r},0,0,0,0,0,0', flush=True)\n"
                       "    k += 1\n")
    washout = ExternalWashout([sys.executable, str(program)], PLATFORM, DT, mode="stream", timeout_s=1.0)
    try:
        with _watchdog(10.0), pytest.raises(SolverError, match=r"expected it to read sample \d+ \(t = .* s\) on its "
                                                                r"stdin within timeout_s = 1 s, got none \(killed it"):
            for k in range(100_000):
                start = time.monotonic()
                washout.step(round(k * DT, 10), [0, 0, -STANDARD_GRAVITY], [0, 0, 0])
        assert k > 100  # it did answer for a while: the pipe filled, nothing else went wrong
        assert 0.9 <= time.monotonic() - start <= 1.0 + 1.0  # the step's own timeout, not the watchdog's
        assert washout.process is None and washout.last_pid not in _children()
    finally:  # the code as it was blocks: end the program so that this test fails rather than hangs
        if washout.process is not None:
            os.killpg(washout.process.pid, signal.SIGKILL)
            washout.close()


# ---------------------------------------------------------------------- limit

def _wild(t, sample):
    """A broken team filter: a 10 m surge step at t = 0.5 s."""
    return [10.0 if t >= 0.5 else 0.0, 0, 0, 0, 0, 0]


def test_limit_false_reports_violations_limit_true_stays_inside():
    motion = HeadMotion.at_rest(np.round(np.arange(0, 3.0 + DT / 2, DT), 10))
    raw = CallableWashout(_wild, PLATFORM, DT)  # limit=False is the default
    raw_trajectory = raw.run(motion)
    assert raw_trajectory.pose[-1, 0] == 10.0  # the team's command, untouched
    report = PLATFORM.check(raw_trajectory)
    assert not report.ok and any(v.kind.startswith("stroke") for v in report.violations)
    assert not evaluate(raw, motion).envelope.ok

    safe = CallableWashout(_wild, PLATFORM, DT, limit=True)
    trajectory = safe.run(motion)
    limited = PLATFORM.check(trajectory)
    assert limited.ok and not safe.limiter.last_run.invalid.any()
    # It follows the request as far as the envelope allows: the legs end at their stroke ends (the
    # per-leg clipping turns an impossible 10 m surge into mostly heave: see SafetyLimiter, Notes).
    assert limited.stroke_use.min() > 0.99 and np.abs(trajectory.pose).max() > 0.1
    safe.reset()
    commands = [safe.step(t, f, w, a) for t, f, w, a in
                zip(motion.t, motion.specific_force, motion.angular_velocity, motion.angular_acceleration)]
    np.testing.assert_array_equal(np.array([c.pose for c in commands]), trajectory.pose)
    assert not commands[0].limited and commands[60].limited
    assert evaluate(safe, motion).envelope.ok


_ECHO = """A team's program, batch or stream: answers each sample's time with a zero pose, but pose[COLUMN] = VALUE
from sample AT on (argv: stream|batch COLUMN VALUE AT)."""


def _absurd_program(tmp_path):
    program = tmp_path / "absurd.py"
    program.write_text(f"{_ECHO!r}\n"
                       "import sys\n"
                       "stream, column, value, at = sys.argv[1] == 'stream', int(sys.argv[2]), float(sys.argv[3]), "
                       "int(sys.argv[4])\n"
                       "print('time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad', flush=True)\n"
                       "k = -1  # the motion header first\n"
                       "for line in sys.stdin:\n"
                       "    if not line.strip() or line.startswith('#'):\n"
                       "        continue\n"
                       "    if k >= 0:\n"
                       "        pose = [0.0] * 6\n"
                       "        if k >= at:\n"
                       "            pose[column] = value\n"
                       "        print(','.join(map(repr, [float(line.split(',')[0])] + pose)), flush=stream)\n"
                       "    k += 1\n")
    return program


# An overflowing or absurd pose (beyond what cueing.io lets a pose log hold: 10 m, pi rad) is the
# filter's error, named as such, not a platform error about legs later, nor a file `cueing score` refuses.
ABSURD = [(0, 1e300, "x", "m"), (2, -1e6, "z", "m"), (3, 100.0, "roll", "rad"), (5, -3.2, "yaw", "rad")]


@pytest.mark.parametrize("column, value, name, unit", ABSURD)
def test_absurd_callable_pose_is_the_filters_error_unless_limited(column, value, name, unit, short):
    def team_filter(t, sample):
        pose = np.zeros(6)
        pose[column] = value if t >= 0.03 - 1e-9 else 0.0
        return pose

    came = (rf"function 'team_filter', sample 3 \(t = 0\.03 s\): expected {name} at most "
            rf"{'10 m' if unit == 'm' else 'pi rad'} in size .*, got {re.escape(repr(value))} {unit}")
    with pytest.raises(InputError, match=came):
        CallableWashout(team_filter, PLATFORM, DT).run(short)
    washout = CallableWashout(team_filter, PLATFORM, DT)
    for k in range(3):
        washout.step(short.t[k], [0, 0, -9.8], [0, 0, 0])
    with pytest.raises(InputError, match=came):
        washout.step(short.t[3], [0, 0, -9.8], [0, 0, 0])
    # At the bound itself it is still a pose (10 m, pi rad: what a pose log may hold).
    edge = np.zeros(6)
    edge[column] = math.copysign(10.0 if unit == "m" else math.pi, value)
    assert CallableWashout(lambda t, s: edge, PLATFORM, DT).step(0.0, [0, 0, -9.8], [0, 0, 0]).pose[column] == edge[column]
    # limit=True: the safety limiter makes the same request safe, as before.
    limited = CallableWashout(team_filter, PLATFORM, DT, limit=True).run(short)
    assert PLATFORM.check(limited).ok and np.isfinite(limited.pose).all()


@pytest.mark.parametrize("mode", ["batch", "stream"])
@pytest.mark.parametrize("column, value, name, unit", ABSURD)
def test_absurd_program_pose_is_the_filters_error_unless_limited(mode, column, value, name, unit, short, tmp_path):
    command = [sys.executable, str(_absurd_program(tmp_path)), mode, str(column), repr(value), "5"]
    washout = ExternalWashout(command, PLATFORM, DT, mode=mode)
    where = "stream stdout" if mode == "stream" else "stdout"
    with pytest.raises(InputError, match=rf"^external program '.*absurd\.py {mode} {column} .*', {where}, line 7 "
                                         rf"\(the pose for sample 5, t = 0\.05 s\), column {column + 2} "
                                         rf"\({name}_{unit}\): expected at most {'10 m' if unit == 'm' else 'pi rad'} "
                                         rf"in size .*, got {re.escape(repr(value))} {unit}"):
        washout.run(short)
    assert washout.process is None
    with ExternalWashout(command, PLATFORM, DT, mode=mode, limit=True) as limited:
        trajectory = limited.run(short)
    assert PLATFORM.check(trajectory).ok and np.abs(trajectory.pose).max() > 1e-3  # limited, not ignored


def test_a_reset_mid_motion_brakes_back_to_neutral():
    # The wrapper's limiter kept no state across a reset: out at 0.16 m of sway and moving, the
    # next command was at neutral (11.2 m/s of leg speed against 0.5).
    resets = []  # the function holds 0.16 m of sway until its second reset (the first: at its start)
    wrapped = CallableWashout(lambda t, s: [0.0, 0.16 if len(resets) < 2 else 0.0, 0, 0, 0, 0], PLATFORM, DT,
                              name="sway", reset=lambda: resets.append(None), limit=True)
    poses = [wrapped.step(k * DT, [0.0, 0.0, -9.80665], [0.0, 0.0, 0.0]).pose for k in range(200)]
    wrapped.reset()
    poses += [wrapped.step((200 + k) * DT, [0.0, 0.0, -9.80665], [0.0, 0.0, 0.0]).pose for k in range(400)]
    poses = np.array(poses)
    assert abs(poses[199, 1]) > 0.1
    report = PLATFORM.check(PoseTrajectory(DT * np.arange(602), np.vstack([np.zeros((2, 6)), poses])))
    assert report.ok, report.violations[:2]
    np.testing.assert_allclose(poses[-1], 0.0, atol=1e-9)
