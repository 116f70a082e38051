"""``cueing serve``: the command-line face of :class:`cueing.server.MotionServer`.

Wiring (in ``cueing/cli.py``)::

    from cueing.server.cli import add_serve_arguments, serve_command
    serve = sub.add_parser("serve", help="real-time motion server: simulator telemetry in, platform commands out (UDP)")
    add_serve_arguments(serve)
    serve.set_defaults(run=serve_command)
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
from pathlib import Path

from cueing.errors import InputError


#: Fields of :class:`~cueing.server.server.ServerConfig` (and argument names of what it calls) -> the
#: options of ``cueing serve`` (see :func:`cueing.cli.naming_options`).
SERVE_OPTIONS = {"input": "--input", "output": "--output", "format": "--format", "filter": "--filter",
                 "command": "--filter",
                 "params": "--params", "platform": "--platform", "name_or_path": "--platform",
                 "filter_rate_hz": "--filter-rate", "output_rate_hz": "--rate", "loss_timeout_s": "--loss-timeout",
                 "ramp_s": "--ramp", "fade_s": "--fade", "allow": "--allow", "log_dir": "--log",
                 "log": "--log"}


def _filter_name(text: str) -> str:
    """``--filter``'s value: classical, mpc or external:COMMAND (argparse reports a ValueError)."""
    if text in ("classical", "mpc") or (text.startswith("external:") and text[len("external:"):].strip()):
        return text
    raise ValueError(text)


_filter_name.__name__ = "classical, mpc or external:COMMAND"  # argparse names the type in its message


def add_serve_arguments(parser) -> None:
    """The options of ``cueing serve`` on an argparse (sub)parser."""
    parser.add_argument("--input", default="fg-native://127.0.0.1:5502",
                        help="telemetry URL: fg-native://HOST:PORT (FlightGear/JSBSim native-fdm v24), "
                             "xplane://HOST:PORT[?subscribe=XHOST:49000&rate=50&version=12] (DATA rows or RREF; version 11 "
                             "for X-Plane 10 and 11), or "
                             "native://HOST:PORT (cueing's own datagram); HOST defaults to 127.0.0.1 "
                             "(default: fg-native://127.0.0.1:5502)")
    parser.add_argument("--filter", type=_filter_name, default="classical",
                        help="washout filter: classical (the default), mpc, or external:COMMAND (a team's own "
                             "program on the stream protocol: a '# cueing stream 1: dt_s=...' line and the motion "
                             "header in, the pose header out, then a pose line for each sample line, see "
                             "cueing.scoring.blackbox; cueing run and omct use the batch protocol instead; started "
                             "before the session, and a step that takes over 50 ms fails it: the session fades to "
                             "neutral)")
    parser.add_argument("--params", help="filter parameter TOML file (default: the built-in defaults)")
    parser.add_argument("--platform", default="hexapod-1.2m", help="platform name or TOML file (default: hexapod-1.2m)")
    parser.add_argument("--output", default="udp://127.0.0.1:6000",
                        help="command destination udp://HOST:PORT (default: udp://127.0.0.1:6000)")
    parser.add_argument("--format", default="legs",
                        help="legs (the default) | pose (JSON) | legs-bin | pose-bin | template:SPEC, e.g. "
                             "'template:<255><255>{leg1:16}{leg2:16}{leg3:16}{leg4:16}{leg5:16}{leg6:16}<10><13>'")
    parser.add_argument("--rate", type=float, default=100.0, help="command output rate [Hz] (default 100)")
    parser.add_argument("--filter-rate", type=float, default=100.0, help="filter step rate [Hz] (default 100)")
    parser.add_argument("--loss-timeout", type=float, default=0.2,
                        help="no valid packet for this long [s] = telemetry lost: fade to neutral (default 0.2)")
    parser.add_argument("--ramp", type=float, default=1.5, help="ramp-in time from neutral [s] (default 1.5)")
    parser.add_argument("--fade", type=float, default=1.5, help="fade-to-neutral time [s] (default 1.5)")
    parser.add_argument("--allow", action="append", default=[], metavar="ADDRESS",
                        help="accept telemetry only from this source address (repeatable; default: any)")
    parser.add_argument("--log", metavar="DIR",
                        help="session log directory (vehicle.csv, pose.csv, legs.csv, inputs.csv, and session.json at the "
                             "end; "
                             "score with 'cueing score --vehicle DIR/vehicle.csv --simulator DIR/pose.csv "
                             "--platform-at-rest')")
    parser.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    parser.add_argument("--stats", action="store_true", help="print counts and latency percentiles at exit")
    parser.add_argument("--quiet", action="store_true", help="no live status line")


def _is_path(text: str, path) -> bool:
    """Whether ``path`` (an error's) is the path the user typed as ``text``, however written."""
    return isinstance(path, (str, os.PathLike)) and Path(path) == Path(text)


@contextlib.contextmanager
def naming_path_options(args):
    """Re-raise an error about a path the user gave (``--params``, ``--platform``, ``--log``) naming its option.

    The library's messages about a file start with its path (``/x.toml: no such parameter file``)
    and an OSError names only the path (``/proc/x: No such file or directory``); neither is an
    argument's name, so :func:`cueing.cli.naming_options` leaves them as they are, and the user was
    not told which option gave the path. Use it outside ``naming_options``.

    - An InputError that starts with ``PATH:``, the path of ``--params`` or ``--platform`` as typed
      or as :class:`pathlib.Path` writes it, gets the option in front: ``--params: /x.toml: ...``.
    - An OSError on the ``--params`` file, or on the ``--log`` directory, a directory above it
      (made with it) or a file in it, becomes an InputError naming the option, what it expected and
      the path with the system's reason.
    """
    try:
        yield
    except InputError as error:
        message = str(error)
        for option, text in (("--params", args.params), ("--platform", args.platform)):
            if text and any(message.startswith(f"{p}: ") for p in (text, str(Path(text)))):
                raise InputError(f"{option}: {message}") from None
        raise
    except OSError as error:
        name = error.filename
        if args.params and _is_path(args.params, name):
            option, expected, text = "--params", "a readable parameter TOML file", args.params
        elif args.log and isinstance(name, (str, os.PathLike)) and (
                _is_path(args.log, name) or Path(args.log) in Path(name).parents
                or Path(name) in Path(args.log).parents):
            option, expected, text = "--log", "a directory the session logs can be written in", args.log
        else:
            raise  # not a path of these options: cueing.cli.main reports it with its path
        where = "" if _is_path(text, name) else f"{os.fsdecode(name)}: "
        raise InputError(f"{option}: expected {expected}, got {text!r} ({where}{error.strerror or error})") from None


def serve_command(args) -> int:
    """Run ``cueing serve`` with parsed ``args``; SIGINT, SIGTERM and SIGHUP return the platform to
    neutral and exit with the signal's status (128 + its number)."""
    from cueing.cli import STOP_SIGNALS, naming_options
    from cueing.server.server import MotionServer, ServerConfig

    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise InputError(f"--duration: expected a positive number of seconds (or none: until Ctrl-C), "
                         f"got {args.duration!r}")
    with naming_path_options(args), naming_options(SERVE_OPTIONS, args):
        config = ServerConfig(input=args.input, output=args.output, format=args.format, filter=args.filter,
                              params=args.params, platform=args.platform, filter_rate_hz=args.filter_rate,
                              output_rate_hz=args.rate, loss_timeout_s=args.loss_timeout, ramp_s=args.ramp,
                              fade_s=args.fade, allow=tuple(args.allow), log_dir=args.log,
                              status=not args.quiet)
        server = MotionServer(config)
    host, port = server.input_address
    print(f"cueing serve: {server.input_endpoint.scheme} on {host}:{port} -> {config.output} ({config.format}), "
          f"{config.filter} filter at {1 / server.dt_filter:g} Hz, commands at {config.output_rate_hz:g} Hz; "
          f"Ctrl-C returns to neutral and stops", file=sys.stderr, flush=True)
    if server.encoder.ranges:  # what the platform must scale the template's integers back with
        ranges = ", ".join(f"{axis} {lo:g} .. {hi:g}" for axis, (lo, hi) in server.encoder.ranges.items())
        print(f"template ranges: {ranges}", file=sys.stderr, flush=True)

    def handler(signum, frame):
        server.stop(signum)

    # Every signal that stops a command (a closed terminal's SIGHUP too) fades to neutral first.
    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, *STOP_SIGNALS)}
    try:
        server.run(args.duration)
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    if args.stats:
        print(server.stats_text())
    if server.stop_signal is None:
        return 0
    where = f"; the session log is in {config.log_dir}" if config.log_dir else ""
    state = "at neutral and at rest" if server.at_neutral else "NOT at neutral (the stop timed out)"
    signum = server.stop_signal
    name = "interrupted" if signum == signal.SIGINT else f"stopped by {signal.Signals(signum).name}"
    print(f"cueing serve: {name}; the platform was left {state}{where}", file=sys.stderr)
    return 128 + signum
