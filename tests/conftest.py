"""The suite steps filters offline, far faster than real time, as a batch study would. So for the
step clock (:mod:`cueing.washout.step_clock`) real time advances 10 s a call here: no test's loop
is taken for a live one moving a platform too fast. ``tests/test_step_clock.py`` gives its loops
their own clocks, and runs the server on the real one (subprocesses, e.g. the CLI's, run on it too)."""

import itertools

from cueing.washout import step_clock

_CALLS = itertools.count()


def slow_clock() -> float:
    """10 s later at every call [s] (a function of this module: a filter holding it pickles)."""
    return 10.0 * next(_CALLS)


step_clock._CLOCK = slow_clock
