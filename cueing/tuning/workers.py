"""What each worker process of a tune does first: leave Ctrl-C to the parent, and end with it.

A worker ignores SIGINT: the parent handles Ctrl-C (it saves a checkpoint, or keeps the optima
solved so far) and stops its pool. On Linux a worker also asks the kernel for a SIGTERM when its
parent dies (``prctl(PR_SET_PDEATHSIG)``): the workers of a tune killed with SIGKILL (or by the
out-of-memory killer) ran on through their current task, an optimum's solve of minutes, before
they found the pool's pipe closed.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

#: prctl(2)'s option number for the parent-death signal (linux/prctl.h).
PR_SET_PDEATHSIG = 1


def start_worker(parent_pid: int) -> None:
    """Set up a pool's worker process (call first in its initializer).

    Parameters
    ----------
    parent_pid : int
        The process that made the pool (``os.getpid()`` there): if it is no longer this worker's
        parent, it died before the request took hold, and the worker exits at once.
    """
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # pragma: no cover - not the main thread
        pass
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl: the pipe's end still stops it
            pass
    if os.getppid() != parent_pid:
        os._exit(1)
