"""The check that a filter's ``step`` is called once per ``dt``, read from the time stamps it is given.

A washout's ``step(t, ...)`` advances its state by its ``dt`` per call and reports ``t`` back,
and its safety limiter keeps each command within the legs' speed and acceleration limits *for
that dt*. A simulator loop that calls it faster plays those commands faster than they were limited
for: a 1-kHz loop stepping a dt = 0.01 s filter asks the legs for ten times their speed limit and a
hundred times their acceleration limit, and no single command shows it.

The time stamps show it. :class:`StepClock` keeps the last :data:`WINDOW` + 1 of them, and the
stamps must advance by at least :data:`MIN_ADVANCE_RATIO` dt a call on average over those
:data:`WINDOW` calls. That is meant to catch a loop that runs too fast, and only that:

- jitter passes: a stamp off by up to 2 dt either way moves a mean over 50 calls by at most 0.08 dt;
- a stamp repeated (a simulator frame sent twice, a clock coarser than the loop) counts as a call
  that did not advance: a 1-kHz loop on a 2-ms or a 15.6-ms clock is refused all the same;
- a pause (the stamp held for :data:`PAUSE_CALLS` calls or more: a paused simulator, ``t = 0`` on
  every call) carries no rate: the window starts again after it. A shorter hold is a hiccup that
  leaves the mean at 0.6 dt or more;
- a stamp that goes back (a simulator time reset) leaves a window whose advance is not positive:
  not judged until the window has passed it;
- a late stamp (a slow loop, the server's skipped steps) is no hazard: the commands then move
  slower than their limits.

Not caught: a loop between one and two times the filter's rate (a 144-Hz frame loop stepping a
dt = 0.01 s filter moves the platform 1.44 times faster than its limits), and stamps in a unit or a
time that does not advance with the calls. A simulator whose own time runs slower than real time
(a slow-motion replay) is refused when its stamps are its own time: give it wall-clock time as
``t`` (``step`` only reports it back).
"""

from __future__ import annotations

from cueing.errors import InputError

#: Calls over which the mean advance of the stamps is judged.
WINDOW = 50
#: Least mean advance per call over :data:`WINDOW` calls, as a fraction of the filter's dt: half, so
#: a loop at twice the filter's rate or faster is refused and jitter never is.
MIN_ADVANCE_RATIO = 0.5
#: A stamp held this many calls or more is a pause: the window starts again after it (a hold of
#: 15 calls, a 15.6-ms clock in a 1-kHz loop, is not a pause).
PAUSE_CALLS = 20


class StepClock:
    """The last time stamps a filter's ``step`` was given, and the check of their rate.

    Parameters
    ----------
    dt : float
        The filter's sample time [s] (validated by the filter).

    Examples
    --------
    >>> clock = StepClock(0.01)
    >>> for k in range(200):
    ...     clock.check(k * 0.01)  # once per dt: passes
    >>> clock.reset()
    >>> try:
    ...     for k in range(200):
    ...         clock.check(k * 0.001)
    ... except InputError as error:
    ...     print(str(error)[:64])
    t: the last 50 calls advanced t by 0.001 s a call on average, un
    """

    def __init__(self, dt: float):
        self.dt = dt
        self._least_advance = MIN_ADVANCE_RATIO * dt * WINDOW
        self.reset()

    def reset(self) -> None:
        """Forget the stamps (a filter's reset: a new session may start at any time)."""
        self._stamps = [0.0] * (WINDOW + 1)  # a ring: stamp of call k at k % (WINDOW + 1)
        self._calls = 0
        self._held = 0  # calls since the stamp last changed
        self._in_window = 0  # stamps since the window (re)started

    def check(self, t: float) -> None:
        """Take the stamp ``t`` [s] of one call (a finite float), before the filter takes its sample.

        Raises
        ------
        InputError
            The stamps advanced by less than :data:`MIN_ADVANCE_RATIO` dt a call on average over
            the last :data:`WINDOW` calls (and by more than nothing). The stamp is kept, so the
            calls that follow at the same rate are refused too.
        """
        k = self._calls
        size = WINDOW + 1
        self._held = self._held + 1 if k and t == self._stamps[(k - 1) % size] else 0
        if self._held >= PAUSE_CALLS:
            self._in_window = 0  # a pause: the window starts again at the held stamp
        self._stamps[k % size] = t
        self._calls = k + 1
        self._in_window += 1
        if self._in_window > WINDOW:
            advanced = t - self._stamps[(k - WINDOW) % size]
            if 0.0 < advanced < self._least_advance:
                per_call = advanced / WINDOW
                raise InputError(
                    f"t: the last {WINDOW} calls advanced t by {per_call:.3g} s a call on average, under half "
                    f"the filter's dt = {self.dt:.6g} s. Each call is one {self.dt:.6g}-s step, so commands "
                    f"called {self.dt / per_call:.3g} times faster would move the platform faster than its "
                    f"limits allow: call step once per dt (or make the filter with dt={per_call:.3g}). Give t "
                    f"in seconds of real time (a simulator's own time in slow motion runs slower)")
