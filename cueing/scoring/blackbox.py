"""Black-box washout filters: a team's own cueing filter behind the washout protocol.

A simulator team rarely wants to rewrite its cueing filter to have it scored. These wrappers give
any filter the washout protocol (``reset()``, ``step(t, specific_force, angular_velocity,
angular_acceleration=None) -> WashoutCommand``, ``run(motion) -> PoseTrajectory``, attributes
``platform`` and ``dt``), so :func:`cueing.evaluation.evaluate`, the maneuver library, OMCT and
scoring from logs work on it unchanged:

- :class:`CallableWashout`: a Python callable ``function(t, sample) -> pose``, one call per sample;
- :class:`ExternalWashout`: an external program, either given the whole maneuver at once (batch
  mode, CSV files in and out) or fed one sample at a time over pipes (stream mode, for real time).

Scoring takes the team's commands as they are: a pose of the wrong shape, NaN or inf, a crashed
or hung program, a missing row are errors that say what came, never silently repaired.

Limiting
--------
``limit=False`` (the default, for scoring): the commands are the team's raw poses; whatever leaves
the platform's envelope is reported by the envelope check (``evaluate(...).envelope``, from
:meth:`platforms.StewartPlatform.check` from neutral at rest, where the run starts: a first pose
away from neutral is the jump it is), with the time and the margin of every violation. This is
the honest score of the filter as written. A pose beyond what a pose log may hold (a translation
beyond :data:`cueing.io.MAX_POSE_TRANSLATION`, 10 m, or an angle beyond pi rad, the bounds of
:func:`cueing.io.read_platform_log`) is no pose but a unit error, a corrupt sample or a diverging
filter: an InputError naming the filter, the sample and the value (scored, it would be written to
a log that ``cueing score`` refuses; an overflow would surface later as a platform error about legs).

``limit=True`` (what a live server must do): every pose goes through the project's
:class:`~cueing.washout.limiter.SafetyLimiter` (the ``limiter`` attribute) before it leaves, so the
platform stays inside its envelope whatever the filter asks; ``WashoutCommand.limited`` says when
it changed a pose (an angle beyond +/-pi it passes on as its equivalent within, unflagged).
``run`` gives the same poses as repeated ``step`` (the limiter's own guarantee).
The team's filter never sees the limited pose (it is open loop, as a black box must be).

Inputs
------
Both wrappers start at rest (the platform at neutral, the filter reset) and follow the classical
washout's conventions for the real-time loop: a sample that is not three finite numbers per vector,
or is beyond the plausible (50 g, 50 rad/s: :func:`~cueing.washout.classical.vehicle_sample`), is
taken as rest (f = (0, 0, -g), no rotation), counted in ``invalid_samples`` and flagged
``valid_input=False``, so the team's filter washes out rather than receiving garbage (``run``
hands such samples of a motion on as rest too). When
``step`` is given no ``angular_acceleration``, it is the backward difference of the angular
velocity (``(w[k] - w[k-1]) / dt``, ``w[-1] = 0`` after a reset): the future sample that
:class:`~cueing.motion.HeadMotion`'s central difference uses is not known in real time. Pass
``motion.angular_acceleration[k]`` to reproduce ``run`` exactly.

Seat: neither wrapper drives a sustained-force seat (``seat = None``; the commands' seat fields
are NaN).

Stream protocol (version 1)
---------------------------
Text over the program's stdin and stdout, one CSV line each way per sample, numbers as decimal
floats (the wrapper writes ``repr``, the shortest string that reads back to the same float)::

    wrapper -> program   # cueing stream 1: dt_s=0.01
    wrapper -> program   time_s,specific_force_x_m_s2,...,angular_acceleration_z_rad_s2
    program -> wrapper   time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad
    wrapper -> program   0.0,0.0,0.0,-9.80665,0.0,0.0,0.0,0.0,0.0,0.0
    program -> wrapper   0.0,0.0,0.0,0.0,0.0,0.0,0.0
    ...                  (one sample line, then one pose line, per step)
    wrapper closes stdin: the program exits with status 0

1. The wrapper starts the program once (``reset()`` restarts it, ``close()`` ends it) and sends a
   comment line with the protocol version and the sample time, then the motion header: the ten
   columns of :data:`cueing.io.ALL_COLUMNS`, in that order, always.
2. The program answers with the pose header, the seven columns of :data:`cueing.io.POSE_COLUMNS`
   in any order, each once.
3. Per step the wrapper sends one sample line and waits for one pose line whose ``time_s`` is the
   sample's time (to :data:`TIME_RTOL` of ``dt``). The program must flush its stdout after every
   line (Python: ``print(..., flush=True)``; C: ``fflush(stdout)``) and read its stdin as it goes,
   or the wrapper times out (``timeout_s`` per step, the sample's writing included).
4. On either side, lines starting with ``#`` and blank lines are comments and are skipped; the
   program's stderr is free-form (kept in a file, its tail quoted in error messages).
5. At the end the wrapper closes the program's stdin and waits up to :data:`CLOSE_GRACE_S` for it
   to exit; then it kills the program's whole process group.

Batch mode
----------
The motion is written in the :mod:`cueing.io` layout (all ten columns) to the program's stdin,
or, when an argument of the command contains ``{input}``, to a temporary file whose path replaces
the placeholder. The program writes a pose CSV (comment lines allowed, then the header of
:data:`cueing.io.POSE_COLUMNS` in any order, then one row per input sample, in order) to its
stdout, or to the temporary file named by an ``{output}`` placeholder. It must exit with status
0 within ``timeout_s``.

Errors
------
:class:`~cueing.errors.InputError`: the command (including a program that cannot be started),
the motion or the filter's output is malformed (wrong shape, non-finite value, wrong header, a
non-numeric cell, a missing or extra row, a time that does not match its input sample, with
``limit=False`` a pose beyond the plausible: see Limiting); messages name the filter, the sample
and its time, or the output line and column.
:class:`~cueing.errors.SolverError`: the external program failed to give an answer (non-zero exit
status, killed, timed out (also by not reading its stdin in stream mode), closed its stdin or stdout
early), or the Python callable raised.
Messages about an external program include the tail of its stderr.

Processes are started with argument lists (never a shell) in their own session, so a timeout or a
``close()`` kills the program and anything it started; every started process is waited for
(no zombies), also on errors, on garbage collection and at interpreter exit (``weakref.finalize``).
POSIX only (stream mode waits on pipes with :func:`select.select`).
"""

from __future__ import annotations

import math
import os
import select
import shlex
import signal
import subprocess
import tempfile
import time
import weakref
from pathlib import Path
from typing import NamedTuple

import numpy as np

from cueing import io as motion_io
from cueing import validation
from cueing.errors import CueingError, InputError, SolverError
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from cueing.washout.classical import WashoutCommand, checked_motion, plausible_motion, vehicle_sample
from cueing.washout.limiter import SafetyLimiter
from cueing.washout.step_clock import StepClock
from platforms import POSE_NAMES, PoseTrajectory, StewartPlatform, load_platform

__all__ = ["CLOSE_GRACE_S", "STREAM_PROTOCOL", "TIME_RTOL", "CallableWashout", "ExternalWashout", "MotionSample"]

#: Version of the stream protocol (the first line the wrapper sends says it).
STREAM_PROTOCOL = 1

#: Tolerance, relative to ``dt``, between a pose row's ``time_s`` and its input sample's time. A
#: program that prints times with 4 to 6 significant decimals passes; a skipped or extra row (off
#: by a whole ``dt``) does not.
TIME_RTOL = 1e-3

#: Seconds a stream program gets to exit after its stdin is closed before it is killed [s].
CLOSE_GRACE_S = 2.0

#: Characters of the program's stderr quoted in error messages (its tail).
STDERR_TAIL_CHARS = 1500

_REST_FORCE = (0.0, 0.0, -STANDARD_GRAVITY)

#: Largest size of each pose component (x, y, z [m], roll, pitch, yaw [rad]) of a raw (unlimited)
#: command: the bounds :func:`cueing.io.read_platform_log` puts on a pose log, so that what is scored
#: can also be written and read back.
_POSE_BOUNDS = (motion_io.MAX_POSE_TRANSLATION,) * 3 + (math.pi,) * 3


class MotionSample(NamedTuple):
    """One sample of vehicle motion, as given to a :class:`CallableWashout` function (read-only).

    Attributes
    ----------
    specific_force : ndarray, shape (3,)
        Vehicle specific force f = a - g at the pilot's head [m/s^2], head axes (x forward, y right,
        z down); (0, 0, -9.80665) sitting still.
    angular_velocity : ndarray, shape (3,)
        Angular velocity [rad/s] about the head axes (roll, pitch, yaw rates).
    angular_acceleration : ndarray, shape (3,)
        Angular acceleration [rad/s^2] (see the module's Inputs section for how ``step`` gets it).

    The arrays are not writeable (``run`` hands out views of the maneuver's read-only arrays).
    """

    specific_force: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray


def _readonly(values) -> np.ndarray:
    a = np.array(values, dtype=float)
    a.setflags(write=False)
    return a


def _describe(value, limit: int = 120) -> str:
    """A short description of what came: the value (shortened) and its type."""
    try:
        text = repr(np.asarray(value).tolist()) if isinstance(value, np.ndarray) else repr(value)
    except Exception:  # noqa: BLE001 - a description must not fail
        text = f"<{type(value).__name__}>"
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return f"{text} ({type(value).__name__})"


def _check_plausible(where: str, i: int, value: float, name: str = "") -> None:
    """InputError when ``value`` [m or rad], component ``i`` of a pose (``name`` in the message, if
    given), is beyond :data:`_POSE_BOUNDS`; ``where`` names the filter and the sample."""
    bound = _POSE_BOUNDS[i]
    if abs(value) > bound:
        size = f"{bound:g} m" if i < 3 else "pi rad"
        unit = "m" if i < 3 else "rad"
        what = f"{name} at most" if name else "at most"
        raise InputError(f"{where}: expected {what} {size} in size (the bound of a pose log, cueing.io; beyond "
                         f"is a unit error, a corrupt sample or a diverging filter), got {value!r} {unit}")


class _BlackBox:
    """What both wrappers share: platform, dt, the input conventions, the limiter, the commands."""

    seat = None

    def __init__(self, platform, dt, limit, real_time=True):
        if not isinstance(platform, StewartPlatform):
            platform = load_platform(platform, "platform")
        self.platform = platform
        self.limit = validation.flag(limit, "limit")
        self.real_time = validation.flag(real_time, "real_time")
        self.dt = validation.command_sample_time(dt)
        self.limiter = SafetyLimiter(platform, self.dt)
        self._clock = StepClock(self.dt, enabled=real_time)
        self.invalid_samples = 0
        self._w_prev = (0.0, 0.0, 0.0)

    def _reset_state(self) -> None:
        self.limiter.reset_counts()  # it keeps the platform's state: a reset mid-motion brakes, never jumps
        self._clock.reset()
        self.invalid_samples = 0
        self._w_prev = (0.0, 0.0, 0.0)

    def _input(self, specific_force, angular_velocity, angular_acceleration):
        """(f, w, alpha, valid) as float tuples; rest when the sample is not finite numbers or is
        beyond the plausible (:func:`~cueing.washout.classical.vehicle_sample`, as for the filters)."""
        sample = vehicle_sample(specific_force, angular_velocity)
        valid = sample is not None
        if valid:
            f, w = sample[:3], sample[3:]
            if angular_acceleration is None:
                p = self._w_prev
                a = ((w[0] - p[0]) / self.dt, (w[1] - p[1]) / self.dt, (w[2] - p[2]) / self.dt)
            else:
                try:
                    ax, ay, az = angular_acceleration
                    a = (float(ax), float(ay), float(az))
                    valid = math.isfinite(sum(a))
                except (TypeError, ValueError, OverflowError):  # 10**400 is an int no float holds
                    valid = False
        if not valid:
            self.invalid_samples += 1
            f, w, a = _REST_FORCE, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        self._w_prev = w
        return f, w, a, valid

    def _check_motion(self, motion) -> HeadMotion:
        """``motion`` checked, with the samples ``step`` would reject as rest (:func:`plausible_motion`)."""
        return plausible_motion(checked_motion(motion, self.dt))

    def _command(self, t: float, pose: np.ndarray, valid: bool) -> WashoutCommand:
        limited = False
        if self.limit:
            pose = self.limiter.step(pose)
            limited = bool(self.limiter.last_limited)
        return WashoutCommand(t=t, pose=pose, seat_load_g=math.nan, seat_lateral_g=math.nan,
                              limited=limited, valid_input=valid)

    def _trajectory(self, motion: HeadMotion, poses: np.ndarray) -> PoseTrajectory:
        self._w_prev = tuple(float(v) for v in motion.angular_velocity[-1])
        if self.limit:
            with self.limiter.from_neutral():  # a whole maneuver starts at neutral, at rest
                poses = self.limiter.run(poses)
        return PoseTrajectory(motion.t, poses)


class CallableWashout(_BlackBox):
    """A Python cueing filter, one call per sample, behind the washout protocol.

    Parameters
    ----------
    function : callable
        ``function(t, sample) -> pose``: ``t`` the sample time [s] (float), ``sample`` a read-only
        :class:`MotionSample` (``specific_force``, ``angular_velocity``, ``angular_acceleration``,
        each (3,)); returns the platform pose ``[x, y, z, roll, pitch, yaw]`` [m, m, m, rad, rad,
        rad] relative to neutral in the base frame, anything that converts to a finite float array
        of shape (6,). It is called once per ``dt``, in order, from rest after every reset. An
        object with ``__call__`` (and optionally ``reset()``) works too.
    platform : StewartPlatform or str
        The platform (or its name / file); default ``"hexapod-1.2m"``.
    dt : float
        Sample time [s] of ``step`` and of the maneuvers given to ``run``, 1e-5 to 0.1 s.
    name : str, optional
        Name used in messages; default the function's ``__name__`` (or its type's name).
    reset : callable or object with ``reset()``, optional
        The object's ``reset()`` (when it has one, even if it is callable itself), else the callable,
        called by :meth:`reset` (hence at the start of every ``run``) to put the team's filter back
        at rest. Default: ``function.reset`` when the function has one, else nothing (then the
        function must be stateless, or ``run`` twice does not give the same answer).
    limit : bool
        False (default, for scoring): the raw poses; True: through the safety limiter (module
        docstring, Limiting).
    real_time : bool
        True (default): :meth:`step` refuses calls that come faster than once per ``dt`` of real
        time (:mod:`cueing.washout.step_clock`); False: stepped offline. :meth:`run` is never checked.

    Raises
    ------
    InputError
        From ``step`` / ``run``: the function returned something that is not a finite (6,) pose,
        or, with ``limit=False``, a pose beyond the plausible (module docstring, Limiting); the
        message names the function, the sample index (0-based, since the last reset) and its
        time, and what came. Also for a bad constructor argument.
    SolverError
        The function raised (chained, with the sample index and time).

    Examples
    --------
    >>> def surge_only(t, sample):
    ...     return [0.1 * sample.specific_force[0], 0, 0, 0, 0, 0]
    >>> washout = CallableWashout(surge_only, "hexapod-1.2m", dt=0.01)
    >>> washout.step(0.0, [1.0, 0, -9.80665], [0, 0, 0]).pose.tolist()
    [0.1, 0.0, 0.0, 0.0, 0.0, 0.0]
    """

    def __init__(self, function, platform="hexapod-1.2m", dt: float = 0.01, name: str | None = None,
                 reset=None, limit: bool = False, *, real_time: bool = True):
        if not callable(function):
            raise InputError(f"function: expected a callable function(t, sample) -> pose, got "
                             f"{type(function).__name__}")
        if reset is None:
            hook = getattr(function, "reset", None)
            reset = hook if callable(hook) else None
        elif callable(getattr(reset, "reset", None)):  # an object with reset() (even if callable itself)
            reset = reset.reset
        elif not callable(reset):
            raise InputError(f"reset: expected a callable or an object with reset(), got "
                             f"{type(reset).__name__}")
        super().__init__(platform, dt, limit, real_time)
        self.function = function
        self.name = name if name is not None else str(
            getattr(function, "__name__", None) or type(function).__name__)
        self._reset_hook = reset
        self._index = 0
        self.reset()

    def __repr__(self) -> str:
        return f"CallableWashout({self.name!r}, dt={self.dt}, limit={self.limit})"

    def reset(self) -> None:
        """Back to rest: the team's reset hook, the limiter at neutral, the sample count to 0."""
        self._reset_state()
        self._index = 0
        if self._reset_hook is not None:
            self._reset_hook()

    def _call(self, t: float, sample: MotionSample) -> np.ndarray:
        k = self._index
        where = f"function {self.name!r}, sample {k} (t = {t!r} s)"
        try:
            out = self.function(t, sample)
        except CueingError:
            raise
        except Exception as exc:
            raise SolverError(f"{where}: expected a pose, got {type(exc).__name__}: {exc}") from exc
        try:
            pose = np.array(out, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise InputError(f"{where}: expected a pose of shape (6,) [x, y, z, roll, pitch, yaw] "
                             f"[m, rad], got {_describe(out)}") from None
        if pose.shape != (6,):
            raise InputError(f"{where}: expected a pose of shape (6,) [x, y, z, roll, pitch, yaw] "
                             f"[m, rad], got shape {pose.shape}: {_describe(out)}")
        if not math.isfinite(pose.sum()):
            bad = [POSE_NAMES[i] for i in np.flatnonzero(~np.isfinite(pose))]
            if bad:  # (a finite pose whose sum overflows is still a pose)
                raise InputError(f"{where}: expected a finite pose, got {pose.tolist()} "
                                 f"(non-finite: {', '.join(bad)})")
        if not self.limit:  # limited, any request is made safe (an angle beyond pi: its equivalent)
            for i, value in enumerate(pose.tolist()):
                _check_plausible(where, i, value, POSE_NAMES[i])
        self._index = k + 1
        return pose

    def step(self, t: float, specific_force, angular_velocity, angular_acceleration=None) -> WashoutCommand:
        """One sample of the real-time loop: the function's pose (limited when ``limit``).

        Parameters
        ----------
        t : float
            Sample time [s], passed to the function.
        specific_force, angular_velocity : array_like, shape (3,)
            Vehicle motion at the pilot's head [m/s^2], [rad/s], head axes.
        angular_acceleration : array_like, shape (3,), optional
            [rad/s^2]; default the backward difference of the angular velocity.

        Raises
        ------
        InputError
            ``t`` not a finite number, or the calls come at twice the filter's rate or faster
            (:class:`~cueing.washout.step_clock.StepClock`); before the sample is taken.
        """
        t = validation.finite(t, "t", "s")
        self._clock.check(t)
        f, w, a, valid = self._input(specific_force, angular_velocity, angular_acceleration)
        pose = self._call(t, MotionSample(_readonly(f), _readonly(w), _readonly(a)))
        return self._command(t, pose, valid)

    def run(self, motion: HeadMotion) -> PoseTrajectory:
        """The platform trajectory for a whole maneuver: reset, then one call per sample."""
        motion = self._check_motion(motion)
        self.reset()
        f, w, a = motion.specific_force, motion.angular_velocity, motion.angular_acceleration
        for array in (f, w, a):
            if array.flags.writeable:  # HeadMotion's arrays are read-only; keep the promise anyway
                raise InputError("motion: expected read-only arrays (a HeadMotion), got a writeable one")
        t = motion.t.tolist()
        poses = np.empty((len(t), 6))
        call = self._call
        for k, tk in enumerate(t):
            poses[k] = call(tk, MotionSample(f[k], w[k], a[k]))
        return self._trajectory(motion, poses)


# ---------------------------------------------------------------------------------- processes

def _wait_unreaped(process: subprocess.Popen, timeout_s: float) -> bool:
    """Wait up to ``timeout_s`` for ``process`` to exit, without reaping it; True when it has exited.

    Not reaping keeps its pid (and so its process group id) from being reused, so the group can
    still be killed safely afterwards (``os.waitid`` with ``WNOWAIT``).
    """
    deadline = time.monotonic() + timeout_s
    delay = 0.0005
    while True:
        if process.returncode is not None:
            return True
        try:
            info = os.waitid(os.P_PID, process.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
        except ChildProcessError:  # reaped by someone else
            return True
        if info is not None:
            return True
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        time.sleep(min(delay, remaining))
        delay = min(2.0 * delay, 0.02)


def _end(process: subprocess.Popen, grace_s: float) -> bool:
    """End ``process``: close its stdin, wait ``grace_s`` for it to exit, SIGKILL its process group
    (it was started in its own session: this also ends anything it started), reap it.

    Returns True when it had exited by itself within ``grace_s``.
    """
    if process.stdin is not None and not process.stdin.closed:
        try:
            process.stdin.close()
        except OSError:  # broken pipe: the program is gone already
            pass
    exited = _wait_unreaped(process, grace_s)
    if process.returncode is None:  # not reaped yet: the group id is still this program's
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except OSError:
            pass
    process.wait()
    return exited


def _terminate(process: subprocess.Popen, grace_s: float, files) -> None:
    """:func:`_end` the process, then close its stdout and ``files``.

    Module-level (no reference to the wrapper) so that ``weakref.finalize`` can run it at garbage
    collection or at interpreter exit.
    """
    try:
        _end(process, grace_s)
    finally:
        for f in (process.stdout, *files):
            try:
                if f is not None:
                    f.close()
            except OSError:
                pass


def _tail(stderr_file) -> str:
    """The last :data:`STDERR_TAIL_CHARS` of the program's stderr, indented, or a note that it is empty."""
    try:
        stderr_file.flush()
        size = stderr_file.seek(0, os.SEEK_END)
        stderr_file.seek(max(0, size - STDERR_TAIL_CHARS))
        text = stderr_file.read().decode("utf-8", errors="replace").strip()
    except (OSError, ValueError):
        return "; its stderr could not be read"
    if not text:
        return "; its stderr is empty"
    prefix = "..." if size > STDERR_TAIL_CHARS else ""
    return "; its stderr ends with:\n    " + (prefix + text).replace("\n", "\n    ")


def _exit_status(code: int) -> str:
    if code < 0:
        try:
            return f"killed by signal {-code} ({signal.Signals(-code).name})"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


class _LineReader:
    """Lines from a pipe with a deadline (select + os.read; no blocking readline)."""

    def __init__(self, fd: int):
        self.fd = fd
        self.buffer = b""
        self.line_number = 0  # 1-based number of the last line returned

    def readline(self, deadline: float) -> str | None:
        """The next line without its newline; None at end of file; TimeoutError past ``deadline``."""
        while True:
            cut = self.buffer.find(b"\n")
            if cut >= 0:
                line, self.buffer = self.buffer[:cut], self.buffer[cut + 1:]
                self.line_number += 1
                return line.decode("utf-8", errors="replace").rstrip("\r")
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError
            ready, _, _ = select.select([self.fd], [], [], remaining)
            if not ready:
                raise TimeoutError
            chunk = os.read(self.fd, 65536)
            if not chunk:
                if self.buffer:  # a last line without its newline
                    line, self.buffer = self.buffer, b""
                    self.line_number += 1
                    return line.decode("utf-8", errors="replace").rstrip("\r")
                return None
            self.buffer += chunk


def _pose_header(where: str, number: int, line: str) -> list[int]:
    """Column index of each of POSE_COLUMNS in a pose header line, or InputError."""
    cells = [c.strip() for c in line.split(",")]
    known = motion_io.POSE_COLUMNS
    motion_io.check_header(where, number, cells, known, required=known)
    return [cells.index(c) for c in known]


def _pose_row(where: str, number: int, line: str, header: list[str], order: list[int], sample: int,
              t: float, bounded: bool) -> list[float]:
    """One pose row (time first, then the pose, in POSE_COLUMNS order), or InputError; ``bounded``:
    also for a pose component beyond :data:`_POSE_BOUNDS`."""
    where = f"{where}, line {number} (the pose for sample {sample}, t = {t!r} s)"
    cells = line.split(",")
    if len(cells) != len(header):
        raise InputError(f"{where}: expected {len(header)} cells (as the header), got "
                         f"{len(cells)}: {line[:120]!r}")
    values = []
    for k in order:
        cell = cells[k].strip()
        try:
            value = float(cell)
        except ValueError:
            value = math.nan
            finite = False
        else:
            finite = math.isfinite(value)
        if not finite:
            raise InputError(f"{where}, column {k + 1} ({header[k]}): expected a finite "
                             f"number, got {cell!r}")
        if bounded and values:  # (values[0] is the time)
            _check_plausible(f"{where}, column {k + 1} ({header[k]})", len(values) - 1, value)
        values.append(value)
    return values


def _check_time(where: str, number: int, got: float, expected: float, sample: int, dt: float) -> None:
    if abs(got - expected) > TIME_RTOL * dt:
        raise InputError(f"{where}, line {number}, column time_s: expected the pose for sample {sample} at "
                         f"t = {expected!r} s, got t = {got!r} s (a missing, extra or reordered row?)")


class ExternalWashout(_BlackBox):
    """An external program's cueing filter behind the washout protocol (batch or stream).

    Parameters
    ----------
    command : str or sequence of str
        The program and its arguments, e.g. ``["./my_filter", "--gain", "0.5"]`` or the string
        ``"./my_filter --gain 0.5"`` (split with :func:`shlex.split`; never run through a shell).
        Batch mode: an argument containing ``{input}`` / ``{output}`` has the placeholder replaced
        by the path of a temporary motion CSV to read / pose CSV to write (else stdin / stdout).
    platform : StewartPlatform or str
        Default ``"hexapod-1.2m"``.
    dt : float
        Sample time [s], 1e-5 to 0.1 s.
    mode : {"batch", "stream"}
        ``"batch"``: one program run per ``run(motion)`` (the protocol's ``step`` is not
        available: it raises InputError). ``"stream"``: one long-running program fed a sample per
        ``step`` (module docstring, Stream protocol); ``run`` feeds it the maneuver through the
        same stream, after a restart.
    timeout_s : float
        Longest wait for the program [s]: for the whole of a batch run; in stream mode for the
        start-up header exchange and for each step (its sample written, its answer read: a program
        that does not read its stdin times out too, once the pipe is full). The program is killed
        past it.
    step_timeout_s : float, optional
        Stream mode: the wait for each step instead (default ``timeout_s``), so that a real-time
        loop (``cueing serve``) gives a slow start-up its time and a step only a few samples'.
    name : str, optional
        Name used in messages; default the command line.
    limit : bool
        False (default, for scoring): the raw poses; True: through the safety limiter.
    real_time : bool
        As :class:`CallableWashout`'s.
    cwd, env : optional
        Working directory and environment of the program (default: this process's).

    Attributes
    ----------
    process : subprocess.Popen or None
        Stream mode: the running program (None before the first step and after ``close()``).
    last_pid : int or None
        Process id of the last program started (batch or stream), for logs and tests.

    Notes
    -----
    Use it as a context manager (``with ExternalWashout(...) as w:``) or call :meth:`close`; a
    stream program left running is also ended when the wrapper is garbage-collected or at exit.
    Every error leaves no process behind: a failed batch run or a failed stream step kills and
    reaps the program (the next ``step`` or ``reset()`` starts a new one).
    """

    def __init__(self, command, platform="hexapod-1.2m", dt: float = 0.01, mode: str = "batch",
                 timeout_s: float = 30.0, name: str | None = None, limit: bool = False, cwd=None, env=None,
                 step_timeout_s: float | None = None, *, real_time: bool = True):
        if isinstance(command, (str, os.PathLike)):
            line = os.fspath(command)
            try:
                args = shlex.split(line)
            except ValueError as exc:  # "No closing quotation", "No escaped character"
                raise InputError(f"command: expected a command line with balanced quotes and no trailing "
                                 f"backslash (split as a POSIX shell would), got {line!r}: {exc}") from None
        else:
            try:
                args = [os.fspath(a) for a in command]
            except TypeError:
                raise InputError(f"command: expected a string or a list of strings, got "
                                 f"{_describe(command)}") from None
        if not args:
            raise InputError("command: expected a program and its arguments, got an empty command")
        if mode not in ("batch", "stream"):
            raise InputError(f"mode: expected 'batch' or 'stream', got {mode!r}")
        if mode == "stream" and any("{input}" in a or "{output}" in a for a in args):
            raise InputError(f"command: expected no {{input}} / {{output}} placeholder in stream mode "
                             f"(the stream is stdin / stdout), got {shlex.join(args)}")
        self.timeout_s = validation.positive(timeout_s, "timeout_s")
        self.step_timeout_s = (self.timeout_s if step_timeout_s is None
                               else validation.positive(step_timeout_s, "step_timeout_s"))
        self._step_budget = "timeout_s" if step_timeout_s is None else "step_timeout_s"  # its name in messages
        super().__init__(platform, dt, limit, real_time)
        self.command = args
        self.mode = mode
        self.name = name if name is not None else shlex.join(args)
        self.cwd = cwd
        self.env = env
        self.process: subprocess.Popen | None = None
        self.last_pid: int | None = None
        self._finalizer = None
        self._reader: _LineReader | None = None
        self._stderr = None
        self._header: list[str] = []
        self._order: list[int] = []
        self._index = 0

    def __repr__(self) -> str:
        return f"ExternalWashout({self.name!r}, mode={self.mode!r}, dt={self.dt}, limit={self.limit})"

    # -------------------------------------------------------------- life cycle

    def __enter__(self) -> "ExternalWashout":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """End the stream program, if one runs (close its stdin, wait, kill, reap). Idempotent."""
        finalizer, self._finalizer = self._finalizer, None
        self.process, self._reader, self._stderr = None, None, None
        if finalizer is not None:
            finalizer()

    def reset(self) -> None:
        """Back to rest; stream mode: restart the program (and exchange the headers)."""
        self._reset_state()
        self._index = 0
        if self.mode == "stream":
            self.close()
            self._start_stream()

    def _popen(self, args, stdin, stdout, stderr) -> subprocess.Popen:
        try:
            process = subprocess.Popen(args, stdin=stdin, stdout=stdout, stderr=stderr, cwd=self.cwd,
                                       env=self.env, start_new_session=True, close_fds=True)
        except OSError as exc:
            raise InputError(f"command: expected a program that can be started, got {self.name!r}: "
                             f"{exc}") from None
        self.last_pid = process.pid
        return process

    def _failure(self, what: str, stderr_file) -> str:
        return f"external program {self.name!r}: {what}{_tail(stderr_file)}"

    # -------------------------------------------------------------- batch

    def _run_batch(self, motion: HeadMotion) -> np.ndarray:
        with tempfile.TemporaryDirectory(prefix="cueing-blackbox-") as folder:
            folder = Path(folder)
            motion_path = motion_io.write_motion(folder / "motion.csv", motion)
            pose_path = folder / "pose.csv"
            uses_input = any("{input}" in a for a in self.command)
            uses_output = any("{output}" in a for a in self.command)
            args = [a.replace("{input}", str(motion_path)).replace("{output}", str(pose_path))
                    for a in self.command]
            with open(motion_path, "rb") as stdin, open(folder / "stdout", "w+b") as stdout, \
                    open(folder / "stderr", "w+b") as stderr:
                process = self._popen(args, subprocess.DEVNULL if uses_input else stdin, stdout, stderr)
                try:
                    exited = _wait_unreaped(process, self.timeout_s)
                finally:  # also on an interrupt: never leave the program (or its children) behind
                    _end(process, 0.0)
                code = process.returncode if exited else None
                if code is None:
                    raise SolverError(self._failure(f"expected an answer within timeout_s = {self.timeout_s:g} s, "
                                                    f"got none (killed it): a slower program needs a larger "
                                                    f"timeout_s (cueing run's and omct's --timeout)", stderr))
                if code != 0:
                    raise SolverError(self._failure(f"expected exit status 0 (batch protocol: the whole motion CSV in, "
                                                    f"starting '# cueing motion log', a pose CSV out; a program for "
                                                    f"the stream protocol fails here), got {_exit_status(code)}",
                                                    stderr))
                if uses_output:
                    where = f"external program {self.name!r}, output file {{output}}"
                    try:
                        text = pose_path.read_text(encoding="utf-8", errors="replace")
                    except FileNotFoundError:
                        raise InputError(self._failure("expected a pose CSV in the {output} file, got no file",
                                                       stderr)) from None
                else:
                    where = f"external program {self.name!r}, stdout"
                    stdout.seek(0)
                    text = stdout.read().decode("utf-8", errors="replace")
                try:
                    return self._parse_batch(where, text, motion)
                except InputError as exc:
                    raise InputError(f"{exc}{_tail(stderr)}") from None

    def _parse_batch(self, where: str, text: str, motion: HeadMotion) -> np.ndarray:
        t = motion.t.tolist()
        n = len(t)
        poses = np.empty((n, 6))
        header = None
        order: list[int] = []
        k = 0
        number = 0
        for number, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            if header is None:
                order = _pose_header(where, number, line)
                header = [c.strip() for c in line.split(",")]
                continue
            if k >= n:
                raise InputError(f"{where}, line {number}: expected {n} pose rows (one per input sample), "
                                 f"got an extra row: {line[:120]!r}")
            row = _pose_row(where, number, line, header, order, k, t[k], not self.limit)
            _check_time(where, number, row[0], t[k], k, self.dt)
            poses[k] = row[1:]
            k += 1
        if header is None:
            raise InputError(f"{where}: expected a pose header line {','.join(motion_io.POSE_COLUMNS)}, "
                             f"got {'no output' if not text.strip() else 'only comments'}")
        if k < n:
            raise InputError(f"{where}, line {number + 1}: expected {n} pose rows (one per input sample), got "
                             f"{k}: the output ends where the row for sample {k} (t = {t[k]!r} s) should be")
        return poses

    # -------------------------------------------------------------- stream

    def _start_stream(self) -> None:
        stderr = tempfile.TemporaryFile(prefix="cueing-blackbox-stderr-")
        try:
            process = self._popen(self.command, subprocess.PIPE, subprocess.PIPE, stderr)
        except BaseException:
            stderr.close()
            raise
        self.process = process
        self._stderr = stderr
        self._finalizer = weakref.finalize(self, _terminate, process, CLOSE_GRACE_S, (stderr,))
        self._reader = _LineReader(process.stdout.fileno())
        # Non-blocking, so that a program that does not read its stdin cannot block a write past the
        # deadline (the flag is on this end of the pipe only: the program's end is not affected).
        os.set_blocking(process.stdin.fileno(), False)
        header = f"# cueing stream {STREAM_PROTOCOL}: dt_s={self.dt!r}\n" + ",".join(motion_io.ALL_COLUMNS) + "\n"
        deadline = time.monotonic() + self.timeout_s
        self._send(header, "the motion header", deadline, "timeout_s")
        number, line = self._receive("the pose header", deadline, "timeout_s")
        try:
            self._order = _pose_header(self._where(), number, line)
        except InputError as exc:
            raise InputError(f"{exc}{self._abort()[1]}") from None
        self._header = [c.strip() for c in line.split(",")]

    def _where(self) -> str:
        return f"external program {self.name!r}, stream stdout"

    def _abort(self, wait_s: float = 0.0) -> tuple[bool, str]:
        """Kill and reap the stream program (after up to ``wait_s`` for it to exit by itself).

        Returns (it had exited by itself, the tail of its stderr read before the file is closed).
        """
        process, stderr = self.process, self._stderr
        exited, tail = False, ""
        if process is not None:
            exited = _end(process, wait_s)
            tail = _tail(stderr)
        self.close()
        return exited, tail

    def _fail(self, what: str) -> SolverError:
        process = self.process
        exited, tail = self._abort(wait_s=0.2)  # a program that is dying: report its exit status
        if exited and process is not None:
            what += f" ({_exit_status(process.returncode)})"
        return SolverError(f"external program {self.name!r}: {what}{tail}")

    def _send(self, text: str, what: str, deadline: float, budget: str) -> None:
        """Write ``text`` to the program's (non-blocking) stdin by ``deadline`` (time.monotonic) [s]."""
        data = text.encode("utf-8")
        fd = self.process.stdin.fileno()  # os.write: the buffered file object would hide partial writes
        while True:
            try:
                data = data[os.write(fd, data):]
            except BlockingIOError:  # the pipe is full
                pass
            except OSError:  # EPIPE: the program closed its stdin or exited
                raise self._fail(f"expected it to read {what} on its stdin, got its stdin closed") from None
            if not data:
                return
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not select.select([], [fd], [], remaining)[1]:
                raise self._fail(f"expected it to read {what} on its stdin within {budget} = {getattr(self, budget):g} s, "
                                 f"got none (killed it; its stdin pipe stayed full: it does not read it)") from None

    def _receive(self, what: str, deadline: float, budget: str) -> tuple[int, str]:
        while True:
            try:
                line = self._reader.readline(deadline)
            except TimeoutError:
                raise self._fail(f"expected {what} on its stdout within {budget} = {getattr(self, budget):g} s, "
                                 f"got none (killed it)") from None
            if line is None:
                raise self._fail(f"expected {what} on its stdout, got the end of its output") from None
            stripped = line.strip()
            if stripped and not stripped.startswith("#"):
                return self._reader.line_number, stripped

    def _stream_step(self, t: float, f, w, a) -> np.ndarray:
        if self.process is None:
            self._start_stream()
        k = self._index
        deadline = time.monotonic() + self.step_timeout_s  # one for the step: its sample out, its pose in
        sample = ",".join(map(repr, (t, *f, *w, *a))) + "\n"
        self._send(sample, f"sample {k} (t = {t!r} s)", deadline, self._step_budget)
        number, line = self._receive(f"the pose for sample {k} (t = {t!r} s)", deadline, self._step_budget)
        try:
            row = _pose_row(self._where(), number, line, self._header, self._order, k, t, not self.limit)
            _check_time(self._where(), number, row[0], t, k, self.dt)
        except InputError as exc:
            raise InputError(f"{exc}{self._abort()[1]}") from None
        self._index = k + 1
        return np.array(row[1:])

    # -------------------------------------------------------------- protocol

    def step(self, t: float, specific_force, angular_velocity, angular_acceleration=None) -> WashoutCommand:
        """One sample of the real-time loop (stream mode; starts the program on the first call).

        Parameters as :meth:`CallableWashout.step`. An error (timeout, bad answer, exit) kills the
        program; the next call starts a new one, from rest.
        """
        if self.mode != "stream":
            raise InputError(f"step: expected mode='stream' for the real-time loop, got mode={self.mode!r} "
                             f"(batch mode runs whole maneuvers with run())")
        t = validation.finite(t, "t", "s")
        if self.process is None:  # the first step, or after close() or an error: a new program, from rest
            self._reset_state()
            self._index = 0
        self._clock.check(t)
        f, w, a, valid = self._input(specific_force, angular_velocity, angular_acceleration)
        return self._command(t, self._stream_step(t, f, w, a), valid)

    def run(self, motion: HeadMotion) -> PoseTrajectory:
        """The platform trajectory for a whole maneuver (batch: one program run; stream: restart, stream)."""
        motion = self._check_motion(motion)
        if self.mode == "batch":
            self._reset_state()
            poses = self._run_batch(motion)
        else:
            self.reset()
            f, w, a = (x.tolist() for x in (motion.specific_force, motion.angular_velocity,
                                            motion.angular_acceleration))
            t = motion.t.tolist()
            poses = np.empty((len(t), 6))
            for k, tk in enumerate(t):
                poses[k] = self._stream_step(tk, f[k], w[k], a[k])
        return self._trajectory(motion, poses)
