"""The motion server over loopback: JSBSim as a real client, fuzzed packets, loss, start-up, shutdown.

Every test runs a MotionServer in a thread on 127.0.0.1 with ephemeral ports, stops it itself and
checks the commands a UDP receiver got: inside the stroke and, as a sequence at the output rate,
within the leg speed and acceleration limits (StewartPlatform.check).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cueing.errors import CueingError, InputError
from cueing.server import MotionServer, ServerConfig, decode_output, encode_fg_native, encode_native
from cueing.server import protocols as P
from platforms import PoseTrajectory, load_platform

sys.path.insert(0, str(Path(__file__).parent / "data"))
from jsbsim_fg_client import FlightGearClient  # noqa: E402

PLATFORM = load_platform("hexapod-1.2m")
G = 9.80665


class Receiver:
    """Collects every datagram sent to it (in a thread) with its arrival time."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.url = f"udp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.packets = []
        self._stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self._stop:
            try:
                data = self.sock.recv(65536)
            except socket.timeout:
                continue
            except OSError:
                return
            self.packets.append((time.perf_counter(), data))

    def close(self):
        time.sleep(0.05)
        self._stop = True
        self.thread.join(2.0)
        self.sock.close()


class Running:
    """A MotionServer (or ``server_class``) run in a thread (stopped and joined on exit)."""

    def __init__(self, config, duration=30.0, washout=None, server_class=MotionServer):
        self.server = server_class(config, washout)
        self.address = self.server.input_address
        self.error = None
        self.thread = threading.Thread(target=self._run, args=(duration,), daemon=True)
        self.thread.start()

    def _run(self, duration):
        try:
            self.server.run(duration)
        except BaseException as exc:  # surfaced by the test
            self.error = exc

    def stop(self, timeout=15.0):
        self.server.stop()
        self.thread.join(timeout)
        assert not self.thread.is_alive(), "server did not stop"
        assert self.error is None, repr(self.error)


def _config(rx, **kw):
    base = dict(input="native://127.0.0.1:0", output=rx.url, format="legs-bin", ramp_s=0.5, fade_s=0.5)
    base.update(kw)
    return ServerConfig(**base)


@contextlib.contextmanager
def _serving(rx, config, **running):
    """A server run in a thread (:class:`Running`) and a socket to send it telemetry; on exit the
    server is stopped (and checked to have stopped cleanly), the socket and ``rx`` closed."""
    run = Running(config, **running)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        yield run, tx
    finally:
        run.stop()
        tx.close()
        rx.close()


def _legs_sequence(rx):
    out = [decode_output(d) for _, d in rx.packets]
    assert [o["seq"] for o in out] == list(range(len(out))), "commands lost or reordered on loopback"
    return out, np.array([o["values"] for o in out])


def _assert_envelope(legs, dt):
    """Every command inside the stroke; the sequence at the output rate inside speed and acceleration."""
    p = PLATFORM
    assert legs.min() >= p.leg_min and legs.max() <= p.leg_max
    v = np.diff(legs, axis=0) / dt
    a = np.diff(legs, n=2, axis=0) / dt ** 2
    assert np.abs(v).max() <= p.leg_speed_max * (1 + 1e-9)
    assert np.abs(a).max() <= p.leg_accel_max * (1 + 1e-9)


def _assert_poses_in_envelope(poses, dt):
    report = PLATFORM.check(PoseTrajectory(dt * np.arange(len(poses)), np.asarray(poses)))
    assert not report.violations, report.summary()


# ------------------------------------------------------------------ JSBSim as a real client

def test_jsbsim_flightgear_client_end_to_end(tmp_path):
    rx = Receiver()
    run = Running(ServerConfig(input="fg-native://127.0.0.1:0", output=rx.url, format="pose", ramp_s=0.5,
                               fade_s=0.5, log_dir=str(tmp_path / "session")))
    client = FlightGearClient(run.address[1])
    truth = []
    try:
        time.sleep(0.1)
        client.fly_doublet(5.0, start_s=1.0, half_s=1.0, amplitude=0.4,
                           record=lambda t, p: truth.append((t, p["velocities/r-rad_sec"], p["velocities/p-rad_sec"])))
    finally:
        client.close()
        run.stop()
        rx.close()
    stats = run.server.stats
    assert stats.valid >= 450 and stats.dropped_total == 0
    commands = [json.loads(d) for _, d in rx.packets]
    assert len(commands) == stats.sent
    poses = np.array([c["pose"] for c in commands])
    _assert_poses_in_envelope(poses, run.server.dt_out)
    # start-up from neutral, shutdown at neutral
    assert np.all(poses[0] == 0.0) and np.abs(poses[-1]).max() < 1e-9
    # the motion follows the aircraft: commanded yaw rate against JSBSim's yaw rate r, on a common
    # clock (arrival times), best over a lag of 0-0.3 s
    t_cmd = np.array([t for t, _ in rx.packets])
    yaw_rate = np.gradient(poses[:, 5], run.server.dt_out)  # commands are one output period apart
    tt = np.array([t for t, _, _ in truth])
    r = np.array([x for _, x, _ in truth])
    grid = np.arange(tt[0] + 0.5, tt[-1], 0.01)
    r_g = np.interp(grid, tt, r)
    best = max(np.corrcoef(r_g, np.interp(grid + lag, t_cmd, yaw_rate))[0, 1] for lag in np.arange(0, 0.31, 0.01))
    print("yaw-rate correlation", best)
    assert best > 0.6, best  # the yaw channel high-passes r (gain 0.5, 1 rad/s): a close, not exact, follow
    assert np.abs(poses[:, 5]).max() > 0.01  # clearly non-neutral yaw during the doublet

    # the session log: the decoded vehicle body rates match JSBSim's, and cueing score reads it
    from cueing import io
    from cueing.scoring.logs import score_logs
    vehicle = io.read_motion(tmp_path / "session" / "vehicle.csv")
    assert np.abs(vehicle.angular_velocity[:, 2]).max() == pytest.approx(np.abs(r).max(), rel=0.05)
    pose_log = io.read_platform_log(tmp_path / "session" / "pose.csv")
    np.testing.assert_array_equal(pose_log.pose, poses)
    legs_log = io.read_platform_log(tmp_path / "session" / "legs.csv")
    np.testing.assert_allclose(legs_log.legs, PLATFORM.leg_lengths(poses), atol=1e-9)
    # Gaps of missed ticks bridged whatever their length (a loaded machine): what is checked below.
    score = score_logs(tmp_path / "session" / "vehicle.csv", tmp_path / "session" / "pose.csv", "hexapod-1.2m",
                       (0.0, 0.0, -1.0), max_gap_s=10.0)
    # The log's time base has a gap wherever the loop missed an output tick (a loaded machine):
    # resampled across the gap, the commands (each one step of the limiter) look like a stop and
    # a jump. Inside the envelope everywhere else, and everywhere when every tick was on time.
    assert math.isfinite(score.total_cost)
    dt_out = run.server.dt_out
    missed = np.diff(pose_log.t) > 1.5 * dt_out
    gap_start, gap_end = pose_log.t[:-1][missed], pose_log.t[1:][missed]   # the samples either side
    assert (len(gap_start) > 0) == (stats.late_ticks > 0)
    for violation in score.evaluation.envelope.violations:
        # Distance to the nearest gap, taken as the interval between its two samples (the spline
        # bends on both sides of it), to within round-off of the times.
        distance = np.maximum.reduce([gap_start - violation.time, violation.time - gap_end, np.zeros(len(gap_start))])
        assert distance.min() <= 3 * dt_out + 1e-9, violation


# ------------------------------------------------------------------ loss, return, start-up, shutdown

def _send_motion(tx, address, t_start, seconds, seq0, rate=100.0, scale=1.0, sent_at=None):
    """A sustained yaw rate and surge sine at ``rate`` Hz, paced in real time; returns the next seq.

    ``sent_at``, a list, collects each packet's send time (``time.perf_counter``)."""
    n = int(seconds * rate)
    t0 = time.perf_counter()
    for k in range(n):
        t = t_start + k / rate
        f = (scale * 2.0 * math.sin(2.0 * t), scale * 1.0, -G - scale * 1.0)
        tx.sendto(encode_native(t, f, (scale * 0.1, scale * 0.05, scale * 0.3), seq0 + k), address)
        if sent_at is not None:
            sent_at.append(time.perf_counter())
        delay = t0 + (k + 1) / rate - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    return seq0 + n


class _SlowWashout:
    """The classical washout, but every 25th step takes 35 ms: the loop falls behind and must skip."""

    def __init__(self):
        from cueing.washout import ClassicalWashout

        self.inner = ClassicalWashout(platform=PLATFORM, dt=0.01)
        self.dt, self.platform, self.calls = self.inner.dt, PLATFORM, 0

    def reset(self):
        self.inner.reset()

    def step(self, t, f, w):
        self.calls += 1
        if self.calls % 25 == 0:
            time.sleep(0.035)
        return self.inner.step(t, f, w)


class _FailingWashout(_SlowWashout):
    """The classical washout, until its 120th step: then each step raises, or returns no pose."""

    def __init__(self, failure):
        super().__init__()
        self.failure = failure

    def reset(self):
        if self.failure == "reset raises too" and self.calls >= 120:
            raise RuntimeError("and so does its reset")
        self.inner.reset()

    def step(self, t, f, w):
        self.calls += 1
        if self.calls < 120:
            return self.inner.step(t, f, w)
        if self.failure in ("raises", "reset raises too"):
            raise RuntimeError("the team's filter broke")
        if self.failure == "no pose":
            return object()
        bad = {"not numeric": "x", "NaN": np.full(6, np.nan), "shape": np.zeros(5)}[self.failure]
        return self.inner.step(t, f, w)._replace(pose=bad)


def _fed_until_it_stops(rx, run, seconds):
    """``run`` fed ``seconds`` of 2-g motion, then given 15 s to stop by itself; the sockets closed."""
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        _send_motion(tx, run.address, 0.0, seconds, 0, scale=2.0)
        run.thread.join(15.0)
    finally:
        tx.close()
        rx.close()
    return run


@pytest.mark.parametrize("failure", ["raises", "no pose", "not numeric", "NaN", "shape", "reset raises too"])
def test_a_filter_that_fails_mid_motion_is_brought_back_to_neutral(failure):
    # A team's own filter that fails while the platform is out at speed must not take the
    # commands with it: they brake back to neutral within the limits, and the session stops
    # with the cause.
    rx = Receiver()
    run = _fed_until_it_stops(rx, Running(_config(rx, format="legs-bin"), washout=_FailingWashout(failure)), 2.0)
    assert not run.thread.is_alive()
    assert isinstance(run.error, CueingError) and "washout: its step raised" in str(run.error)
    assert run.server.stats.filter_errors > 0
    out, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    assert np.abs(legs - PLATFORM.neutral_legs).max() > 0.01  # it was well away from neutral
    np.testing.assert_allclose(legs[-3:], np.tile(PLATFORM.neutral_legs, (3, 1)), atol=1e-9)


class _FaultyServer(MotionServer):
    """A server whose loop raises ``fault`` once the session is 1.5 s old (a bug in it, say)."""

    fault = RuntimeError("a bug in the loop")

    def _advance(self, now):
        if now > 1.5:
            raise self.fault
        super()._advance(now)


@pytest.mark.parametrize("fault", [RuntimeError("a bug in the loop"), KeyboardInterrupt()])
def test_a_fault_in_the_servers_loop_brakes_to_neutral_then_raises(fault, monkeypatch):
    # Any exception escaping the loop (not the filter's, which is caught) closed the sockets with
    # the platform mid-stroke: the commands now brake to neutral first, and the fault is re-raised.
    monkeypatch.setattr(_FaultyServer, "fault", fault)
    rx = Receiver()
    run = _fed_until_it_stops(rx, Running(_config(rx, format="legs-bin"), server_class=_FaultyServer), 1.6)
    assert not run.thread.is_alive() and run.error is fault
    _, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    assert np.abs(legs - PLATFORM.neutral_legs).max() > 0.02  # it was well away from neutral
    np.testing.assert_allclose(legs[-2:], np.tile(PLATFORM.neutral_legs, (2, 1)), atol=1e-9)  # at neutral, at rest


def test_skipped_filter_steps_keep_the_vehicle_log_uniform_and_scoreable(tmp_path):
    # A filter step that overruns makes the loop skip steps (never burst through them); the
    # session's vehicle log must still be on the filter's uniform time base, or it cannot be scored.
    from cueing import io

    rx = Receiver()
    with _serving(rx, _config(rx, log_dir=str(tmp_path), format="pose"), washout=_SlowWashout()) as (run, tx):
        time.sleep(0.1)
        _send_motion(tx, run.address, 0.0, 1.5, 0)
    stats = run.server.stats
    assert stats.skipped_steps > 0
    vehicle = io.read_motion(tmp_path / "vehicle.csv")   # raises on a non-uniform time base
    dt = run.server.dt_filter
    np.testing.assert_allclose(vehicle.t, dt * np.arange(1, len(vehicle) + 1), rtol=0, atol=1e-9)
    assert len(vehicle) == stats.filter_steps + stats.skipped_steps
    assert f", skipped {stats.skipped_steps})" in run.server.stats_text()


def test_pose_log_holds_only_the_commands_sent(tmp_path):
    # A send that fails (here EACCES: a broadcast address without SO_BROADCAST) reaches no
    # platform, so the session's pose and leg logs, what scoring reads, leave it out.
    rx = Receiver()
    with _serving(rx, _config(rx, log_dir=str(tmp_path))) as (run, tx):
        seq = _send_motion(tx, run.address, 0.0, 0.6, 0)
        destination = run.server.out_address
        run.server.out_address = ("255.255.255.255", destination[1])
        seq = _send_motion(tx, run.address, 0.6, 0.3, seq)
        run.server.out_address = destination
        _send_motion(tx, run.address, 0.9, 0.6, seq)
    stats = run.server.stats
    assert stats.send_errors > 10
    received = np.array([decode_output(d)["t"] for _, d in rx.packets])
    poses = np.loadtxt(tmp_path / "pose.csv", delimiter=",", comments="#", skiprows=2)
    legs = np.loadtxt(tmp_path / "legs.csv", delimiter=",", comments="#", skiprows=2)
    assert len(poses) == len(legs) == stats.sent == len(received)
    np.testing.assert_array_equal(poses[:, 0], received)


def test_loss_fade_and_return_startup_and_shutdown(tmp_path):
    rx = Receiver()
    with _serving(rx, _config(rx, log_dir=str(tmp_path))) as (run, tx):
        time.sleep(0.3)  # no telemetry yet: neutral
        seq = _send_motion(tx, run.address, 0.0, 1.5, 0)
        time.sleep(1.2)  # loss: 0.2 s timeout + 0.5 s fade, then neutral
        _send_motion(tx, run.address, 2.7, 1.5, seq)
    out, legs = _legs_sequence(rx)
    dt = run.server.dt_out
    _assert_envelope(legs, dt)
    neutral = PLATFORM.neutral_legs
    off = np.abs(legs - neutral).max(axis=1)
    lost = np.array([bool(o["flags"] & P.FLAG_LOST) for o in out])
    stopping = np.array([bool(o["flags"] & P.FLAG_STOPPING) for o in out])
    # start-up: neutral before the first packet, then a ramp (no jump: first moves are small)
    first_move = int(np.argmax(off > 0.0))
    assert first_move > 5  # neutral, exactly, until telemetry came
    assert off[first_move:first_move + 5].max() < 1e-3
    # the platform moved while engaged
    assert off.max() > 0.01
    # loss: flagged, and the platform reaches neutral (at rest) before telemetry returns
    runs = np.flatnonzero(np.diff(lost.astype(int)))
    assert lost[0] and len(runs) >= 3, "expected telemetry, a loss and a return"  # lost until the first packet
    loss_start, loss_end = runs[1] + 1, runs[2] + 1
    assert off[loss_start - 1] > 1e-3  # moving when the loss began
    assert off[loss_end - 10:loss_end].max() < 1e-9  # at neutral before the return
    # the return ramps in from neutral without a jump
    assert off[loss_end:loss_end + 5].max() < 1e-3
    assert off[loss_end:].max() > 0.01
    # shutdown: the last commands are neutral, after a stop-flagged fade
    assert stopping[-1] and off[-1] < 1e-9
    assert run.server.stats.losses == 2  # the gap, and the end of the sender before the stop
    assert run.server.stats.dropped_total == 0


class _SendTimes:
    """The server's output socket, with the time of each send (the datagrams still go out); every
    ``stall_every``-th send first stalls ``stall_s`` [s], as a thread preempted before it does."""

    def __init__(self, sock, stall_every=0, stall_s=0.0):
        self.sock, self.times = sock, []
        self.stall_every, self.stall_s = stall_every, stall_s

    def sendto(self, payload, address):
        if self.stall_every and len(self.times) % self.stall_every == self.stall_every - 1:
            time.sleep(self.stall_s)
        self.times.append(time.perf_counter())
        return self.sock.sendto(payload, address)

    def close(self):
        self.sock.close()


def _send_intervals(washout=None, rate=100.0, seconds=2.5, stall_every=0, stall_s=0.0, **kw):
    """Commands' real intervals [s] for packets at ``rate`` Hz (and the legs, checked in the envelope)."""
    rx = Receiver()
    run = Running(_config(rx, **kw), washout=washout)
    stamps = run.server.out_sock = _SendTimes(run.server.out_sock, stall_every, stall_s)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        _send_motion(tx, run.address, 0.0, seconds, 0, rate=rate)
    finally:
        run.stop()
        tx.close()
        rx.close()
    _, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    return np.diff(stamps.times), run.server


def test_a_slow_filter_step_is_never_made_up_with_a_burst():
    # The tick after a slow step took its time from before the step: the next command left 0.4 ms
    # after it, 25 times the legs' speed for a platform that executes each command as it comes.
    from cueing.server.server import MIN_INTERVAL

    intervals, server = _send_intervals(_SlowWashout())
    assert server.stats.late_ticks > 0  # the premise: every 25th step overran
    assert intervals.min() >= MIN_INTERVAL * server.dt_out


def test_a_send_that_stalls_is_not_followed_by_a_burst():
    # The rule was kept from the time read before the send: a send that stalled after it (a
    # preempted thread; two busy loops beside the suite made two commands leave 2.2 ms apart) was
    # followed by the next tick on the grid, here 2.6 ms later. Kept from the end of the send.
    from cueing.server.server import MIN_INTERVAL

    intervals, server = _send_intervals(stall_every=20, stall_s=0.007)
    assert intervals.max() > 0.015  # the premise: the stalls happened
    assert intervals.min() >= MIN_INTERVAL * server.dt_out


def test_the_phase_lock_moves_the_phase_not_the_rate():
    # Locked to packets a little faster than the filter (104 Hz), the schedule used to follow
    # them: commands 4 % (at 120 Hz, 10 %) too often, faster legs than the limiter allowed for.
    # The lock's net drift is bounded now (LOCK_DRIFT periods per LOCK_WINDOW steps: 1 %).
    from cueing.server.server import LOCK_DRIFT, LOCK_WINDOW

    # The lock drifts at its bound here, so a span of LOCK_WINDOW intervals is at it too, less the
    # jitter of the sends at its ends (one came 5 ms late on an idle machine). So the median of
    # those spans, over the 2 s sent while locked (the telemetry lasts 2.5 s; the last 100 sends
    # were half after it), within a tenth of a period: measured 0.03-1.1 ms above the bound, with
    # and without four busy loops beside it, and 9.9 ms below it with twice the drift.
    intervals, server = _send_intervals(rate=104.0)
    times = np.concatenate([[0.0], np.cumsum(intervals)])[40:241]
    spans = times[LOCK_WINDOW:] - times[:-LOCK_WINDOW]
    assert np.median(spans) >= (LOCK_WINDOW - LOCK_DRIFT - 0.1) * server.dt_out
    assert np.median(intervals) >= (1 - LOCK_DRIFT / LOCK_WINDOW) * server.dt_out - 2e-5


def test_a_sender_that_restarts_its_clock_is_followed_again_after_the_fade():
    # A sender restarted at t = 0 made every later packet "stale": the platform faded to neutral
    # and never engaged again for the rest of the session.
    rx = Receiver()
    with _serving(rx, _config(rx, ramp_s=0.3, fade_s=0.3)) as (run, tx):
        seq = _send_motion(tx, run.address, 100.0, 1.5, 0)
        _send_motion(tx, run.address, 0.0, 1.5, seq)  # the sender restarted
    out, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    engaged = np.array([bool(o["flags"] & P.FLAG_ENGAGED) for o in out])
    switches = np.flatnonzero(np.diff(engaged.astype(int)))
    assert len(switches) == 4, switches  # engaged, lost at the restart, engaged again, faded out at the stop
    # Stale only for the loss timeout and the fade (about 50 packets), not the 150 after the restart.
    assert 0 < run.server.stats.dropped["stale"] < 100


def test_a_stop_waits_for_a_fade_longer_than_the_stop_timeout():
    # The stop ended after stop_timeout_s whatever the fade: with a 2-s fade and a 0.5-s timeout the
    # server closed with the platform mid-fade, away from neutral and moving.
    rx = Receiver()
    with _serving(rx, _config(rx, fade_s=2.0, ramp_s=0.3, stop_timeout_s=0.5)) as (run, tx):
        _send_motion(tx, run.address, 0.0, 1.0, 0, scale=2.0)
        run.server.stop()
        _send_motion(tx, run.address, 1.0, 0.5, 100, scale=2.0)  # telemetry goes on during the stop
    out, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    assert np.abs(legs[-1] - PLATFORM.neutral_legs).max() < 1e-9  # at neutral, at rest
    stopping = np.array([bool(o["flags"] & P.FLAG_STOPPING) for o in out])
    # The whole fade was sent: 2 s from the stop's first command to the last (timed at arrival: a
    # tick a loaded machine misses is skipped, so a count of the commands would read it short).
    arrived = np.array([t for t, _ in rx.packets])
    assert stopping.any() and arrived[-1] - arrived[np.argmax(stopping)] > 1.9


_LEG_TEMPLATE_16 = "template:<67>" + "".join(f"{{leg{k}:16}}" for k in range(1, 7))


def test_what_a_platform_decodes_from_a_template_stays_in_the_envelope():
    # Rounded to 16 bits after the limiter, commands at its acceleration limit decoded up to 2 %
    # beyond the platform's (8 bits at 100 Hz: 1.9x). The limiter now leaves room for the rounding.
    rx = Receiver()
    with _serving(rx, _config(rx, format=_LEG_TEMPLATE_16, ramp_s=0.2)) as (run, tx):
        _send_motion(tx, run.address, 0.0, 2.0, 0, scale=4.0)
    top, lo, hi = 2**16 - 1, PLATFORM.leg_min, PLATFORM.leg_max
    legs = np.array([[lo + int.from_bytes(d[1 + 2 * k:3 + 2 * k], "big") / top * (hi - lo) for k in range(6)]
                     for _, d in rx.packets])
    assert run.server.stats.limited > 0  # the premise: the limiter held the legs at their limits
    _assert_envelope(legs, run.server.dt_out)


# ------------------------------------------------------------------ fuzzed packets at the socket

_valid_fg = st.builds(
    lambda phi, theta, rates, acc: encode_fg_native(phi, theta, 0.0, *rates, a_pilot_ft_s2=acc),
    st.floats(-1.0, 1.0), st.floats(-0.5, 0.5), st.tuples(*[st.floats(-2.0, 2.0)] * 3),
    st.tuples(st.floats(-30.0, 30.0), st.floats(-30.0, 30.0), st.floats(-100.0, 20.0)))


def _nan_field(packet, offset):
    return packet[:offset] + struct_pack_f(math.nan) + packet[offset + 4:]


def struct_pack_f(x):
    import struct
    return struct.pack(">f", x)


_bad_fg = st.one_of(
    st.binary(max_size=600),
    _valid_fg.flatmap(lambda p: st.integers(0, 407).map(lambda n: p[:n])),
    _valid_fg.flatmap(lambda p: st.binary(min_size=1, max_size=2000).map(lambda extra: p + extra)),
    _valid_fg.flatmap(lambda p: st.sampled_from([36, 40, 56, 60, 64, 100, 104, 108]).map(lambda o: _nan_field(p, o))),
    _valid_fg.flatmap(lambda p: st.integers(0, 2**32 - 1).filter(lambda v: v != 24).map(
        lambda v: v.to_bytes(4, "big") + p[4:])),
)


def test_fuzzed_packets_keep_the_server_running_inside_the_envelope():
    rx = Receiver()
    run = Running(_config(rx, input="fg-native://127.0.0.1:0", loss_timeout_s=0.2), duration=60.0)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent = {"bad": 0, "valid": 0}

    @settings(max_examples=150, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(st.lists(st.tuples(st.booleans(), _valid_fg, _bad_fg), min_size=1, max_size=20))
    def burst(items):
        for good, valid, bad in items:
            tx.sendto(valid if good else bad, run.address)
            sent["valid" if good else "bad"] += 1
            time.sleep(0.0005)
        assert run.thread.is_alive() and run.error is None

    try:
        time.sleep(0.1)
        burst()
    finally:
        time.sleep(0.1)
        run.stop()
        tx.close()
        rx.close()
    stats = run.server.stats
    assert stats.received == sent["bad"] + sent["valid"]
    assert stats.dropped_total >= sent["bad"] - 1  # every bad packet is a drop (a random one may be valid)
    assert stats.valid + stats.dropped_total == stats.received
    assert stats.valid <= sent["valid"] + 1  # a random byte string is almost never a valid packet
    out, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    assert np.abs(legs[-1] - PLATFORM.neutral_legs).max() < 1e-9


def test_disallowed_sources_duplicates_and_stale_packets_are_counted():
    rx = Receiver()
    run = Running(_config(rx, allow=("127.0.0.2",)))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for k in range(5):
            tx.sendto(encode_native(0.01 * k, (0, 0, -G), (0, 0, 0.1), k), run.address)
    finally:
        time.sleep(0.1)
        run.stop()
    assert run.server.stats.dropped["source"] == 5 and run.server.stats.valid == 0

    run = Running(_config(rx))
    try:
        packets = [encode_native(0.01 * k, (0, 0, -G), (0, 0, 0.1), k) for k in range(5)]
        for p in (packets[0], packets[1], packets[1], packets[3], packets[2], packets[4]):
            tx.sendto(p, run.address)
        time.sleep(0.1)
    finally:
        run.stop()
        tx.close()
        rx.close()
    s = run.server.stats
    assert (s.valid, s.dropped["duplicate"], s.dropped["stale"]) == (4, 1, 1)


def test_output_rate_above_filter_rate_stays_smooth():
    previous = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)  # the server shares the GIL with the test's sender and receiver
    rx = Receiver()
    run = Running(_config(rx, output_rate_hz=400.0, filter_rate_hz=100.0, format="pose-bin"))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        _send_motion(tx, run.address, 0.0, 1.5, 0, rate=250.0, scale=0.3)
    finally:
        sys.setswitchinterval(previous)
        run.stop()
        tx.close()
        rx.close()
    out = [decode_output(d) for _, d in rx.packets]
    poses = np.array([o["values"] for o in out])
    _assert_poses_in_envelope(poses, 1 / 400)
    # interpolated, not a staircase the limiter must clip at every filter step (about 150 here); what
    # limiting there is comes from ticks the loop missed under the test's own threads (each skipped
    # tick is a velocity jump the limiter absorbs over a few ticks)
    s = run.server.stats
    assert np.abs(poses).max() > 0.005
    # Each late tick can cost a few limited ticks, so judge smoothness net of them: a staircase output
    # would be limited at every filter step whatever the machine's load.
    assert s.limited - 3 * s.late_ticks < 0.4 * s.filter_steps, (s.limited, s.late_ticks, s.filter_steps)


# ------------------------------------------------------------------ CLI

def _parser():
    from cueing.server.cli import add_serve_arguments
    parser = argparse.ArgumentParser()
    add_serve_arguments(parser)
    return parser


def test_serve_command_runs_and_prints_stats(capsys, tmp_path):
    from cueing.server.cli import serve_command
    rx = Receiver()
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    args = _parser().parse_args(["--input", f"native://127.0.0.1:{port}", "--output", rx.url, "--format",
                                 "template:<255><255>{leg1:16}{leg2:16}{leg3:16}{leg4:16}{leg5:16}{leg6:16}<10><13>",
                                 "--duration", "1.0", "--fade", "0.3", "--stats", "--quiet", "--log", str(tmp_path)])

    def sender():
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for k in range(60):
            tx.sendto(encode_native(0.01 * k, (0, 0, -G), (0, 0, 0.2), k), ("127.0.0.1", port))
            time.sleep(0.01)
        tx.close()

    th = threading.Thread(target=sender)
    th.start()
    try:
        assert serve_command(args) == 0
    finally:
        th.join()
        rx.close()
    captured = capsys.readouterr()
    text = captured.out
    assert "packets received" in text and "packet in to command out" in text
    assert rx.packets and all(len(d) == 16 and d[:2] == b"\xff\xff" for _, d in rx.packets)
    session = json.loads((tmp_path / "session.json").read_text())
    assert session["valid"] > 0
    # The template's ranges, what the platform scales its integers back with, printed and logged.
    stroke = [PLATFORM.leg_min, PLATFORM.leg_max]
    assert session["template_ranges"] == {f"leg{k}": stroke for k in range(1, 7)}
    assert f"template ranges: leg1 {stroke[0]:g} .. {stroke[1]:g}" in captured.err


_EXTERNAL = f"external:{sys.executable} {Path(__file__).parent / 'data' / 'external_filter.py'} --stream"


def _gone(pid: int) -> bool:
    """The process ``pid`` has exited and been reaped: no /proc entry (a zombie still has one)."""
    return not Path(f"/proc/{pid}").exists()


def test_a_teams_external_filter_is_served_inside_the_envelope():
    # DESIGN.md: a team's own filter can be served; `cueing serve --filter external:COMMAND` now
    # runs it on the stream protocol, its program started before the session and ended with it.
    rx = Receiver()
    with _serving(rx, _config(rx, filter=_EXTERNAL)) as (run, tx):
        washout = run.server.washout
        assert washout.process is not None and washout.step_timeout_s == 0.05  # started before any command
        pid = washout.last_pid
        _send_motion(tx, run.address, 0.0, 2.0, 0, scale=2.0)
    assert run.server.stats.filter_errors == 0 and run.server.filter_error is None
    out, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    assert np.abs(legs - PLATFORM.neutral_legs).max() > 0.005  # the team's filter moved the platform
    assert _gone(pid) and washout.process is None


def test_an_external_filter_that_stops_answering_fades_the_session_to_neutral():
    # The loop waits for each step: a program that takes 1 s to answer is a failed filter after
    # 50 ms, not a 30-s stall of the commands (the wrapper's own timeout, for scoring).
    rx = Receiver()
    run = Running(_config(rx, filter=_EXTERNAL + " --sleep 1"))
    pid = run.server.washout.last_pid
    run = _fed_until_it_stops(rx, run, 1.0)
    assert not run.thread.is_alive()
    assert isinstance(run.error, CueingError) and "step_timeout_s = 0.05 s" in str(run.error), run.error
    out, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    np.testing.assert_allclose(legs[-3:], np.tile(PLATFORM.neutral_legs, (3, 1)), atol=1e-9)
    assert _gone(pid)


class _CountingWashout(_SlowWashout):
    """The classical washout, its resets and steps counted (none slow)."""

    def __init__(self):
        super().__init__()
        self.resets = 0

    def reset(self):
        self.resets += 1
        self.inner.reset()

    def step(self, t, f, w):
        self.calls += 1
        return self.inner.step(t, f, w)


def test_a_faded_out_filter_is_reset_once_and_not_stepped_until_telemetry_returns():
    # At neutral every step of the filter made it one to reset again: it was reset at each step of
    # a wait for telemetry or of a loss (50 times in the first 0.5 s), and an external filter's
    # program restarted at each. Now it is reset once and held at neutral without being called.
    rx = Receiver()
    washout = _CountingWashout()
    with _serving(rx, _config(rx), washout=washout) as (run, tx):
        time.sleep(0.5)
        assert (washout.resets, washout.calls) == (1, 0)  # the constructor's reset only
        seq = _send_motion(tx, run.address, 0.0, 1.0, 0)
        time.sleep(1.2)  # lost, faded out (0.5 s) and reset
        assert washout.resets == 2
        calls = washout.calls
        time.sleep(0.3)
        assert washout.calls == calls  # not called while faded out
        _send_motion(tx, run.address, 2.5, 1.0, seq)
        assert washout.calls > calls + 50 and washout.resets == 2
    stats = run.server.stats
    assert stats.idle_steps > 100 and stats.filter_errors == 0
    _, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    assert f"idle at neutral {stats.idle_steps}" in run.server.stats_text()


def test_an_external_filters_slow_restart_after_a_loss_does_not_stall_the_commands(tmp_path):
    # After a loss the faded-out filter is reset, which restarts an external filter's program. A
    # start-up of 0.3 s held the loop, and with it the commands, for as long; it now finishes in a
    # thread while the commands go on at neutral, and the return ramps in only after it.
    starts = tmp_path / "starts"
    rx = Receiver()
    config = _config(rx, filter=f"{_EXTERNAL} --start-delay 0.3 --starts {starts}")
    with _serving(rx, config) as (run, tx):
        seq = _send_motion(tx, run.address, 0.0, 1.0, 0, scale=2.0)
        time.sleep(1.5)  # lost, faded out (0.5 s), restarted
        assert starts.read_text().count("started") == 2
        returned = time.perf_counter()
        _send_motion(tx, run.address, 2.5, 1.0, seq, scale=2.0)
    assert run.server.filter_error is None and run.server.stats.filter_errors == 0
    arrivals = np.array([t for t, _ in rx.packets])
    assert np.diff(arrivals).max() < 0.15  # no 0.3-s gap in the commands
    out, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    after = legs[arrivals > returned + 0.5]
    assert np.abs(after - PLATFORM.neutral_legs).max() > 0.005  # the restarted filter moves the platform again
    assert starts.read_text().count("started") == 2


def test_an_external_filter_that_cannot_start_leaves_nothing_behind(tmp_path):
    rx = Receiver()
    try:
        with pytest.raises(CueingError, match=r"line 1, column 5: .* got 'roll_deg'"):  # at start-up, before any command
            MotionServer(_config(rx, filter=_EXTERNAL + " --bad-header", log_dir=str(tmp_path / "log")))
    finally:
        rx.close()
    assert not (tmp_path / "log").exists()


def test_the_serve_commands_filter_option(capsys):
    parser = _parser()
    # Its help said "on the stream protocol, as cueing omct runs it": omct runs the batch protocol.
    text = " ".join(parser.format_help().split())
    assert "stream protocol: a '# cueing stream 1: dt_s=...' line" in text and "omct use the batch protocol" in text
    for name in ("classical", "mpc", "external:./my_filter --gain 0.5"):
        assert parser.parse_args(["--filter", name]).filter == name
    for bad in ("bogus", "external:", "external:  "):
        with pytest.raises(SystemExit):
            parser.parse_args(["--filter", bad])
        assert "--filter: invalid classical, mpc or external:COMMAND value" in capsys.readouterr().err
    from cueing.cli import main
    assert main(["serve", "--filter", "external:/nonexistent/filter", "--duration", "1"]) == 2
    assert "--filter: expected a program that can be started" in capsys.readouterr().err
    assert main(["serve", "--filter", _EXTERNAL, "--params", "p.toml", "--duration", "1"]) == 2
    assert "--params: expected only with the classical or mpc filter" in capsys.readouterr().err


def test_mpc_filter_is_lazy_with_a_clear_error():
    try:
        from cueing.washout.mpc import MPCWashout  # noqa: F401
    except ImportError:
        with pytest.raises(InputError, match="mpc"):
            MotionServer(ServerConfig(input="native://127.0.0.1:0", filter="mpc"))
    else:  # present: --filter mpc builds it on the configured platform and rate
        server = MotionServer(ServerConfig(input="native://127.0.0.1:0", filter="mpc", filter_rate_hz=50.0))
        try:
            assert type(server.washout).__name__ == "MPCWashout" and server.dt_filter == pytest.approx(0.02)
        finally:
            server.close()


@pytest.mark.parametrize("kw, message", [
    ({"input": "tcp://127.0.0.1:0"}, "input: expected a URL scheme"), ({"output": "udp://127.0.0.1"}, "with a port"),
    ({"format": "xml"}, "format"), ({"loss_timeout_s": 0.0}, "loss_timeout_s: expected a positive number"),
    ({"flush_s": 2.0}, "flush_s"), ({"filter": "kalman"}, "kalman"),
    ({"input": "xplane://127.0.0.1:0?version=9"}, "version"),
    # Accepted once, and then the server ran on: commands that never left (a name that does not
    # resolve stalled the loop for 8 s), telemetry dropped from every sender, a fade switched off.
    ({"output": "udp://no.such.host.invalid:6000"},
     r"output: expected a udp://HOST:PORT \(IPv4\) commands can be sent to"),
    ({"output": "udp://999.1.1.1:6000"}, "output: expected a udp://HOST:PORT"),
    ({"output": "udp://127.0.0.1:0"}, "port 0 is no destination"),
    ({"output": "udp://255.255.255.255:6000"}, "output: expected a udp://HOST:PORT"),
    ({"allow": ("localhost",)}, "allow: expected IPv4 addresses .* got 'localhost'"),
    ({"allow": ("127.0.0.0/8",)}, "allow: expected IPv4 addresses"),
    ({"allow": ("::1",)}, "allow: expected IPv4 addresses"),   # the input socket is IPv4: never matched
    ({"allow": ("127.000.0.1",)}, "allow: expected IPv4 addresses"),  # compared as the source's string
    ({"loss_timeout_s": 1e9}, "loss_timeout_s: expected at most 5 s"),
    ({"fade_s": 10**400}, "fade_s: expected a positive number"),   # an int no float holds (OverflowError before)
    ({"fade_s": 1e9}, "fade_s: expected at most 60 s"), ({"ramp_s": 61.0}, "ramp_s: expected at most 60 s"),
    # A stop, a loss or the end of a duration waited for the next tick: at 0.001 Hz, for minutes.
    ({"output_rate_hz": 0.001}, "output_rate_hz: expected at least 10 Hz"),
    # Rounding alone would move the legs at 32 m/s^2 (8 bits at 100 Hz), 12 m/s^2 (16 bits at 1 kHz).
    ({"format": "template:" + "".join(f"{{leg{k}:8}}" for k in range(1, 7))}, "format: expected an encoding fine"),
    ({"format": _LEG_TEMPLATE_16, "output_rate_hz": 1000.0, "filter_rate_hz": 1000.0}, "fine enough for 1000 Hz"),
    ({"filter_rate_hz": 1.0}, "filter_rate_hz: expected at least 10 Hz"),
    ({"input": "xplane://127.0.0.1:0?subscribe=127.0.0.1:49000&rate=abc"}, r"input \?rate=: expected a whole number"),
    ({"input": "xplane://127.0.0.1:0?subscribe=127.0.0.1:49000&rate=1000000000"}, r"input \?rate=: expected"),
])
def test_bad_configuration_is_an_input_error(kw, message):
    with pytest.raises(InputError, match=message):
        MotionServer(ServerConfig(**{"input": "native://127.0.0.1:0", **kw}))


def test_a_session_never_overwrites_an_earlier_sessions_logs(tmp_path):
    for name in ("vehicle.csv", "session.json"):
        earlier = tmp_path / name
        earlier.write_text("an earlier session\n")
        with pytest.raises(InputError, match=f"log: expected a directory without an earlier session's logs.*{name}"):
            MotionServer(ServerConfig(input="native://127.0.0.1:0", log_dir=str(tmp_path)))
        assert earlier.read_text() == "an earlier session\n"
        earlier.unlink()
    # A start that fails (here on its output) leaves nothing that would refuse the next one.
    with pytest.raises(InputError, match="output"):
        MotionServer(ServerConfig(input="native://127.0.0.1:0", output="udp://127.0.0.1:0", log_dir=str(tmp_path)))
    assert not list(tmp_path.iterdir())
    MotionServer(ServerConfig(input="native://127.0.0.1:0", log_dir=str(tmp_path))).close()
    assert (tmp_path / "session.json").exists()


def _phase_lock_run(lock):
    """Packets at 100 Hz, sent half a period after the server's step grid: the waits from each
    packet's arrival to its command, after the lock has settled, and the packets' send phases on
    the server's initial grid [s]."""
    rx = Receiver()
    run = Running(_config(rx, phase_lock=lock))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent_at = []
    try:
        # Half a period after the grid, so that unlocked they wait about 5 ms for their step
        # whatever the threads' start-up delays.
        while getattr(run.server, "_t0", None) is None:
            time.sleep(1e-3)
        grid0 = run.server._t0
        elapsed = time.perf_counter() - grid0
        start = grid0 + (math.floor(elapsed / 0.01) + 2) * 0.01 + 0.005
        time.sleep(max(0.0, start - time.perf_counter()))
        _send_motion(tx, run.address, 0.0, 3.0, 0, rate=100.0, scale=0.2, sent_at=sent_at)
    finally:
        run.stop()
        tx.close()
        rx.close()
    _, legs = _legs_sequence(rx)
    _assert_envelope(legs, 0.01)
    phases = (np.array(sent_at)[100:] - grid0) % 0.01
    return np.array(run.server.latencies)[100:], phases


@pytest.mark.parametrize("lock", [True, False])
def test_phase_lock_steps_just_after_each_packet(lock):
    """At the filter's own rate, a locked schedule makes a packet wait well under half a period."""
    # The premise is packets sent mid-period. A loaded machine can make the sender late, and then
    # even unlocked packets wait little: such a run says nothing. It can also wake the server
    # late, and then locked packets wait longer (a median of 3.6 ms in 1 run of 8 at a load
    # average of 4.4 on 2 cores): the lock is judged on the best of up to 5 runs. A lock that
    # does not work leaves every run at about 5 ms.
    runs = []
    for _ in range(5):
        waits, phases = _phase_lock_run(lock)
        runs.append((round(1e3 * np.median(phases), 1), round(1e3 * np.median(waits), 2)))
        if 3e-3 < np.median(phases) < 7e-3 and (not lock or np.median(waits) < 2.5e-3):
            break
    else:
        if not any(3.0 < phase < 7.0 for phase, _ in runs):
            pytest.fail(f"the sender missed its schedule in 5 runs (median phases {[p for p, _ in runs]} ms, "
                        "expected 5 ms): the machine is too loaded for this test")
        pytest.fail(f"locked packets waited {[w for _, w in runs]} ms on the median in 5 runs "
                    f"(phases {[p for p, _ in runs]} ms)")
    if lock:
        assert np.median(waits) < 2.5e-3   # steps right after the packets
    else:
        assert np.median(waits) > 2.5e-3   # on the 10-ms grid, about 5 ms after the packets


def test_one_far_future_time_stamp_is_dropped_and_a_clock_that_jumps_ahead_is_followed():
    # One packet stamped 1e12 s was taken: every later packet of the sender was "stale" until the
    # telemetry counted as lost and the platform had faded to neutral.
    from cueing.server.server import FUTURE_CONFIRM

    rx = Receiver()
    with _serving(rx, _config(rx, ramp_s=0.3, fade_s=0.3)) as (run, tx):
        seq = _send_motion(tx, run.address, 100.0, 1.0, 0)
        tx.sendto(encode_native(1e12, (0.0, 0.0, -G), (0.0, 0.0, 0.0), seq), run.address)
        seq = _send_motion(tx, run.address, 101.0, 1.0, seq + 1)
        _send_motion(tx, run.address, 500.0, 1.0, seq)  # the sender's clock jumped ahead 398 s
        stats = run.server.stats
        dropped, losses, resyncs = dict(stats.dropped), stats.losses, stats.resyncs
    assert dropped["future"] == 1 + (FUTURE_CONFIRM - 1) and dropped["stale"] == 0
    assert (losses, resyncs) == (0, 1)
    out, legs = _legs_sequence(rx)
    _assert_envelope(legs, run.server.dt_out)
    engaged = np.array([bool(o["flags"] & P.FLAG_ENGAGED) for o in out])
    assert len(np.flatnonzero(np.diff(engaged.astype(int)))) == 2  # engaged once, faded out at the stop


@contextlib.contextmanager
def _serve_in_a_process(tmp_path, rx, preexec_fn=None):
    """``cueing serve`` in its own process, its commands to ``rx``, started once it says so: yields
    the process, a socket to send it telemetry and its input address; on exit the process is
    killed if it still runs, the socket and ``rx`` closed."""
    import subprocess

    port = _free_port()
    command = [sys.executable, "-c", "import sys; from cueing.cli import main; sys.exit(main())", "serve",
               "--input", f"native://127.0.0.1:{port}", "--output", rx.url, "--format", "legs-bin",
               "--ramp", "0.3", "--fade", "0.5", "--quiet", "--stats", "--log", str(tmp_path / "session")]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=preexec_fn)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        assert "cueing serve:" in process.stderr.readline()
        yield process, tx, ("127.0.0.1", port)
    finally:
        if process.poll() is None:
            process.kill()
        tx.close()
        rx.close()


def _free_port() -> int:
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    return port


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_a_stop_signal_fades_to_neutral_and_exits_with_its_status(tmp_path, signame):
    # SIGHUP (a closed terminal, a dropped ssh session) closed the sockets with the platform
    # mid-stroke, its legs moving at 0.25-0.39 m/s; SIGINT and SIGTERM faded out but exited 0.
    import signal

    signum = getattr(signal, signame, None)
    if signum is None:
        pytest.skip(f"no {signame} here")
    rx = Receiver()
    with _serve_in_a_process(tmp_path, rx) as (process, tx, address):
        _send_motion(tx, address, 0.0, 1.2, 0, scale=2.0)
        process.send_signal(signum)
        _send_motion(tx, address, 1.2, 0.5, 120, scale=2.0)  # telemetry goes on during the stop
        out, err = process.communicate(timeout=30)
    assert process.returncode == 128 + signum, err
    assert "the platform was left at neutral and at rest" in err and "packets received" in out
    commands, legs = _legs_sequence(rx)
    _assert_envelope(legs, 0.01)
    assert np.abs(legs[-1] - PLATFORM.neutral_legs).max() < 1e-9 and np.abs(legs[-1] - legs[-2]).max() < 1e-9
    assert np.abs(legs - PLATFORM.neutral_legs).max() > 0.02  # the premise: it was moving
    assert commands[-1]["flags"] & P.FLAG_STOPPING
    assert json.loads((tmp_path / "session" / "session.json").read_text())["valid"] > 100


def test_run_in_the_main_thread_takes_a_ctrl_c_as_a_stop():
    # Under Python's default handling a Ctrl-C raised KeyboardInterrupt inside run(), which closed
    # the sockets with the platform 0.16 m of leg from neutral and moving.
    import os
    import signal

    rx = Receiver()
    server = MotionServer(_config(rx, ramp_s=0.3, fade_s=0.5))
    address = server.input_address

    def telemetry():
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        _send_motion(tx, address, 0.0, 1.2, 0, scale=2.0)
        os.kill(os.getpid(), signal.SIGINT)
        _send_motion(tx, address, 1.2, 0.5, 120, scale=2.0)
        tx.close()

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    sender = threading.Thread(target=telemetry)
    sender.start()
    try:
        server.run(20.0)
    except KeyboardInterrupt:
        pytest.fail("the Ctrl-C came out of run() instead of stopping it")
    finally:
        sender.join()
        signal.signal(signal.SIGINT, previous)
        rx.close()
    assert server.stop_signal == signal.SIGINT and server.at_neutral
    assert signal.getsignal(signal.SIGINT) is previous
    _, legs = _legs_sequence(rx)
    _assert_envelope(legs, server.dt_out)
    assert np.abs(legs[-1] - PLATFORM.neutral_legs).max() < 1e-9
    assert np.abs(legs - PLATFORM.neutral_legs).max() > 0.02


def test_a_session_log_that_cannot_be_written_stops_the_session_at_neutral(tmp_path):
    # A full disk (here: files limited to 16 kB, EFBIG as ENOSPC would give) raised out of run()
    # mid-motion: a double traceback, no session.json, the platform left 0.15 m from neutral.
    resource = pytest.importorskip("resource")
    import signal

    def limit_files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (16 * 1024, 16 * 1024))

    rx = Receiver()
    with _serve_in_a_process(tmp_path, rx, preexec_fn=limit_files) as (process, tx, address):
        seq = 0
        while process.poll() is None and seq < 1500:  # the logs pass 16 kB within about 2 s
            seq = _send_motion(tx, address, seq / 100.0, 0.5, seq, scale=2.0)
        out, err = process.communicate(timeout=30)
    assert process.returncode == 2, err
    assert "log: writing the session log" in err and "File too large" in err and "Traceback" not in err
    _, legs = _legs_sequence(rx)
    _assert_envelope(legs, 0.01)
    assert np.abs(legs[-1] - PLATFORM.neutral_legs).max() < 1e-9
    assert np.abs(legs - PLATFORM.neutral_legs).max() > 0.02
    session = json.loads((tmp_path / "session" / "session.json").read_text())
    assert "File too large" in session["log_error"] and session["valid"] > 0
