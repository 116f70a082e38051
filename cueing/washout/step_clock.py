"""The check that a filter's ``step`` is called once per ``dt``, read from the time stamps it is given.

A washout's ``step(t, ...)`` advances its state by its ``dt`` per call and reports ``t`` back,
and its safety limiter keeps each command within the legs' speed and acceleration limits *for
that dt*. A simulator loop that calls it faster plays those commands faster than they were limited
for: a 1-kHz loop stepping a dt = 0.01 s filter asks the legs for ten times their speed limit and a
hundred times their acceleration limit, and no single command shows it.

The time stamps show it. :class:`StepClock` keeps the last :data:`WINDOW` + 1 of them; once they
have risen at every one of the last :data:`WINDOW` calls, their mean advance must be at least
:data:`MIN_ADVANCE_RATIO` dt. That is meant to catch a loop that runs too fast, and only that:

- jitter passes: one late and one early stamp change a mean over ten calls by at most a fifth of
  their spread (a stamp off by up to 2 dt either way leaves the mean at 0.6 dt or more);
- a constant, repeated or backwards stamp (a paused simulator, ``t = 0`` on every call, a
  simulator time reset) breaks the run of rising stamps: no information, no check;
- a late stamp (a slow loop, the server's skipped steps) is no hazard: the commands then move
  slower than their limits.

A stamp in the wrong unit (minutes, or a loop counter of 1 per call with another dt) also trips
the check. The message says both.
"""

from __future__ import annotations

from cueing.errors import InputError

#: Calls of rising time stamps over which the mean advance is judged.
WINDOW = 10
#: Least mean advance per call over :data:`WINDOW` rising stamps, as a fraction of the filter's dt:
#: half, so a loop at twice the filter's rate or faster is refused and jitter never is.
MIN_ADVANCE_RATIO = 0.5


class StepClock:
    """The last time stamps a filter's ``step`` was given, and the check of their rate.

    Parameters
    ----------
    dt : float
        The filter's sample time [s] (validated by the filter).

    Examples
    --------
    >>> clock = StepClock(0.01)
    >>> for k in range(20):
    ...     clock.check(k * 0.01)  # once per dt: passes
    >>> clock.reset()
    >>> try:
    ...     for k in range(20):
    ...         clock.check(k * 0.001)
    ... except InputError as error:
    ...     print(str(error)[:64])
    t: the last 10 calls advanced t by 0.001 s a call on average, un
    """

    def __init__(self, dt: float):
        self.dt = dt
        self._least_advance = MIN_ADVANCE_RATIO * dt * WINDOW
        self.reset()

    def reset(self) -> None:
        """Forget the stamps (a filter's reset: a new session may start at any time)."""
        self._stamps = [0.0] * (WINDOW + 1)  # a ring: stamp of call k at k % (WINDOW + 1)
        self._calls = 0
        self._rising = 0  # consecutive calls whose stamp rose

    def check(self, t: float) -> None:
        """Take the stamp ``t`` [s] of one call (a finite float), before the filter takes its sample.

        Raises
        ------
        InputError
            The last :data:`WINDOW` stamps, all rising, advanced by less than
            :data:`MIN_ADVANCE_RATIO` dt a call on average. The stamp is kept, so the calls that
            follow at the same rate are refused too.
        """
        k = self._calls
        size = WINDOW + 1
        if k and t > self._stamps[(k - 1) % size]:
            self._rising += 1
        else:
            self._rising = 0
        self._stamps[k % size] = t
        self._calls = k + 1
        if self._rising >= WINDOW:
            advanced = t - self._stamps[(k - WINDOW) % size]
            if advanced < self._least_advance:
                per_call = advanced / WINDOW
                raise InputError(
                    f"t: the last {WINDOW} calls advanced t by {per_call:.3g} s a call on average, under half "
                    f"the filter's dt = {self.dt:.6g} s. Each call is one {self.dt:.6g}-s step, so commands "
                    f"called {self.dt / per_call:.3g} times faster would move the platform faster than its "
                    f"limits allow: call step once per dt (or make the filter with dt={per_call:.3g}), and "
                    f"give t in seconds")
