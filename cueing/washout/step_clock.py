"""The check that a filter's ``step`` is not called faster than once per ``dt`` in real time.

A washout's ``step(t, ...)`` advances its state by its ``dt`` per call and reports ``t`` back,
and its safety limiter keeps each command within the legs' speed and acceleration limits *for
that dt*. A simulator loop that calls it faster plays those commands faster than they were limited
for: a 1-kHz loop stepping a dt = 0.01 s filter asks the legs for ten times their speed limit and a
hundred times their acceleration limit, and no single command shows it.

:class:`StepClock` keeps the last :data:`WINDOW` + 1 time stamps and the real (monotonic) times of
the calls, and refuses a call when, over the last ``n`` calls, **both** advanced by less than
``ratio * dt`` a call on average, for ``(n, ratio)`` in :data:`JUDGED`: 10 calls at 0.2 dt (a loop
five times too fast or more is refused at its 11th call) and 50 calls at 0.5 dt (twice too fast).
Both, because each alone refuses what is no hazard:

- the stamps alone refused a simulator in slow motion (its own time runs slower than real time)
  and passed a fast loop whose stamps are held between the simulator's frames: a 1-kHz loop
  stamped with a 30-Hz frame time (each stamp held 33 calls, once taken for a pause) moved the
  legs at ten times their speed limit;
- real time alone refuses a recorded run stepped through faster than real time (no platform
  moves; its stamps advance by dt a call).

What passes: jitter (a stamp off by up to 2 dt either way moves a mean over 10 calls by at most
0.4 dt, over 50 by 0.08 dt), repeated stamps, hiccups and pauses of a loop that keeps real time,
and stamps that do not advance at all (``t = 0`` on every call: no rate to judge) or go back (a
simulator time reset: that window is not judged). A late call (a slow loop, the server's skipped
steps) is no hazard: the commands then move slower than their limits.

Not caught: a loop between one and two times the filter's rate (a 144-Hz frame loop stepping a
dt = 0.01 s filter moves the platform 1.44 times faster than its limits), its first 10 calls, and
stamps that stand still while the calls come fast.
"""

from __future__ import annotations

import time

from cueing.errors import InputError

#: Most calls over which the advance is judged.
WINDOW = 50
#: Least mean advance per call, as a fraction of the filter's dt (half: a loop at twice the
#: filter's rate or faster is refused, jitter never is), over :data:`WINDOW` calls.
MIN_ADVANCE_RATIO = 0.5
#: Calls of the first, shorter judgement, and its line [fraction of dt]: a loop five times too fast
#: or more is refused at its 11th call, not its 51st (the legs at 10x their speed limit for 50 ms).
EARLY_CALLS = 10
EARLY_RATIO = 0.2
#: (calls, least mean advance per call as a fraction of dt) of each judgement.
JUDGED = ((EARLY_CALLS, EARLY_RATIO), (WINDOW, MIN_ADVANCE_RATIO))

#: The real clock of the calls [s] (monotonic; a test gives its own).
_CLOCK = time.perf_counter


class StepClock:
    """The last time stamps a filter's ``step`` was given, when it was called, and the check of their rate.

    Parameters
    ----------
    dt : float
        The filter's sample time [s] (validated by the filter).
    clock : callable, optional
        The real time of a call [s], monotonic; default :func:`time.perf_counter`.

    Examples
    --------
    >>> clock = StepClock(0.01)
    >>> for k in range(200):
    ...     clock.check(k * 0.01)  # stamps once per dt, called as fast as Python goes: passes
    >>> clock.reset()
    >>> try:
    ...     for k in range(200):
    ...         clock.check(k * 0.001)
    ... except InputError as error:
    ...     print(str(error)[:64])
    t: the last 10 calls advanced t by 0.001 s a call on average, un
    """

    def __init__(self, dt: float, clock=None):
        self.dt = dt
        self._now = _CLOCK if clock is None else clock
        self._lines = tuple((n, ratio * dt * n) for n, ratio in JUDGED)
        self.reset()

    def reset(self) -> None:
        """Forget the calls (a filter's reset: a new session may start at any time)."""
        self._stamps = [0.0] * (WINDOW + 1)  # rings: stamp and real time of call k at k % (WINDOW + 1)
        self._times = [0.0] * (WINDOW + 1)
        self._calls = 0

    def check(self, t: float) -> None:
        """Take the stamp ``t`` [s] of one call (a finite float), before the filter takes its sample.

        Raises
        ------
        InputError
            Over the last ``n`` calls, both the stamps and the real time advanced by less than
            ``ratio * dt`` a call on average (the stamps by more than nothing), for a ``(n, ratio)``
            of :data:`JUDGED`. The call is kept, so the calls that follow at the same rate are
            refused too.
        """
        now = self._now()
        k = self._calls
        size = WINDOW + 1
        self._stamps[k % size] = t
        self._times[k % size] = now
        self._calls = k + 1
        for n, least in self._lines:
            if k < n:
                return
            j = (k - n) % size
            advanced = t - self._stamps[j]
            if 0.0 < advanced < least and now - self._times[j] < least:
                per_call, real = advanced / n, (now - self._times[j]) / n
                raise InputError(
                    f"t: the last {n} calls advanced t by {per_call:.3g} s a call on average, under "
                    f"{least / n / self.dt:g} of the filter's dt = {self.dt:.6g} s, and came {real:.3g} s apart "
                    f"in real time. Each call is one {self.dt:.6g}-s step, so commands called "
                    f"{self.dt / max(per_call, real):.3g} times faster would move the platform faster than its "
                    f"limits allow: call step once per dt (or make the filter with dt={max(per_call, real):.3g})")
