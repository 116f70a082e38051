"""Where candidates are scored: in this process, a local process pool, or a Dask cluster.

A backend is built once per tune with the :class:`~cueing.tuning.objective.Context` and maps
parameter vectors to :class:`~cueing.tuning.objective.Record` objects, in order:

- :class:`SerialBackend` (``workers=1``): in this process; what the tests use for exactness.
- :class:`ProcessBackend` (default, ``workers=None`` = every core): a
  ``concurrent.futures.ProcessPoolExecutor`` whose initializer receives the context once per
  worker; a task is one parameter vector (a few hundred bytes). Workers ignore SIGINT, so Ctrl-C
  reaches only the parent, which checkpoints and shuts the pool down.
- :class:`DaskBackend` (``scheduler="tcp://host:port"`` or a ``distributed.Client``): the context
  is scattered to every worker once (``broadcast=True``) and each task refers to it. Dask is an
  optional extra (``pip install cueing[dask]``).

A candidate's score does not depend on where it ran, so the three give the same tune for the same
seed.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os

from cueing.errors import InputError
from cueing.tuning import objective
from cueing.tuning.objective import Context, Record


class SerialBackend:
    name = "serial"
    workers = 1

    def __init__(self, ctx: Context):
        self.ctx = ctx

    def map(self, xs) -> list[Record]:
        return [objective.score(self.ctx, x) for x in xs]

    def close(self, cancel: bool = False) -> None:
        pass


class ProcessBackend:
    name = "process pool"

    def __init__(self, ctx: Context, workers: int):
        self.workers = workers
        # fork where the platform has it (cheap: the parent's imports are inherited); spawn elsewhere.
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        self._pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=workers, mp_context=multiprocessing.get_context(method),
            initializer=objective._init_worker, initargs=(ctx, os.getpid()))

    def map(self, xs) -> list[Record]:
        xs = [list(map(float, x)) for x in xs]
        return [Record.from_dict(d) for d in self._pool.map(objective._score_in_worker, xs)]

    def close(self, cancel: bool = False) -> None:
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


class DaskBackend:
    name = "dask"

    def __init__(self, ctx: Context, scheduler):
        try:
            from distributed import Client
        except ImportError:
            raise InputError("scheduler: the Dask backend needs the optional extra: pip install 'cueing[dask]'") from None
        self._own = not isinstance(scheduler, Client)
        if self._own:
            try:
                self.client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError) as error:  # ValueError: no port, a bad address
                raise InputError(f"scheduler: could not reach the Dask scheduler at {scheduler!r} ({error})") from None
        else:
            self.client = scheduler
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))
        self._ctx = self.client.scatter(ctx, broadcast=True, hash=False)

    def map(self, xs) -> list[Record]:
        xs = [list(map(float, x)) for x in xs]
        futures = self.client.map(objective._score_with, xs, ctx=self._ctx, pure=False)
        try:
            return [Record.from_dict(d) for d in self.client.gather(futures)]
        except BaseException:
            self.client.cancel(futures)
            raise

    def close(self, cancel: bool = False) -> None:
        try:
            self.client.cancel(self._ctx)
        except Exception:  # pragma: no cover - cluster already gone
            pass
        if self._own:
            self.client.close()


#: Local worker processes per usable core at most: more only share the cores (the scoring is CPU
#: bound), at about 100 MB each, and a pool forks all of its workers at its start (100000 asked
#: for forked thousands before the first candidate, and loaded a 2-core machine for minutes).
MAX_WORKERS_PER_CORE = 4


def worker_count(workers: int | None) -> int:
    """The local worker processes for ``workers`` (None: every usable core), checked: a whole
    number from 1 to :data:`MAX_WORKERS_PER_CORE` per usable core."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if workers is None:
        return cores
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InputError(f"workers: expected a positive whole number of processes, got {workers!r}")
    if workers > MAX_WORKERS_PER_CORE * cores:
        raise InputError(f"workers: expected at most {MAX_WORKERS_PER_CORE * cores} local processes "
                         f"({MAX_WORKERS_PER_CORE} per usable core, {cores} here: more only share them), got "
                         f"{workers!r}; for more machines, a Dask scheduler")
    return workers


def make_backend(ctx: Context, workers: int | None = None, scheduler=None):
    """The backend for ``workers`` (:func:`worker_count`; 1: serial) or a Dask ``scheduler``."""
    if scheduler is not None:
        return DaskBackend(ctx, scheduler)
    workers = worker_count(workers)
    if workers == 1:
        return SerialBackend(ctx)
    return ProcessBackend(ctx, workers)
