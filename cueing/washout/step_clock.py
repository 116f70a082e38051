"""The check that a filter's ``step`` is not called faster than once per ``dt`` of real time.

A washout's ``step(t, ...)`` advances its state by its ``dt`` per call and reports ``t`` back,
and its safety limiter keeps each command within the legs' speed and acceleration limits *for
that dt*. A simulator loop that calls it faster plays those commands faster than they were limited
for: a 1-kHz loop stepping a dt = 0.01 s filter asks the legs for ten times their speed limit and a
hundred times their acceleration limit, and no single command shows it.

:class:`StepClock` keeps the real (monotonic) times of the last :data:`WINDOW` + 1 calls and
refuses a call when, over the last ``n`` calls, they came less than ``ratio * dt`` apart on average,
for ``(n, ratio)`` in :data:`JUDGED`: 10 calls at 0.2 dt (a loop five times too fast or more is
refused at its 11th call) and 50 calls at 0.5 dt (twice too fast).

Real time, not the time stamps: the stamps cannot tell a fast loop from a slow one. A loop that
counts its own stamps (``t += dt``, the commonest way to write it) passed at any speed; one whose
stamps are held between a simulator's frames, stand still (``t = 0``) or jump (whole seconds)
passed too; and one whose simulator runs in slow motion was refused. What passes: jitter (a call
off by up to 2 dt either way moves a mean over 10 calls by at most 0.4 dt, over 50 by 0.08 dt),
hiccups, pauses, and late calls (a slow loop, the server's skipped steps: the commands then move
slower than their limits).

So a filter stepped offline, faster than real time (a recorded run, a batch study, a test), is
refused too: its ``run`` is not checked, and a filter made with ``real_time=False`` does not check
its ``step`` (there is no platform to protect). Not caught: a loop between one and two times the
filter's rate (a 144-Hz frame loop stepping a dt = 0.01 s filter moves the platform 1.44 times
faster than its limits), its first 10 calls, and commands a loop holds and sends in bursts.
"""

from __future__ import annotations

import time

from cueing.errors import InputError

#: Most calls over which the rate is judged.
WINDOW = 50
#: Least mean interval between calls, as a fraction of the filter's dt (half: a loop at twice the
#: filter's rate or faster is refused, jitter never is), over :data:`WINDOW` calls.
MIN_ADVANCE_RATIO = 0.5
#: Calls of the first, shorter judgement, and its line [fraction of dt]: a loop five times too fast
#: or more is refused at its 11th call, not its 51st (the legs at 10x their speed limit for 50 ms).
EARLY_CALLS = 10
EARLY_RATIO = 0.2
#: (calls, least mean interval per call as a fraction of dt) of each judgement.
JUDGED = ((EARLY_CALLS, EARLY_RATIO), (WINDOW, MIN_ADVANCE_RATIO))

#: The real clock of the calls [s] (monotonic), read when a StepClock is made without one.
_CLOCK = time.perf_counter


class StepClock:
    """When a filter's ``step`` was called, and the check of the rate.

    Parameters
    ----------
    dt : float
        The filter's sample time [s] (validated by the filter).
    clock : callable, optional
        The real time of a call [s], monotonic; default :func:`time.perf_counter`.
    enabled : bool
        False: :meth:`check` takes every call (a filter made with ``real_time=False``).

    Examples
    --------
    >>> calls = iter(0.01 * k for k in range(1000))   # a loop once per dt of real time
    >>> clock = StepClock(0.01, clock=lambda: next(calls))
    >>> for k in range(200):
    ...     clock.check(k * 0.01)
    >>> fast = iter(0.001 * k for k in range(1000))   # ten times too fast, whatever its stamps say
    >>> clock = StepClock(0.01, clock=lambda: next(fast))
    >>> try:
    ...     for k in range(200):
    ...         clock.check(k * 0.01)
    ... except InputError as error:
    ...     print(str(error)[:63])
    t: the last 10 calls came 0.001 s apart on average in real time
    """

    def __init__(self, dt: float, clock=None, enabled: bool = True):
        self.dt = dt
        self.enabled = enabled
        self._now = _CLOCK if clock is None else clock
        self._lines = tuple((n, ratio * dt * n) for n, ratio in JUDGED)
        self.reset()

    def reset(self) -> None:
        """Forget the calls (a filter's reset: a new session may start at any time)."""
        self._times = [0.0] * (WINDOW + 1)  # a ring: real time of call k at k % (WINDOW + 1)
        self._calls = 0

    def check(self, t: float) -> None:
        """Take one call, stamped ``t`` [s] (reported in the message), before the filter takes its sample.

        Raises
        ------
        InputError
            Over the last ``n`` calls, they came less than ``ratio * dt`` apart on average in real
            time, for a ``(n, ratio)`` of :data:`JUDGED`. The call is kept, so the calls that follow
            at the same rate are refused too.
        """
        if not self.enabled:
            return
        now = self._now()
        k = self._calls
        size = WINDOW + 1
        self._times[k % size] = now
        self._calls = k + 1
        for n, least in self._lines:
            if k < n:
                return
            elapsed = now - self._times[(k - n) % size]
            if elapsed < least:
                apart = elapsed / n
                raise InputError(
                    f"t: the last {n} calls came {apart:.3g} s apart on average in real time, under "
                    f"{least / n / self.dt:g} of the filter's dt = {self.dt:.6g} s (this call's t = {t!r} s). Each "
                    f"call is one {self.dt:.6g}-s step, so commands called {self.dt / max(apart, 1e-9):.3g} times "
                    f"faster would move the platform faster than its limits allow: call step once per dt (or make "
                    f"the filter with the dt of the loop). Offline, with no platform: run(motion), or make the "
                    f"filter with real_time=False")
