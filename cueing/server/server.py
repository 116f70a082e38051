"""The real-time motion server: simulator telemetry in (UDP), platform commands out (UDP).

::

    datagram --source allow-list--> decoder --order/duplicate check--> newest sample (held)
        --> engagement (input fade) --> washout.step at the filter's rate
        --> engagement (output blend to neutral) --> SafetyLimiter at the output rate --> encoder --> UDP

Safety design
-------------
- **Whatever arrives, the command stream stays in the envelope.** The last element before the
  socket is a :class:`~cueing.washout.limiter.SafetyLimiter` running at the *output* rate on the
  sequence of commands actually sent (the filter's own limiter runs at the filter's rate, and the
  blending below can itself create motion). So every sent sequence, taken at the output rate,
  obeys the leg stroke, speed and acceleration limits (``StewartPlatform.check``), and so do the
  values a platform decodes from it: the limiter works on the platform's limits less what the
  encoding's rounding can add (``Encoder.leg_quantum_m``).
- **Real time.** A tick the loop misses is skipped (``late_ticks``), never made up with a burst:
  two commands never leave less than :data:`MIN_INTERVAL` periods apart (after a filter step of
  nearly a period, the next tick used to follow at once). Otherwise the real intervals vary with
  the filter's step time (at equal rates a tick sends the step just taken: an MPC's 1-4 ms) and
  the loop's wake-up, around the grid, and the phase lock moves a period by up to a tenth (its
  net drift is bounded, so it follows the sender's phase, not another rate). So the limits hold
  for the sequence, and for a platform that executes each command as it arrives only up to that
  jitter. Nor can a missed
  tick be made safe for a platform that holds its last command through the gap: it stops there,
  and the next command resumes the sequence's speed. Restarting the limiter from rest instead
  would break the sequence's own limits (and those of a platform that interpolates through the
  gap), so the sequence is kept, and late ticks are counted and shown.
- **Bad packets are drops, never crashes.** Decoders raise only :class:`PacketError` (any other
  exception from a decoder is counted as ``format``); every datagram is counted as valid or by its
  drop reason (``source``, ``size``, ``format``, ``version``, ``nonfinite``, ``range``, ``stale``
  for time going backwards or reordered, ``future`` for time running ahead, ``duplicate``).
- **Engagement** ``e`` in [0, 1] moves at ``1 / ramp_s`` towards 1 while telemetry is fresh, and at
  ``1 / fade_s`` towards 0 when no valid packet came for ``loss_timeout_s`` or a stop was asked
  for. With ``g = 3 e^2 - 2 e^3`` (smooth at both ends) the filter is fed ``rest + g (sample - rest)``
  and the command is ``g * pose``: start-up ramps in from neutral, a loss fades to neutral (and at
  ``e = 0`` the filter is reset once, so the return ramps in from a clean neutral state without a
  jump; until the return it is not called, and a slow reset, an external program's restart, finishes in
  a thread while the commands stay at neutral: :data:`RESET_WAIT_S`),
  and :meth:`MotionServer.stop` fades to neutral and keeps sending until the legs are at neutral
  and at rest before it closes.
- **Time.** The filter steps on the server's monotonic clock at its own ``dt`` (step k at session
  time k dt), fed the newest valid sample (held between packets, whatever their rate), so its
  steps are evenly spaced however the packets come. The output ticks at the output rate on the
  same clock; at equal rates a tick sends the step just taken, at other rates the filter pose one
  filter step back, linearly interpolated (no staircase). A packet's own time (``native``) orders
  packets (older or equal: ``stale``/``duplicate``); the times of a sender that restarted are
  accepted again once the telemetry is lost and faded out. A packet whose time runs ahead of
  real time by more than ``resync_s`` (against the fastest path seen) is dropped as ``future``
  unless :data:`FUTURE_CONFIRM` in a row agree on the new time base: one far-future time stamp
  made every later packet of the sender stale until a loss, a sender whose clock jumped ahead
  is followed. A sender lagging further behind re-fixes the offset (``resyncs``). Packets
  without a time (FlightGear, X-Plane) are ordered by arrival; a byte-identical repeat is
  counted as ``duplicate`` but keeps the link alive.
- **Stops.** :meth:`MotionServer.stop`, the end of ``duration``, and in the main thread SIGINT,
  SIGTERM and SIGHUP where they still have Python's default handling (``cueing serve`` sets its
  own, the same), fade to neutral as above; a Ctrl-C that raised mid-loop, or a terminal closed,
  used to close the sockets with the platform mid-stroke. A session log that cannot be written
  (a full disk) stops the session the same way, and :meth:`~MotionServer.run` then raises. A
  fault in the loop itself brakes to neutral through the output limiter alone, then is re-raised.
- Binds 127.0.0.1 unless the input URL names another address.
"""

from __future__ import annotations

import collections
import ipaddress
import math
import select
import signal
import socket
import sys
import threading
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from cueing.errors import CueingError, InputError
from cueing.server import protocols
from cueing.server.logs import SessionLog
from cueing.server.protocols import DROP_REASONS, PacketError
from cueing.washout.limiter import SafetyLimiter
from platforms import StewartPlatform, load_platform

G = protocols.STANDARD_GRAVITY
REST = (0.0, 0.0, -G, 0.0, 0.0, 0.0)
INPUT_SCHEMES = tuple(protocols.DECODERS)
OUTPUT_SCHEMES = ("udp",)
#: Largest datagram read [bytes]; anything longer is truncated by the kernel and dropped as "size".
MAX_DATAGRAM = 65536
#: Longest telemetry loss [s] before the fade to neutral, and longest ramp-in or fade [s], that a
#: configuration may ask for: beyond them the fade, a safety function, is as good as switched off.
MAX_LOSS_TIMEOUT_S = 5.0
MAX_RAMP_S = 60.0
#: X-Plane's RREF subscription rates [Hz] the input accepts.
XPLANE_RATES = (1, 1000)
#: Datagrams read per loop pass at most (so a flood cannot starve the output ticks).
MAX_BATCH = 256
#: Longest wait [s] for one step of an external filter (``filter="external:..."``): the loop waits
#: for it, so past this a step is a failed filter; the start-up has the wrapper's own 30 s.
EXTERNAL_STEP_TIMEOUT_S = 0.05
#: How long the loop waits for a filter's reset after a fade-out [s] before it goes on without it:
#: the reset then finishes in a thread while the commands stay at neutral, and the engagement ramps
#: in only after it (an external filter's reset restarts its program: about 0.1 s for a Python one,
#: seconds for some, a gap in the commands that a platform's watchdog may take for a lost host).
RESET_WAIT_S = 0.001
#: How long closing the server waits for a reset still running in a filter the caller gave [s].
RESET_CLOSE_WAIT_S = 5.0
#: Lowest filter and output rates [Hz]: below them a stop, a loss or the end of a duration waits
#: for the next tick (a 0.001-Hz output ignored SIGTERM for minutes).
MIN_RATE_HZ = 10.0
#: The phase lock: each packet moves the schedule by at most LOCK_STEP of a period, and the moves
#: of the last LOCK_WINDOW filter steps add up to at most LOCK_DRIFT periods either way. It follows
#: the jitter of packets at the filter's rate (slower moves let an MPC's packets miss their step: its
#: packet-to-command p99 went from 5 to 7-10 ms), not a sender at another rate (unbounded, a
#: 104-120 Hz sender made the commands 4-10 % too frequent; now 1 % at most). One period of drift
#: is enough to close any phase error, whose wait is less than a period.
LOCK_STEP = 0.1
LOCK_WINDOW = 100
LOCK_DRIFT = 1.0
#: Packets in a row whose times agree on a time base ahead of real time that make it the sender's
#: (fewer are dropped as ``future``): a clock that jumped ahead, not one stray time stamp.
FUTURE_CONFIRM = 3
#: Shortest real interval between two commands, as a share of the output period: no burst after a
#: slow pass. Not more: at equal rates the send time follows the filter's step time, and a rule of
#: nearly a whole period pushed every later tick off the grid until one was skipped (an MPC's
#: packet-to-command p99 went from 5 ms to 7.6-9.2 ms, 1-kHz ticks drifted with wake-up jitter).
MIN_INTERVAL = 0.5


@dataclass
class ServerConfig:
    """Configuration of :class:`MotionServer` (every time in s, every rate in Hz).

    Parameters
    ----------
    input : str
        ``fg-native://HOST:PORT``, ``xplane://HOST:PORT[?subscribe=XHOST:XPORT&rate=N&version=V]`` or
        ``native://HOST:PORT``; port 0 picks a free port (see ``MotionServer.input_address``).
    output : str
        ``udp://HOST:PORT`` the commands are sent to.
    format : str
        ``legs``, ``pose``, ``legs-bin``, ``pose-bin`` or ``template:...`` (:mod:`.protocols`).
    filter : str
        ``classical``, ``mpc`` or ``external:COMMAND``: a team's own program on the stream protocol
        (:class:`~cueing.scoring.blackbox.ExternalWashout`), started before the session, given
        :data:`EXTERNAL_STEP_TIMEOUT_S` a step (past it, a failed filter: the session fades out).
    params : str or None
        Filter parameter TOML file.
    platform : str or StewartPlatform
        Platform name or TOML file.
    filter_rate_hz, output_rate_hz : float
        The filter's step rate and the command rate, :data:`MIN_RATE_HZ` to 5000 Hz.
    loss_timeout_s : float
        No valid packet for this long = telemetry lost.
    ramp_s, fade_s : float
        Engagement ramp-in and fade-out times.
    resync_s : float
        Largest stray of a packet's own time from its arrival before the offset is re-fixed.
    allow : tuple of str
        Source addresses accepted (empty: any).
    log_dir : str or None
        Session log directory (:mod:`.logs`); None: no log.
    flush_s : float
        Log flush period (at most 1 s).
    status : bool
        Print a status line on stderr about once per second.
    stop_timeout_s : float
        Longest return to neutral after a stop request, beyond the ``fade_s`` of the fade itself.
    phase_lock : bool
        When packets come at about the filter's rate (intervals within 25 % of its period: their
        arrival is read after a filter step, an MPC's of up to a few ms) and the output rate equals
        it, slide the step and tick schedule so that each step comes just after a packet
        (``phase_margin_s`` later): the packet no longer waits up to one period for the next step.
        A packet moves the schedule by at most :data:`LOCK_STEP` of a period, and the moves of the
        last :data:`LOCK_WINDOW` steps add up to at most :data:`LOCK_DRIFT` periods: the phase of
        a sender at the filter's rate is followed, the rate of another sender is not (at most 1 %).
    phase_margin_s : float
        Time kept between a packet's expected arrival and the step that uses it [s].
    """

    input: str = "fg-native://127.0.0.1:5502"
    output: str = "udp://127.0.0.1:6000"
    format: str = "legs"
    filter: str = "classical"
    params: str | None = None
    platform: object = "hexapod-1.2m"
    filter_rate_hz: float = 100.0
    output_rate_hz: float = 100.0
    loss_timeout_s: float = 0.2
    ramp_s: float = 1.5
    fade_s: float = 1.5
    resync_s: float = 0.1
    allow: tuple = ()
    log_dir: str | None = None
    flush_s: float = 0.5
    status: bool = False
    stop_timeout_s: float = 10.0
    phase_lock: bool = True
    phase_margin_s: float = 5e-4

    def check(self) -> None:
        for name in ("filter_rate_hz", "output_rate_hz", "loss_timeout_s", "ramp_s", "fade_s", "resync_s",
                     "flush_s", "stop_timeout_s"):
            v = getattr(self, name)
            # (abs(v) <= max: math.isfinite raises OverflowError on an int no float holds)
            if not (isinstance(v, (int, float)) and abs(v) <= sys.float_info.max and v > 0):
                raise InputError(f"{name}: expected a positive number, got {v!r}")
        if self.flush_s > 1.0:
            raise InputError(f"flush_s: expected at most 1 s (a crash may lose at most a second), got {self.flush_s!r}")
        # A longer loss timeout would keep a platform engaged on a simulator that has gone.
        for name, most in (("loss_timeout_s", MAX_LOSS_TIMEOUT_S), ("ramp_s", MAX_RAMP_S), ("fade_s", MAX_RAMP_S)):
            if getattr(self, name) > most:
                raise InputError(f"{name}: expected at most {most:g} s, got {getattr(self, name)!r}")
        for address in self.allow:
            try:
                # As a datagram's source arrives on the (IPv4) input socket: canonical dotted quads.
                if not (isinstance(address, str) and str(ipaddress.IPv4Address(address)) == address):
                    raise ValueError
            except ValueError:
                raise InputError(f"allow: expected IPv4 addresses as dotted quads (a sender's, as its datagrams "
                                 f"arrive: 127.0.0.1), got {address!r}") from None
        if self.output_rate_hz > 5000 or self.filter_rate_hz > 5000:
            raise InputError("output_rate_hz, filter_rate_hz: expected at most 5000 Hz")
        for name in ("filter_rate_hz", "output_rate_hz"):
            if getattr(self, name) < MIN_RATE_HZ:
                raise InputError(f"{name}: expected at least {MIN_RATE_HZ:g} Hz (a stop or a loss waits for the next "
                                 f"tick), got {getattr(self, name)!r}")


def _decoder(endpoint: protocols.Endpoint):
    """The input decoder of an endpoint (its query may choose a layout: ``xplane://...?version=N``)."""
    try:
        return protocols.DECODERS[endpoint.scheme](endpoint.query)
    except InputError as exc:
        raise InputError(f"input ?{exc}") from None


def build_washout(name: str, params, platform: StewartPlatform, dt: float):
    """The washout filter named ``name`` (``classical``, ``mpc`` or ``external:COMMAND``; the latter
    two imported lazily)."""
    if name.startswith("external:"):
        from cueing.scoring.blackbox import ExternalWashout
        if params:
            raise InputError("params: expected only with the classical or mpc filter (an external one has its own)")
        # Not limited here: the server's own output limiter holds every command it sends.
        return ExternalWashout(name[len("external:"):], platform, dt=dt, mode="stream",
                               step_timeout_s=max(EXTERNAL_STEP_TIMEOUT_S, 2.0 * dt))
    if name == "classical":
        from cueing.washout.classical import ClassicalParams, ClassicalWashout
        p = ClassicalParams.from_toml(params) if params else None
        return ClassicalWashout(p, platform, dt=dt, seat=None)
    if name == "mpc":
        try:
            from cueing.washout import mpc
            cls = mpc.MPCWashout
        except (ImportError, AttributeError) as exc:
            raise InputError(f"filter: 'mpc' needs cueing.washout.mpc.MPCWashout, which is not available "
                             f"in this installation ({exc})") from None
        import inspect
        accepted = inspect.signature(cls).parameters
        kwargs = {"platform": platform, "dt": dt}
        if "seat" in accepted:
            kwargs["seat"] = None  # the server drives the platform only
        if params:
            for pname, kw in (("MPCParams", "params"), ("MPCWeights", "weights")):
                pcls = getattr(mpc, pname, None)
                if pcls is not None and kw in accepted:
                    kwargs[kw] = pcls.from_toml(params)
                    break
            else:
                raise InputError("params: cueing.washout.mpc has no MPCParams/MPCWeights to read the TOML file with")
        try:
            return cls(**kwargs)
        except TypeError as exc:
            raise InputError(f"filter: could not build MPCWashout({', '.join(kwargs)}): {exc}") from None
    raise InputError(f"filter: expected 'classical', 'mpc' or 'external:COMMAND', got {name!r}")


def _smooth(e: float) -> float:
    return e * e * (3.0 - 2.0 * e)


def _percentiles(values) -> dict:
    if not values:
        return {"n": 0}
    a = np.asarray(values) * 1e3
    return {"n": int(a.size), "p50_ms": float(np.percentile(a, 50)), "p99_ms": float(np.percentile(a, 99)),
            "max_ms": float(a.max())}


@dataclass
class ServerStats:
    """Counters of a session (see :meth:`MotionServer.stats_summary`)."""

    received: int = 0
    valid: int = 0
    dropped: dict = field(default_factory=lambda: {r: 0 for r in DROP_REASONS})
    sent: int = 0
    send_errors: int = 0
    filter_errors: int = 0
    late_ticks: int = 0
    filter_steps: int = 0  #: steps of the filter's schedule taken (idle ones included)
    idle_steps: int = 0  #: of those, at neutral with the filter faded out and reset: not called
    skipped_steps: int = 0
    resyncs: int = 0
    losses: int = 0
    limited: int = 0
    min_margin_m: float = math.inf

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())


class MotionServer:
    """Steps a washout filter on UDP telemetry and sends the platform its commands.

    Parameters
    ----------
    config : ServerConfig
    washout : object, optional
        Any object with the washout protocol (``reset()``, ``step(t, f, w) -> command`` with a
        ``.pose``, ``dt``, ``platform``); default: built from ``config.filter``.

    Notes
    -----
    The sockets are bound in the constructor (``input_address`` is then known, also for port 0).
    :meth:`run` serves until ``duration`` (session seconds) or :meth:`stop`, then returns the
    platform to neutral and closes everything. :meth:`stop` may be called from another thread or
    a signal handler. See the module docstring for the safety design.
    """

    def __init__(self, config: ServerConfig, washout=None):
        config.check()
        self.config = config
        self.input_endpoint = protocols.parse_url(config.input, INPUT_SCHEMES, "input")
        self.output_endpoint = protocols.parse_url(config.output, OUTPUT_SCHEMES, "output")
        self.decode = _decoder(self.input_endpoint)
        built = washout is None
        if built:
            platform = config.platform if isinstance(config.platform, StewartPlatform) else load_platform(config.platform, "platform")
            washout = build_washout(config.filter, config.params, platform, 1.0 / config.filter_rate_hz)
        for attr in ("reset", "step", "dt", "platform"):
            if not hasattr(washout, attr):
                raise InputError(f"washout: expected an object with reset/step/dt/platform, got {type(washout).__name__}")
        self.washout = washout
        self.platform = washout.platform
        self.dt_filter = float(washout.dt)
        self.dt_out = 1.0 / config.output_rate_hz
        self.encoder = protocols.Encoder(config.format, self.platform)
        self.limiter = self._output_limiter()
        self.allow = frozenset(config.allow)
        self.stats = ServerStats()
        self.step_times = collections.deque(maxlen=200_000)
        self.latencies = collections.deque(maxlen=200_000)
        self._stop_requested = False
        self.stop_signal: int | None = None  # the first signal that asked for the stop (see stop)
        self.filter_error: str | None = None  # the first exception a washout's step raised
        self._closed = False
        self._open_sockets()  # first: a start that fails on an address leaves no session files behind
        self._owns_washout = built  # its resources (an external program) are the server's to end
        self.log = None
        try:
            self._reset_state()  # an external filter's program starts here: before any command or file
            self.log = SessionLog(config.log_dir) if config.log_dir else None
        except BaseException:
            if self._xplane_target is not None:
                self._xplane_subscribe(0)
            self.sock.close()
            self.out_sock.close()
            self._close_washout()
            raise

    # ------------------------------------------------------------------ sockets

    def _open_sockets(self):
        ep = self.input_endpoint
        # The addresses are checked before any socket opens, so a bad one leaves none open.
        self.out_address = self._output_address()
        self._xplane_target = None
        if ep.scheme == "xplane" and "subscribe" in ep.query:
            sub = protocols.parse_url("udp://" + ep.query["subscribe"], ("udp",), "input ?subscribe=")
            rate = ep.query.get("rate", "50")
            if not (rate.isascii() and rate.isdigit() and XPLANE_RATES[0] <= int(rate) <= XPLANE_RATES[1]):
                raise InputError(f"input ?rate=: expected a whole number of Hz from {XPLANE_RATES[0]} to "
                                 f"{XPLANE_RATES[1]}, got {rate!r}")
            self._xplane_target, self._xplane_rate = (sub.host, sub.port), int(rate)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
            self.sock.bind((ep.host, ep.port))
            self.sock.setblocking(False)
            self.out_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        except OSError as exc:
            self.sock.close()
            raise InputError(f"input: could not bind {ep.host}:{ep.port}: {exc}") from None
        self.out_sock.setblocking(False)
        self.input_address = self.sock.getsockname()
        if self._xplane_target is not None:
            self._xplane_subscribe(self._xplane_rate)

    def _output_address(self) -> tuple[str, int]:
        """The commands' destination, resolved once (a name resolved at every send stalls the loop
        for seconds when it does not resolve) and checked to be one a datagram can go to."""
        ep = self.output_endpoint
        try:
            if not 0 < ep.port < 65536:
                raise OSError(f"port {ep.port} is no destination")
            address = socket.getaddrinfo(ep.host, ep.port, socket.AF_INET, socket.SOCK_DGRAM)[0][4]
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
                probe.connect(address)  # refuses a broadcast address (no SO_BROADCAST) and no route
        except (OSError, UnicodeError) as exc:
            raise InputError(f"output: expected a udp://HOST:PORT (IPv4) commands can be sent to, got "
                             f"{self.config.output!r} ({exc})") from None
        return address

    def _output_limiter(self) -> SafetyLimiter:
        """The limiter of the commands sent: on the platform's limits less what the encoding's
        rounding can add (``q = encoder.leg_quantum_m`` on every leg: ``2 q / dt`` of speed, ``4 q /
        dt^2`` of acceleration, ``q`` of stroke)."""
        p, dt = self.platform, self.dt_out
        q = float(getattr(self.encoder, "leg_quantum_m", 0.0))
        speed = p.leg_speed_max - 2.0 * q / dt
        accel = p.leg_accel_max - 4.0 * q / dt**2
        if speed < 0.5 * p.leg_speed_max or accel < 0.5 * p.leg_accel_max:
            raise InputError(f"format: expected an encoding fine enough for {1 / dt:g} Hz commands, got one whose "
                             f"rounding moves a leg by up to {q:.3g} m: {4 * q / dt**2:.3g} m/s^2 of acceleration "
                             f"and {2 * q / dt:.3g} m/s of speed from the rounding alone, against the platform's "
                             f"{p.leg_accel_max:g} m/s^2 and {p.leg_speed_max:g} m/s (use more bits or a lower rate)")
        derated = replace(p, leg_speed_max=speed, leg_accel_max=accel)
        return SafetyLimiter(derated, dt, margin=1e-6 + q)

    def _xplane_subscribe(self, rate: int):
        for request in protocols.xplane_rref_requests(rate):
            try:
                self.sock.sendto(request, self._xplane_target)
            except OSError:
                self.stats.send_errors += 1

    def _reset_state(self):
        self.washout.reset()
        self.limiter.reset()
        self.engagement = 0.0
        self._e_time = 0.0
        self._filter_pose = np.zeros(6)
        self._filter_prev = np.zeros(6)
        self._k = 0  # filter steps taken; step k runs at session time k * dt_filter
        self._filter_time = 0.0
        self._history = collections.deque([(0.0, np.zeros(6))], maxlen=4)
        self._latest = None  # values of the newest valid sample
        self._held = REST  # what the filter is fed (the newest sample, or rest once faded out)
        self._last_valid = None  # arrival of the last valid packet
        self._last_packet_t = None
        self._last_bytes = None
        self._offset = None
        self._ahead = None  # (lag, time, count) of the packets in a row ahead of real time (dropped)
        self._lost = True
        self._filter_clean = True
        self._resetting = None  # (thread, outcome) of a reset finishing beside the loop
        self._input_seq = 0
        self._pending = []  # arrival times of packets applied since the last command
        self._applied = []  # arrival times of packets received since the last filter step
        self._margin = math.nan
        self.last_command = None

    # ------------------------------------------------------------------ control

    def stop(self, signum: int | None = None) -> None:
        """Ask the server to return to neutral and exit (thread- and signal-safe); ``signum``: the
        signal that asked, kept in :attr:`stop_signal` (the first one)."""
        if signum is not None and self.stop_signal is None:
            self.stop_signal = int(signum)
        self._stop_requested = True

    def _stop_on_signals(self) -> dict:
        """Take SIGINT, SIGTERM and SIGHUP as :meth:`stop` where they have Python's default
        handling (a KeyboardInterrupt, or the process's end) and this is the main thread; the
        handlers replaced, to put back."""
        if threading.current_thread() is not threading.main_thread():
            return {}
        replaced = {}
        for name in ("SIGINT", "SIGTERM", "SIGHUP"):
            s = getattr(signal, name, None)
            if s is not None and signal.getsignal(s) in (signal.default_int_handler, signal.SIG_DFL):
                replaced[s] = signal.signal(s, lambda signum, frame: self.stop(signum))
        return replaced

    @property
    def stopping(self) -> bool:
        return self._stop_requested

    def run(self, duration: float | None = None) -> ServerStats:
        """Serve until ``duration`` session seconds have passed or :meth:`stop` was called; then
        fade to neutral, send until the legs are at neutral and at rest, and close."""
        clock = time.perf_counter
        self._t0 = t0 = clock()
        dt_f, dt_out = self.dt_filter, self.dt_out
        tick_index = 0
        next_tick = 0.0
        next_flush = self.config.flush_s
        next_status = 1.0
        stop_since = None
        stop_limit = self.config.fade_s + self.config.stop_timeout_s
        last_sent = None  # clock() when the last command left: the next keeps MIN_INTERVAL from it
        min_interval = MIN_INTERVAL * dt_out
        shifts = collections.deque()  # (filter step, shift [s]) of the phase lock's recent moves
        sock = self.sock
        readable = [sock]
        lock = self.config.phase_lock and abs(dt_out - dt_f) < 1e-12
        replaced = self._stop_on_signals()
        try:
            while True:
                now = clock() - t0
                if duration is not None and now >= duration:
                    self._stop_requested = True
                if self._stop_requested and stop_since is None:
                    stop_since = now
                # The next tick: on the grid, but never sooner than MIN_INTERVAL periods after the
                # last command in real time (no burst after a slow pass).
                tick_at = next_tick if last_sent is None else max(next_tick, last_sent - t0 + min_interval)
                wait = min(tick_at, (self._k + 1) * dt_f) - now
                if wait > 0:
                    try:
                        select.select(readable, [], [], wait)
                    except InterruptedError:
                        pass
                last_valid = self._last_valid
                for _ in range(MAX_BATCH):
                    try:
                        data, addr = sock.recvfrom(MAX_DATAGRAM)
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError:  # e.g. an ICMP error surfacing on the UDP socket: not a packet
                        break
                    self._on_datagram(data, addr, clock() - t0)
                if lock and self._last_valid is not None and self._last_valid != last_valid:
                    shift = self._phase_shift(last_valid, self._last_valid, shifts)
                    if shift:
                        t0 -= shift
                        self._t0 = t0
                now = clock() - t0
                self._advance(now)
                steps = 0
                while (self._k + 1) * dt_f <= now + 1e-9 * dt_f:
                    if steps >= 2:  # the loop fell behind: skip filter steps rather than burst through them
                        self._skip_filter_steps(now)
                        break
                    self._filter_step()
                    steps += 1
                real = clock()  # after the steps: a slow one must not leave the tick's time stale
                now = real - t0
                if now >= next_tick and (last_sent is None or real - last_sent >= min_interval):
                    self._tick(tick_index * dt_out)
                    # After the send: read before it, a preemption between the two (a loaded
                    # machine) let the next command leave sooner than MIN_INTERVAL after this one.
                    last_sent = clock()
                    tick_index += 1
                    due = int(now / dt_out) + 1
                    if due > tick_index:
                        self.stats.late_ticks += due - tick_index
                        tick_index = due
                    next_tick = tick_index * dt_out
                    if stop_since is not None and (self.at_neutral or now - stop_since > stop_limit):
                        break
                if now >= next_flush:
                    if self.log:
                        self.log.flush()
                    next_flush = now + self.config.flush_s
                if self.log is not None and self.log.error is not None:
                    self._stop_requested = True  # the session is no longer recorded: back to neutral
                if self.config.status and now >= next_status:
                    self._print_status(now)
                    next_status = now + 1.0
        except BaseException:
            # A fault in the loop itself (a bug, a MemoryError, a KeyboardInterrupt under the
            # caller's own handling) used to close the sockets with the platform mid-stroke.
            self._brake_to_neutral(tick_index, last_sent)
            raise
        finally:
            for s, handler in replaced.items():
                signal.signal(s, handler)
            self.close()
            if self.config.status:
                sys.stderr.write("\n")
        if self.log is not None and self.log.error is not None:
            raise CueingError(f"log: writing the session log in {str(self.log.directory)!r} failed "
                              f"({self.log.error}); the platform was brought back to neutral within its limits and "
                              f"the session stopped (what was written before it is kept)")
        if self.filter_error is not None:
            raise CueingError(f"washout: its step raised {self.filter_error}; the platform was brought back to "
                              f"neutral within its limits and the session stopped ({self.stats.filter_errors} "
                              f"failed steps)")
        return self.stats

    def _brake_to_neutral(self, tick_index: int, last_sent: float | None) -> None:
        """After a fault in :meth:`run`'s loop: command neutral through the output limiter alone
        (it brakes within the leg limits) at the output rate, until the legs are at neutral and at
        rest or ``fade_s + stop_timeout_s`` have passed. Nothing else of the loop is trusted; a
        failure here ends the attempt (the caller re-raises the fault)."""
        clock, dt_out = time.perf_counter, self.dt_out
        self._stop_requested = True
        self.engagement = 0.0
        neutral = np.zeros(6)
        deadline = clock() + self.config.fade_s + self.config.stop_timeout_s
        next_send = clock() if last_sent is None else last_sent + dt_out
        try:
            while not self._legs_at_rest() and clock() < deadline:
                delay = next_send - clock()
                if delay > 0:
                    time.sleep(delay)
                safe = self.limiter.step(neutral)
                legs = self.limiter._L
                t = tick_index * dt_out
                payload = self.encoder(t, safe, legs, self.stats.sent, self._input_seq, protocols.FLAG_STOPPING)
                self.out_sock.sendto(payload, self.out_address)
                self.stats.sent += 1
                self.last_command = (t, safe, list(legs))
                if self.log is not None and self.log.error is None:
                    self.log.command(t, safe.tolist(), legs)
                tick_index += 1
                next_send = max(next_send + dt_out, clock() + MIN_INTERVAL * dt_out)
        except Exception:  # noqa: BLE001 - the fault that brought us here is the one to report
            pass

    def _phase_shift(self, previous: float | None, arrival: float, shifts: collections.deque) -> float:
        """How far to advance the schedule [s] after a packet arriving at ``arrival`` (session time).

        Only when the packets come at about the filter's rate (the last interval within 25 % of dt):
        the wait until the next step, less the margin, closed by a fifth per packet and at most
        :data:`LOCK_STEP` of a period, so that the steps settle just after the packets; and only as
        far as keeps the moves of the last :data:`LOCK_WINDOW` steps (``shifts``, updated here)
        within :data:`LOCK_DRIFT` periods either way.
        """
        dt = self.dt_filter
        if previous is None or abs((arrival - previous) - dt) > 0.25 * dt:
            return 0.0
        wait = (self._k + 1) * dt - arrival
        error = wait - self.config.phase_margin_s
        shift = max(-LOCK_STEP * dt, min(LOCK_STEP * dt, 0.2 * error))
        while shifts and shifts[0][0] <= self._k - LOCK_WINDOW:
            shifts.popleft()
        net = sum(x for _, x in shifts)
        shift = max(-LOCK_DRIFT * dt - net, min(LOCK_DRIFT * dt - net, shift))
        if shift:
            shifts.append((self._k, shift))
        return shift

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._xplane_target is not None:
            self._xplane_subscribe(0)
        self.sock.close()
        self.out_sock.close()
        self._close_washout()
        if self.log:
            self.log.close()
            self.log.write_summary(self.stats_summary())

    def _close_washout(self) -> None:
        """End a filter the server built that holds a resource (an external filter's program),
        after a reset still running beside the loop (bounded by the external filter's own start-up
        timeout): ended before it, a restarting program would be left behind. A filter the caller
        gave is the caller's to end: its reset is waited for :data:`RESET_CLOSE_WAIT_S` at most."""
        owned = getattr(self, "_owns_washout", False)
        if getattr(self, "_resetting", None) is not None:
            if owned:
                self._finish_reset(wait=True)
            else:
                self._resetting[0].join(RESET_CLOSE_WAIT_S)
        close = getattr(self.washout, "close", None) if owned else None
        if close is not None:
            close()

    @property
    def at_neutral(self) -> bool:
        """The commands have faded out and the last one left the legs at neutral and at rest."""
        return self.engagement <= 0.0 and self._legs_at_rest()

    def _legs_at_rest(self) -> bool:
        """The output limiter's last command left the legs at neutral and at rest."""
        neutral = self.platform.neutral_legs
        legs = self.limiter._L
        v = self.limiter._v
        return max(abs(a - b) for a, b in zip(legs, neutral)) < 1e-9 and max(abs(x) for x in v) < 1e-9

    # ------------------------------------------------------------------ input

    def _drop(self, reason, arrival, addr, size):
        self.stats.dropped[reason] += 1
        if self.log:
            self.log.packet(arrival, addr[0], size, reason)

    def _on_datagram(self, data: bytes, addr, arrival: float) -> None:
        self.stats.received += 1
        if self.allow and addr[0] not in self.allow:
            return self._drop("source", arrival, addr, len(data))
        try:
            sample = self.decode(data)
        except PacketError as exc:
            return self._drop(exc.reason if exc.reason in DROP_REASONS else "format", arrival, addr, len(data))
        except Exception:  # a decoder bug must not take the platform down: count it as malformed
            return self._drop("format", arrival, addr, len(data))
        if sample.t is not None:
            if self._lost and self.engagement == 0.0:
                # Faded out: the next packet starts afresh whatever its time (a sender restarted at
                # t = 0, or one far-future packet, made every later one stale for the session).
                self._last_packet_t = self._offset = None
            if self._last_packet_t is not None and sample.t <= self._last_packet_t:
                return self._drop("duplicate" if sample.t == self._last_packet_t else "stale", arrival, addr, len(data))
            # packet time -> session time: offset = the fastest path seen (so a sample is never in
            # the future), re-fixed when the sender strays from real time by more than resync_s
            lag = arrival - sample.t
            if self._offset is not None and lag < self._offset - self.config.resync_s:
                ahead = self._ahead
                along = ahead is not None and abs(lag - ahead[0]) <= self.config.resync_s and sample.t > ahead[1]
                count = ahead[2] + 1 if along else 1
                if count < FUTURE_CONFIRM:
                    self._ahead = (lag, sample.t, count)
                    return self._drop("future", arrival, addr, len(data))
                self.stats.resyncs += 1  # the sender's clock jumped ahead: its new time base
                self._offset = lag
            self._ahead = None
            self._last_packet_t = sample.t
            if self._offset is None or lag < self._offset:
                self._offset = lag
            elif lag - self._offset > self.config.resync_s:
                self._offset = lag
                self.stats.resyncs += 1
        elif data == self._last_bytes:
            self._last_valid = arrival  # a repeat is a sign of life, but adds nothing
            return self._drop("duplicate", arrival, addr, len(data))
        self._last_bytes = data
        self.stats.valid += 1
        self._input_seq = sample.seq if sample.seq is not None else (self._input_seq + 1) & 0xFFFFFFFF
        if self.log:
            self.log.packet(arrival, addr[0], len(data), "ok", sample)
        self._last_valid = arrival
        self._lost = False
        self._latest = sample.force + sample.rates
        self._held = self._latest
        self._applied.append(arrival)

    def _skip_filter_steps(self, now: float) -> None:
        """Jump the filter to the step due at ``now`` (session time) instead of bursting through the
        missed ones. The vehicle log keeps its uniform time base: the held sample (the newest
        vehicle motion the server had) at every skipped step, so the session still scores."""
        k = int(now / self.dt_filter)
        if k <= self._k:
            return
        self.stats.skipped_steps += k - self._k
        if self.log:
            x = REST if self._lost else self._held
            for j in range(self._k + 1, k + 1):
                self.log.vehicle(j * self.dt_filter, x)
        self._k = k

    def _filter_step(self) -> None:
        """One filter step at session time (k + 1) dt, fed the newest sample (held) through the engagement."""
        self._k += 1
        tau = self._k * self.dt_filter
        x = self._held
        if self._resetting is not None or (self._filter_clean and self.engagement == 0.0):
            # Faded out, the filter reset (or resetting): neutral, without calling it. Fed rest it
            # would stay at rest, but a step makes it one to reset again: every step of a wait for
            # telemetry or a loss reset it, and an external filter's program was restarted at each.
            pose = self._filter_pose = np.zeros(6)
            self.stats.idle_steps += 1
        else:
            pose = self._call_filter(tau, x)
            self._filter_clean = False
        self._filter_prev = self._filter_pose
        self._filter_pose = pose
        self._filter_time = tau
        self._history.append((tau, self._filter_pose))
        self.stats.filter_steps += 1
        if self._applied:
            self._pending.extend(self._applied)
            self._applied.clear()
        if self.log:
            self.log.vehicle(tau, REST if self._lost else x)

    def _call_filter(self, tau: float, x) -> np.ndarray:
        """The filter's pose for the sample ``x`` through the engagement, timed; NaN (a request for
        neutral, which the limiter brakes to) once the filter has failed."""
        g = _smooth(self.engagement)
        if g >= 1.0:
            f, w = x[:3], x[3:]
        else:
            f = (g * x[0], g * x[1], -G + g * (x[2] + G))
            w = (g * x[3], g * x[4], g * x[5])
        start = time.perf_counter()
        pose = np.full(6, np.nan)  # no pose: the limiter takes it as a request for neutral and brakes
        if self.filter_error is None:  # a filter that failed is not called again
            try:
                cmd = self.washout.step(tau, f, w)
                pose = np.asarray(cmd.pose, dtype=float)
                if pose.shape != (6,) or not np.isfinite(pose).all():
                    raise ValueError(f"its command's pose is not six finite numbers: {pose.tolist()!r}")
            except Exception as exc:  # noqa: BLE001 - a team's own filter must not stop the commands mid-motion
                self._filter_failed(exc, tau)
                pose = np.full(6, np.nan)
        self.step_times.append(time.perf_counter() - start)
        return pose

    def _filter_failed(self, exc: Exception, tau: float) -> None:
        """A washout's step (or reset) raised or gave no pose: count it, keep the first cause, and
        stop the session (it fades out, the limiter bringing the platform back to neutral); run()
        then raises with the cause."""
        self.stats.filter_errors += 1
        if self.filter_error is None:
            self.filter_error = f"{type(exc).__name__}: {exc} (at session time {tau:.3f} s)"
        self._stop_requested = True

    def _advance(self, now: float) -> None:
        """Engagement and loss handling at session time ``now``."""
        fresh = self._last_valid is not None and now - self._last_valid <= self.config.loss_timeout_s
        if not fresh and not self._lost:
            self._lost = True
            self.stats.losses += 1
        if self._resetting is not None:
            self._finish_reset()
        target = 1.0 if fresh and not self._stop_requested and self._resetting is None else 0.0
        elapsed = now - self._e_time
        if elapsed > 0:
            self._e_time = now
            e = self.engagement
            if e < target:
                e = min(target, e + elapsed / self.config.ramp_s)
            elif e > target:
                e = max(target, e - elapsed / self.config.fade_s)
            self.engagement = e
        if self.engagement == 0.0 and target == 0.0 and not self._filter_clean and self._resetting is None:
            # faded out: restart the filter from rest, so that the return ramps in from a clean neutral
            self._filter_pose = np.zeros(6)
            self._filter_prev = np.zeros(6)
            self._history = collections.deque([(self._filter_time, np.zeros(6))], maxlen=4)
            if self._lost:
                self._held = REST
            if self.filter_error is None and not self._stop_requested:  # (stopping: no return to ramp in)
                self._start_reset()
            else:
                self._filter_clean = True

    def _start_reset(self) -> None:
        """The filter's reset in a thread, waited for :data:`RESET_WAIT_S`: a quick one (the
        built-in filters') is done within the pass, a slow one (an external program's restart)
        finishes beside the loop, which meanwhile commands neutral and does not ramp in
        (:meth:`_finish_reset`). The filter's own limiter is reset first, if it has one (it models
        the filter's commands, not the platform, which the output limiter holds; an MPC's reset
        starts its model where that limiter is)."""
        outcome = []

        def reset():
            try:
                inner = getattr(self.washout, "limiter", None)
                if isinstance(inner, SafetyLimiter):
                    inner.reset()
                self.washout.reset()
            except BaseException as exc:  # noqa: BLE001 - as a failed step: stop, then raise the cause
                outcome.append(exc)
            else:
                outcome.append(None)

        thread = threading.Thread(target=reset, name="cueing-filter-reset", daemon=True)
        thread.start()
        self._resetting = (thread, outcome)
        thread.join(RESET_WAIT_S)
        self._finish_reset()

    def _finish_reset(self, wait: bool = False) -> None:
        """Take the outcome of a reset that has finished (or, with ``wait``, wait for it): the filter
        is clean, or it failed as a step does."""
        thread, outcome = self._resetting
        if wait:
            thread.join()
        if thread.is_alive():
            return
        self._resetting = None
        if outcome and outcome[0] is not None:
            self._filter_failed(outcome[0], self._filter_time)
        self._filter_clean = True

    # ------------------------------------------------------------------ output

    def _tick(self, t: float) -> None:
        g = _smooth(self.engagement)
        pose = self._filter_pose
        if self.dt_out != self.dt_filter and len(self._history) >= 2:
            # another rate: the filter's pose one filter step back, interpolated (no staircase)
            q = t - self.dt_filter
            hist = self._history
            if q >= hist[-1][0]:
                pose = hist[-1][1]
            elif q <= hist[0][0]:
                pose = hist[0][1]
            else:
                for (ta, pa), (tb, pb) in zip(list(hist)[:-1], list(hist)[1:]):
                    if ta <= q <= tb:
                        pose = pa + ((q - ta) / (tb - ta)) * (pb - pa)
                        break
        request = pose if g >= 1.0 else g * pose
        safe = self.limiter.step(request)
        legs = self.limiter._L
        limited = self.limiter.last_limited
        if limited:
            self.stats.limited += 1
        flags = (protocols.FLAG_LIMITED if limited else 0) | (protocols.FLAG_ENGAGED if g >= 1.0 else 0) \
            | (protocols.FLAG_LOST if self._lost else 0) | (protocols.FLAG_STOPPING if self._stop_requested else 0)
        try:
            payload = self.encoder(t, safe, legs, self.stats.sent, self._input_seq, flags)
            self.out_sock.sendto(payload, self.out_address)
            self.stats.sent += 1
            delivered = True
        except OSError:
            self.stats.send_errors += 1
            delivered = False
        sent = time.perf_counter() - self._t0
        if self._pending:
            self.latencies.extend(sent - a for a in self._pending)
            self._pending.clear()
        margin = min(min(L - self.platform.leg_min, self.platform.leg_max - L) for L in legs)
        if margin < self.stats.min_margin_m:
            self.stats.min_margin_m = margin
        self._margin = margin
        self.last_command = (t, safe, list(legs))
        if self.log and delivered:  # the pose log holds what the platform was sent: scoring reads it so
            self.log.command(t, safe.tolist(), legs)

    # ------------------------------------------------------------------ reporting

    def _print_status(self, now: float) -> None:
        s = self.stats
        drops = ", ".join(f"{k} {v}" for k, v in s.dropped.items() if v)
        recent = list(self.step_times)[-1000:]
        p99 = 1e3 * float(np.percentile(recent, 99)) if recent else float("nan")
        state = "stopping" if self._stop_requested else ("lost" if self._lost else
                                                          ("engaged" if self.engagement >= 1 else "ramping"))
        sys.stderr.write(f"\r{now:7.1f} s  in {s.received} ok {s.valid} dropped {s.dropped_total}"
                         f"{' (' + drops + ')' if drops else ''}  out {s.sent}"
                         f"{f' SEND ERRORS {s.send_errors}' if s.send_errors else ''}"
                         f"{f' FILTER ERRORS {s.filter_errors}' if s.filter_errors else ''}"
                         f"{f' late {s.late_ticks}' if s.late_ticks else ''}  step p99 {p99:.3f} ms  "
                         f"margin {1e3 * getattr(self, '_margin', math.nan):.0f} mm  {state}   ")
        sys.stderr.flush()

    def stats_summary(self) -> dict:
        """Counts by drop reason, latency and step-time percentiles, envelope margin."""
        s = self.stats
        out = {k: v for k, v in asdict(s).items()}
        out["dropped_total"] = s.dropped_total
        out["step_time"] = _percentiles(self.step_times)
        out["packet_to_command"] = _percentiles(self.latencies)
        out["min_margin_m"] = None if math.isinf(s.min_margin_m) else s.min_margin_m
        out["config"] = {k: (v if isinstance(v, (str, int, float, bool, type(None), list, tuple)) else str(v))
                         for k, v in asdict(self.config).items()}
        out["template_ranges"] = {axis: list(r) for axis, r in self.encoder.ranges.items()}
        return out

    def stats_text(self) -> str:
        d = self.stats_summary()
        lines = [f"packets received {d['received']}, valid {d['valid']}, dropped {d['dropped_total']}"]
        lines += [f"  dropped {k:<10} {v}" for k, v in d["dropped"].items() if v]
        lines.append(f"commands sent {d['sent']} (send errors {d['send_errors']}, late ticks {d['late_ticks']}, "
                     f"limited {d['limited']})")
        lines.append(f"filter steps {d['filter_steps']} (idle at neutral {d['idle_steps']}, "
                     f"skipped {d['skipped_steps']}), failed {d['filter_errors']}, "
                     f"telemetry losses {d['losses']}, "
                     f"time resyncs {d['resyncs']}")
        for key, label in (("step_time", "filter step"), ("packet_to_command", "packet in to command out")):
            p = d[key]
            if p["n"]:
                lines.append(f"{label}: p50 {p['p50_ms']:.3f} ms, p99 {p['p99_ms']:.3f} ms, max {p['max_ms']:.3f} ms "
                             f"(n={p['n']})")
        if d["min_margin_m"] is not None:
            lines.append(f"smallest stroke margin {1e3 * d['min_margin_m']:.1f} mm")
        return "\n".join(lines)
