"""Tuning: washout parameters optimised against the perception error, inside the platform's envelope.

::

    from cueing.tuning import tune, write_report
    result = tune()                        # the default: hexapod-1.2m, the built-in library
    print(result.table())
    result.save("cueing-tune")             # params.toml + result.json
    write_report(result, "cueing-tune")    # report.md with plots

The problem (issue 6): minimise the mean normalised perception error over the tuning maneuvers
(:mod:`cueing.tuning.objective`) over named, bounded washout parameters
(:mod:`cueing.tuning.space`), subject to no envelope violation on any maneuver *before* the
safety limiter, with a margin, and the tilt rate below the rotation threshold (by construction:
the tilt rate limit's upper bound is the pilot's canal threshold). Feasibility-first differential
evolution, then a bounded polish (:mod:`cueing.tuning.search`), scored in a local process pool or
on a Dask cluster (:mod:`cueing.tuning.backends`), checkpointed after every generation.

``tune(filter="mpc")`` (``cueing tune --filter mpc``) tunes the MPC washout's weights the same way
(log-scaled, a small default budget: an MPC candidate costs about 200 classical ones).
"""

from cueing.tuning.driver import (DEFAULT_BUDGET, DEFAULT_FREE, DEFAULT_HELD_OUT, DEFAULT_POPSIZE, DEFAULT_TUNING,
                                  MPC_DEFAULT_BUDGET, MPC_DEFAULT_POPSIZE, tune)
from cueing.tuning.objective import DEFAULT_MARGIN, Context, Record, rank_key
from cueing.tuning.report import write_report
from cueing.tuning.result import TuneResult
from cueing.tuning.search import TuningInterrupted
from cueing.tuning.space import MPC_NAMES, NAMES, ParameterSpace

__all__ = ["DEFAULT_BUDGET", "DEFAULT_FREE", "DEFAULT_HELD_OUT", "DEFAULT_MARGIN", "DEFAULT_POPSIZE",
           "DEFAULT_TUNING", "MPC_DEFAULT_BUDGET", "MPC_DEFAULT_POPSIZE", "MPC_NAMES", "NAMES", "Context", "ParameterSpace", "Record", "TuneResult", "TuningInterrupted",
           "rank_key", "tune", "write_report"]
