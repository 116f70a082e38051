"""The ``cueing`` command line."""

from __future__ import annotations

import argparse
import contextlib
import errno
import math
import os
import re
import signal
import sys
import threading

from cueing.errors import InputError, ToolkitError

SIGPIPE_STATUS = 128 + 13
#: Exit status of ``cueing omct`` when some of its runs failed (the others written): not 0, nor the 2 of
#: an error that stopped a command before its results.
OMCT_FAILED_STATUS = 1
#: Write errors of the machine, not of the command: a full disk or quota, a file too large, a
#: read-only file system.
_FULL_OR_READ_ONLY = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS})
#: Signals that stop a command as Ctrl-C does (``timeout``, a CI job cancelled, a terminal closed):
#: raised as :class:`Terminated`, so that children are ended and checkpoints kept on the way out.
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


class Terminated(KeyboardInterrupt):
    """A stop signal (:data:`STOP_SIGNALS`) taken as a Ctrl-C: every handler of a Ctrl-C runs for it."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _terminated(signum, frame):
    raise Terminated(signum)


def _stop_signals_default_in_child() -> None:
    """A forked child (a tune's or an optimum's pool worker) dies of a stop signal as before: its
    pool ends it with SIGTERM, and it is no command to stop cleanly (it printed a traceback)."""
    for s in STOP_SIGNALS:
        if signal.getsignal(s) is _terminated:
            signal.signal(s, signal.SIG_DFL)


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_stop_signals_default_in_child)


def interrupted(error: BaseException) -> bool:
    """``error`` is a Ctrl-C (or :class:`Terminated`), or was raised because of one: a Ctrl-C in
    the import of an extension module comes out as ``ImportError: initialization failed``."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


def _interrupt_status(error: BaseException) -> int:
    """Say that the command was stopped; the status a shell gives the signal."""
    while not isinstance(error, KeyboardInterrupt):
        error = error.__cause__ or error.__context__
    signum = error.signum if isinstance(error, Terminated) else signal.SIGINT
    print(f"cueing: {'interrupted' if signum == signal.SIGINT else signal.Signals(signum).name}; the files "
          "written before it are kept, one being written may be incomplete", file=sys.stderr)
    return 128 + signum


@contextlib.contextmanager
def _stop_signals_as_interrupts():
    """SIGTERM and SIGHUP raise :class:`Terminated` while a command runs (main thread only; the
    previous handlers come back after). Without it they killed the process at once: an external
    filter in its own session was left running, orphaned."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _terminated) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
"""Exit status when stdout's reader has gone: 128 + SIGPIPE, what a shell shows for a tool it killed."""


# The library argument names a message starts with: one name or several, before a colon or a space
# (``name_or_path: ...``, ``output_rate_hz, filter_rate_hz: ...``, ``bounds surge.gain: ...``).
_ARGUMENT_NAMES = re.compile(r"[a-z][a-z_]*(?:, [a-z][a-z_]*)*(?=[: ?]|$)")
# Where a message says it happened, before the names: "OMCT surge, surge->pitch at 0.1 rad/s: " (run_omct).
_CONTEXT = re.compile(r"OMCT [^:]* rad/s: ")


def with_options(message: str, options: dict, typed=frozenset()) -> str:
    """``message`` with the library argument names it starts with replaced by the options a user typed.

    Parameters
    ----------
    message : str
        An InputError's message, e.g. ``"name_or_path: expected a built-in platform ..."``.
    options : dict of str to str or None
        Library argument name -> option, e.g. ``{"name_or_path": "--platform"}``. None: a name the
        library gives the value of the option named before it, dropped (with ``{"maneuvers": "--maneuvers",
        "name": None}``, ``"maneuvers: name: expected ..."`` is ``"--maneuvers: expected ..."``).
    typed : set of str
        The values the user typed: a message that starts with one (``--params output``, a file's
        path) names that, not an argument, and is left as it is.

    Returns
    -------
    str
        The message naming the options; ``message`` itself if it starts with no name of ``options``
        (a file's path, a parameter's key). A leading ``"OMCT ... rad/s: "`` (where an OMCT run
        failed) is kept, and the names after it replaced.
    """
    def leading(text):  # the names ``text`` starts with, if every one is in ``options``
        match = _ARGUMENT_NAMES.match(text)
        return match if match and all(n in options and n not in typed for n in match[0].split(", ")) else None

    context = _CONTEXT.match(message)
    if context:  # kept in front of the options
        named = with_options(message[context.end():], options, typed)
        return message if named == message[context.end():] else context[0] + named
    named, rest, match = [], message, leading(message)
    while match:
        option = ", ".join(options[n] for n in match[0].split(", ") if options[n] is not None)
        if option and option not in named:
            named.append(option)
        rest = rest[match.end():]
        match = leading(rest[2:]) if rest.startswith(": ") else None
        if match:
            rest = rest[2:]
    return ": ".join(named) + rest if named else message


@contextlib.contextmanager
def naming_options(options: dict, args=None):
    """Re-raise an InputError whose message starts with a library argument name with the option instead.

    The library's messages name its own arguments (``name_or_path``, ``head_position``,
    ``loss_timeout_s``), right for a caller of the library; a user of a command typed ``--platform``,
    ``--head``, ``--loss-timeout``. ``options`` as for :func:`with_options`; ``args``, the parsed
    arguments, give its ``typed`` values.
    """
    typed = set()
    for value in vars(args).values() if args is not None else ():
        typed.update(map(str, value) if isinstance(value, (list, tuple)) else [str(value)])
    try:
        yield
    except InputError as error:
        message = with_options(str(error), options, typed)
        if message == str(error):
            raise
        raise InputError(message) from None


# Library argument names -> the options of the commands (see naming_options); ``command`` is the
# COMMAND of ``--filter external:COMMAND``. Each map is for the calls it wraps only: "name" is the
# maneuver's in evaluate() but a platform file's own name in load_platform().
_SETUP_OPTIONS = {"name_or_path": "--platform", "command": "--filter", "time_limit": "--time-limit",
                  "timeout_s": "--timeout"}
_SCORE_OPTIONS = {"name_or_path": "--platform", "head_position": "--head", "seat": "--seat",
                  "max_gap_s": "--max-gap", "max_step_ratio": "--max-step-ratio"}
_OMCT_OPTIONS = {**_SETUP_OPTIONS, "head_position": "--head"}
_RUN_OPTIONS = {**_OMCT_OPTIONS, "maneuver": "--maneuver", "name": "--maneuver", "motion": "--maneuver"}


def _figures(args) -> int:
    from cueing.figures import draw_seed_figures

    def progress(line: str) -> None:  # on stderr: stdout is for the result, after the files
        print(line, file=sys.stderr)

    progress(f"Redrawing Gum 1973 Figures 25-40 into {args.out}/")
    paths = draw_seed_figures(args.out, progress=progress)
    print(f"wrote {len(paths)} PNG files to {args.out}/")
    return 0


def _maneuvers_list(args) -> int:
    from cueing import maneuvers

    entries = [maneuvers.describe(name) for name in maneuvers.names()]
    width = max(len(e.name) for e in entries)
    print(f"{'name':<{width}}  {'duration':>8}  description")
    for e in entries:
        print(f"{e.name:<{width}}  {e.duration_s:7.1f}s  {e.description}")
    return 0


def _platforms_list(args) -> int:
    from platforms import load_platform, platform_names

    entries = [load_platform(name) for name in platform_names()]
    width = max(len(p.name) for p in entries)
    print(f"{'name':<{width}}  {'stroke':>7}  description")
    for p in entries:
        print(f"{p.name:<{width}}  {p.stroke:6.3f}m  {p.description}")
    return 0


#: ``cueing platform check`` flags a neutral pose nearer a stroke end than this share of the stroke,
#: and a Jacobian at neutral with a condition number above NEAR_SINGULAR_CONDITION.
NEAR_STROKE_END = 0.1
NEAR_SINGULAR_CONDITION = 100.0


def _platform_check(args) -> int:
    """What a platform file gives the filters: its legs, its reach, and whether the safety limiter
    takes its stroke (the check every filter makes when it is built)."""
    import numpy as np

    from cueing.washout.limiter import conditioned_margin, pose_reach
    from platforms import DOF_NAMES, load_platform

    p = load_platform(args.platform, argument="platform")
    print(f"{p.name}" + (f": {p.description}" if p.description else ""))
    print(f"legs: stroke {p.leg_min:.4g} to {p.leg_max:.4g} m ({p.stroke:.4g} m), speed {p.leg_speed_max:.4g} m/s, "
          f"acceleration {p.leg_accel_max:.4g} m/s^2")
    to_end = np.minimum(p.neutral_legs - p.leg_min, p.leg_max - p.neutral_legs)   # each leg's nearest end [m]
    print(f"neutral legs: {p.neutral_legs.min():.4g} to {p.neutral_legs.max():.4g} m; nearest stroke end "
          f"{1000 * to_end.min():.1f} mm (leg {int(np.argmin(to_end)) + 1})")
    condition = float(np.linalg.cond(p.jacobian(np.zeros(6))))
    print(f"leg Jacobian at neutral: condition number {condition:.3g}")
    warnings = []
    if to_end.min() < NEAR_STROKE_END * p.stroke:
        warnings.append(f"the neutral pose is within {NEAR_STROKE_END:.0%} of the stroke of a stroke end: the "
                        "platform can hardly move one way (is neutral_position the middle of the stroke?)")
    if condition > NEAR_SINGULAR_CONDITION:
        warnings.append(f"the geometry is near singular at neutral (condition number over "
                        f"{NEAR_SINGULAR_CONDITION:g}): small leg errors make large pose errors")
    print("\nsingle-axis excursions from neutral (legs only):")
    print(str(p.excursion_limits()))
    for warning in warnings:
        print(f"warning: {warning}")
    sys.stdout.flush()   # before the limiter's refusal, if it comes (stderr)
    margin = conditioned_margin(p)   # raises the filters' own error if the limiter cannot take the stroke
    low, high = pose_reach(p)
    print(f"\nsafety limiter: legs kept {1000 * margin:.0f} mm in from each stroke end"
          + (" (the whole stroke)" if margin == 0 else " (the box of the whole stroke reaches singular poses)"))
    print("commands reach at most (each axis, the others free): "
          + ", ".join(f"{name} {lo * scale:+.3g}/{hi * scale:+.3g} {unit}" for k, (name, lo, hi) in
                      enumerate(zip(DOF_NAMES, low, high))
                      for scale, unit in [(1.0, "m") if k < 3 else (180 / math.pi, "deg")]))
    print("\nthe platform is usable by every filter" + (" (see the warnings)" if warnings else ""))
    return 0


def _maneuvers_export(args) -> int:
    from pathlib import Path

    from cueing import maneuvers
    from cueing.io import write_motion

    # A regular file only: a directory is left to the write, whose OSError says so, and a device or
    # a pipe (/dev/stdout, >(gzip > f.gz)) is written to as before.
    if not args.force and Path(args.file).is_file():
        raise InputError(f"{args.file}: expected a file that does not exist, got an existing one; pass --force to "
                         "overwrite it")
    motion = maneuvers.load(args.name)
    path = write_motion(args.file, motion)
    print(f"wrote {args.name} ({len(motion)} samples, {motion.duration:.1f} s at {1 / motion.dt:g} Hz) to {path}")
    return 0


def _head(text: str):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    # nan and inf read as numbers; refused here, not later by the library under its own argument name
    if len(values) != 3 or not all(map(math.isfinite, values)):
        raise argparse.ArgumentTypeError(f"expected three finite numbers X,Y,Z in metres, got {text!r}")
    from cueing.felt_motion import MAX_HEAD_DISTANCE

    if math.hypot(*values) > MAX_HEAD_DISTANCE:  # millimetres typed for metres scored 9000 times the error
        raise argparse.ArgumentTypeError(f"expected a head within {MAX_HEAD_DISTANCE:g} m of the platform's origin "
                                         f"(X,Y,Z in metres, not millimetres), got {text!r}")
    return tuple(values)


def _numbers(text: str) -> bool:
    """True for comma-separated numbers starting with '-', e.g. ``-0.3,0,-1``."""
    if not text.startswith("-") or "," not in text:
        return False
    try:
        [float(v) for v in text.split(",")]
    except ValueError:
        return False
    return True


def _head_values_joined(argv: list[str]) -> list[str]:
    """``argv`` with ``--head -0.3,0,-1`` as ``--head=-0.3,0,-1``.

    argparse takes a value starting with '-' that is not a single negative number for an option and
    stops with "--head: expected one argument"; a head below the platform's origin has a negative Z.
    Nothing after ``--`` (positional arguments, as argparse reads them) is touched.
    """
    joined, k = [], 0
    while k < len(argv):
        if argv[k] == "--":
            joined.extend(argv[k:])
            break
        if argv[k] == "--head" and k + 1 < len(argv) and _numbers(argv[k + 1]):
            joined.append(f"--head={argv[k + 1]}")
            k += 2
            continue
        joined.append(argv[k])
        k += 1
    return joined


FILTER_HELP = ("washout filter: 'classical', 'mpc', or 'external:COMMAND' for a team's own program on the batch "
               "protocol: run once per maneuver, it reads the whole motion CSV on stdin (starting '# cueing motion "
               "log') and writes a pose CSV for every sample on stdout, then exits 0 (documented in "
               "cueing.scoring.blackbox; 'cueing serve' uses the stream protocol instead, '# cueing stream 1: dt_s=', "
               "which fails here); default: classical")


def _filter(spec: str):
    if spec in ("classical", "mpc") or spec.startswith("external:"):
        return spec
    raise argparse.ArgumentTypeError(f"expected 'classical', 'mpc' or 'external:COMMAND', got {spec!r}")


TIMEOUT_HELP = ("with --filter external:COMMAND: the longest wait for the program to answer a whole run [s] (default "
                "30; the longest OMCT run is 18,000 samples); past it the program is killed")
TIME_LIMIT_HELP = ("with --filter mpc: the QP's time budget per sample (default 0.003, the real-time one, so that "
                   "the result depends on the machine's load; a large one, e.g. 1, gives the same run on any machine)")


def _washout(args, platform, dt: float = 0.01):
    """The filter named by ``--filter`` (with ``--params``, ``--preview`` for the MPC, and ``--head``:
    the point the tilt pivots about and the MPC predicts the felt motion at), stepping every ``dt``
    [s] (a maneuver's own sample time)."""
    from cueing.errors import InputError

    preview = getattr(args, "preview", False)
    time_limit = getattr(args, "time_limit", None)
    head = {} if getattr(args, "head", None) is None else {"head_position": args.head}
    if preview and args.filter != "mpc":
        raise InputError(f"--preview: expected only with --filter mpc (the known future of a recorded maneuver), "
                         f"got --filter {args.filter}")
    if time_limit is not None and args.filter != "mpc":
        raise InputError(f"--time-limit: expected only with --filter mpc (the QP's budget per sample), got --filter "
                         f"{args.filter}")
    timeout = getattr(args, "timeout", None)
    if timeout is not None and not args.filter.startswith("external:"):
        raise InputError(f"--timeout: expected only with --filter external:COMMAND (the wait for its program), got "
                         f"--filter {args.filter}")
    if args.filter.startswith("external:"):
        from cueing.scoring.blackbox import ExternalWashout

        if args.params:
            raise InputError("--params: expected only with --filter classical (an external filter has its own)")
        wait = {} if timeout is None else {"timeout_s": timeout}
        return ExternalWashout(args.filter[len("external:"):], platform, dt=dt, mode="batch", **wait)
    if args.filter == "mpc":
        from cueing.washout import MPCWashout, MPCWeights

        weights = MPCWeights.from_toml(args.params) if args.params else MPCWeights()
        budget = {} if time_limit is None else {"time_limit": time_limit}
        return MPCWashout(platform=platform, dt=dt, weights=weights, preview=preview, **head, **budget)
    from cueing.washout import ClassicalParams, ClassicalWashout

    params = ClassicalParams.from_toml(args.params) if args.params else ClassicalParams()
    return ClassicalWashout(params, platform, dt, **head)


def _run(args) -> int:
    from pathlib import Path

    from cueing import io, plots
    from cueing.evaluation import evaluate
    from platforms import load_platform

    from cueing import maneuvers, validation

    with naming_options(_RUN_OPTIONS, args):
        motion = maneuvers.load(args.maneuver)  # first: the filter steps at its sample time (a 50-Hz CSV)
        validation.command_sample_time(motion.dt, "maneuver")
    with naming_options(_SETUP_OPTIONS, args):
        platform = load_platform(args.platform)
        washout = _washout(args, platform, motion.dt)
    out = Path(args.out)
    _refuse_to_overwrite("--out", [out / name for name in ("trajectory.csv", "legs.csv", "seat.csv")],
                         [args.maneuver, args.params, *_filter_files(args.filter)])
    _output_directory("--out", out)
    out.mkdir(parents=True, exist_ok=True)
    with naming_options(_RUN_OPTIONS, args):
        ev = evaluate(washout, motion, platform, head_position=args.head)
    if ev.seat_command is not None:  # before any file: a run is written whole or not at all
        import numpy as np

        seat = np.column_stack([ev.seat_command.load_g, ev.seat_command.lateral_g])
        beyond = np.abs(seat) > io.MAX_SEAT_COMMAND_G  # what write_seat_log (and read_seat_log) refuse
        if beyond.any():
            k, j = np.argwhere(beyond)[0]
            raise InputError(f"--maneuver: expected motion whose seat command a seat log can hold (at most "
                             f"{io.MAX_SEAT_COMMAND_G:g} g), got {args.maneuver!r}, whose {('load', 'lateral')[j]} "
                             f"command reaches {seat[k, j]:.3g} g at t = {ev.seat_command.t[k]:g} s (the vehicle's "
                             f"specific force there: {np.round(motion.specific_force[k], 2).tolist()} m/s^2); "
                             "nothing was written")
    io.write_trajectory(out / "trajectory.csv", ev.trajectory.t, ev.trajectory.pose)
    io.write_legs(out / "legs.csv", ev.trajectory.t, platform.leg_lengths(ev.trajectory.pose))
    written = ["trajectory.csv", "legs.csv"]
    removed = ""
    if ev.seat_command is not None:  # what the seat was asked: cueing score --seat scores it as run did
        io.write_seat_log(out / "seat.csv", ev.seat_command.t, ev.seat_command.load_g, ev.seat_command.lateral_g)
        written.append("seat.csv")
    elif (out / "seat.csv").is_file():  # an earlier run's: scored with this run's logs, it is another run's seat
        (out / "seat.csv").unlink()
        removed = " (and removed an earlier run's seat.csv: this filter drives no seat)"
    plots.perception_figure(ev, out / "perception.png", f"{args.maneuver}: {args.filter} on {platform.name}")
    plots.legs_figure(ev, platform, out / "legs.png")
    plots.seat_figure(ev, out / "seat.png")
    print(f"{args.maneuver} through {args.filter}{' with preview' if args.preview else ''} on {platform.name}")
    print(ev.cost.table())
    print()
    print(ev.envelope.summary())
    if args.filter in ("classical", "mpc"):  # an external filter's scoring run has no limiter in the way
        print(f"safety limiter: changed {washout.limiter.limited_count} of {len(ev.trajectory.t)} samples")
    if args.filter == "mpc":  # in its real-time budget a sample may fall back instead of being solved
        stats = washout.stats
        print(f"MPC: {stats.solved} of {stats.steps} samples solved ({washout.time_limit * 1e3:g}-ms budget); "
              f"fallbacks (solver failure or budget spent): {stats.shifted_plan} to the shifted plan, "
              f"{stats.braking} to braking")
    print(f"\nwrote {', '.join(written)}, perception.png, legs.png, seat.png to {out}/{removed}")
    return 0


def _refuse_to_overwrite(option: str, outputs, inputs) -> None:
    """An InputError if one of ``outputs`` (paths this command writes) is one of ``inputs`` (the
    files it reads): ``cueing score --json vehicle.csv`` once replaced the log by its score."""
    from pathlib import Path

    read = {Path(p).resolve() for p in inputs if p is not None and Path(p).exists()}
    for path in outputs:
        if Path(path).resolve() in read:
            raise InputError(f"{option}: expected a file other than the inputs, got {str(path)!r}, which this command "
                             "reads; it would be overwritten")


def _not_an_output(option: str, path, out, written) -> None:
    """An InputError if ``path`` (``option``'s file) is the directory ``out`` or one of the files
    ``written`` there: ``cueing score --out s --json s/report.md`` replaced the report by the JSON,
    and ``--json s`` failed after the work, once ``--out`` had made ``s``."""
    from pathlib import Path

    target, directory = Path(path).resolve(), Path(out).resolve()
    if target == directory:
        raise InputError(f"{option}: expected a file, got {str(path)!r}, the --out directory")
    if target in {directory / name for name in written}:
        raise InputError(f"{option}: expected a file other than the outputs in --out, got {str(path)!r}, which this "
                         "command writes there")


def _filter_files(spec: str) -> list[str]:
    """The files an ``external:COMMAND`` filter names (its program, say): inputs, never overwritten."""
    import shlex
    from pathlib import Path

    if not spec.startswith("external:"):
        return []
    try:
        words = shlex.split(spec[len("external:"):])
    except ValueError:  # unbalanced quotes: the filter's start reports it
        return []
    return [w for w in words if Path(w).is_file()]


def _output_directory(option: str, path) -> None:
    """Check, before anything is computed, that the directory ``option`` names is one this command
    can write or make (it is made when the results are written); InputError if not."""
    from pathlib import Path

    given = str(path)
    path = Path(path).absolute()
    existing = next(p for p in (path, *path.parents) if p.exists())  # the root exists
    why = ("not a directory" if not existing.is_dir() else
           "not writable" if not os.access(existing, os.W_OK | os.X_OK) else None)
    if why:
        where = f", {why}" if existing == path else f" ({str(existing)!r} is {why})"
        raise InputError(f"{option}: expected a directory this command can write, got {given!r}{where}")


def _output_file(option: str, path) -> None:
    """Check, before anything is computed, that ``option``'s file can be written where it is named."""
    from pathlib import Path

    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option}: expected a file, got {str(path)!r}, a directory")
    if not path.parent.is_dir():
        raise InputError(f"{option}: expected a file in an existing directory, got {str(path)!r} "
                         f"({str(path.parent)!r} is not a directory)")
    # (os.access: a read-only directory was found only when the JSON was written, after the work)
    if path.exists() and not os.access(path, os.W_OK):
        raise InputError(f"{option}: expected a file this command can write, got {str(path)!r}, not writable")
    if not path.exists() and not os.access(path.parent, os.W_OK | os.X_OK):
        raise InputError(f"{option}: expected a file this command can write, got {str(path)!r} "
                         f"({str(path.parent)!r} is not writable)")


def _score(args) -> int:
    import json
    from pathlib import Path

    from cueing.scoring.logs import REPORT_FILES, score_logs, write_report

    _refuse_to_overwrite("--json", [args.json] if args.json else [], [args.vehicle, args.simulator, args.seat])
    if args.json:
        _not_an_output("--json", args.json, args.out, REPORT_FILES)
        _output_file("--json", args.json)
    _output_directory("--out", args.out)
    with naming_options(_SCORE_OPTIONS, args):
        score = score_logs(args.vehicle, args.simulator, args.platform, args.head,
                           platform_at_rest=args.platform_at_rest, seat=args.seat, max_gap_s=args.max_gap,
                           **({} if args.max_step_ratio is None else {"max_step_ratio": args.max_step_ratio}))
    report = write_report(score, args.out, args.platform)
    if args.json:
        Path(args.json).write_text(json.dumps(score.to_json_dict(), indent=2))
    print(score.table())  # after the files: a reader of stdout that leaves early loses nothing
    print(f"\nwrote {report} with its figures")
    if args.json:
        print(f"wrote {args.json}")
    return 0


def _omct(args) -> int:
    import json
    from pathlib import Path

    from cueing import plots
    from cueing.scoring.omct import plot_omct, run_omct
    from platforms import load_platform

    out = Path(args.out)
    # Before the tests (45 s with an external filter): an output that cannot be written, or one
    # that is an input (--json my_filter.py replaced the team's filter by the figures).
    inputs = [args.params, args.platform, *_filter_files(args.filter)]
    _refuse_to_overwrite("--json", [args.json] if args.json else [], inputs)
    _refuse_to_overwrite("--out", [out / "omct.txt", out / "omct.png"], inputs)
    if args.json:
        _not_an_output("--json", args.json, out, ("omct.txt", "omct.png"))
        _output_file("--json", args.json)
    _output_directory("--out", out)
    with naming_options(_OMCT_OPTIONS, args):
        platform = load_platform(args.platform)
        washout = _washout(args, platform)
        print(f"OMCT of {args.filter} on {platform.name}: 10 tests x 12 frequencies", file=sys.stderr)
        result = run_omct(washout, platform=platform, head_position=args.head, progress=True, keep_going=True)
    out.mkdir(parents=True, exist_ok=True)
    table = result.table()
    (out / "omct.txt").write_text(plots.printable(table + "\n"), encoding="utf-8")
    plot_omct(result, out / "omct.png")
    if args.json:
        Path(args.json).write_text(json.dumps(result.to_json_dict(), indent=2))
    print(table)  # after the files, as every command prints
    print(f"\nwrote omct.txt and omct.png to {out}/")
    if args.json:
        print(f"wrote {args.json}")
    runs = result.failed_runs()
    if runs:  # the rest is measured and written, but this is no complete OMCT: not status 0
        points = sum(int(result.failed(t).sum()) for t in result.tests)
        print(f"cueing: error: the filter failed {len(runs)} of the OMCT's runs ({points} of "
              f"{len(result.tests) * result.frequencies.size} points, FAILED in the table, why below it); the other "
              f"points are measured and written", file=sys.stderr)
        return OMCT_FAILED_STATUS
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cueing", description="Motion cueing for simulator motion platforms.")
    sub = parser.add_subparsers(dest="command", required=True)
    figures = sub.add_parser("figures", help="redraw the figures of a reference report")
    figures.add_argument("which", choices=["seed"], help="seed: Gum 1973, Figures 25-40")
    figures.add_argument("--out", default="seed-figures", help="output directory (default: seed-figures)")
    figures.set_defaults(run=_figures)

    run = sub.add_parser("run", help="one maneuver through a washout: trajectory, legs, perception, cost")
    run.add_argument("--maneuver", required=True, help="built-in maneuver name or motion CSV file")
    run.add_argument("--filter", type=_filter, default="classical", help=FILTER_HELP)
    run.add_argument("--params", help="filter parameter TOML file: ClassicalParams, or MPCWeights with --filter mpc")
    run.add_argument("--preview", action="store_true",
                     help="with --filter mpc: the MPC knows the maneuver's future over its horizon (a recorded run, "
                          "a look-ahead study; not a live filter)")
    run.add_argument("--time-limit", type=float, metavar="SECONDS", help=TIME_LIMIT_HELP)
    run.add_argument("--timeout", type=float, metavar="SECONDS", help=TIMEOUT_HELP)
    run.add_argument("--platform", default="hexapod-1.2m", help="platform name or TOML file (default: hexapod-1.2m)")
    run.add_argument("--head", type=_head, default=(0.0, 0.0, -1.0),
                     help="pilot's head in the platform frame, X,Y,Z [m] (default 0,0,-1)")
    run.add_argument("--out", default="cueing-run", help="output directory (default: cueing-run)")
    run.set_defaults(run=_run)

    score = sub.add_parser("score", help="score a simulator run from its logs (vehicle motion, platform pose or legs)")
    score.add_argument("--vehicle", required=True, help="vehicle motion CSV log (see cueing.io)")
    score.add_argument("--simulator", required=True, help="simulator platform log: pose or leg lengths CSV")
    score.add_argument("--platform", default="hexapod-1.2m", help="platform name or TOML file (default: hexapod-1.2m)")
    score.add_argument("--head", type=_head, default=(0.0, 0.0, -1.0),
                       help="pilot's head in the platform frame, X,Y,Z [m] (default 0,0,-1)")
    score.add_argument("--platform-at-rest", action="store_true",
                       help="the platform was at rest at its first logged pose before the log began (a log "
                            "from engagement): start the simulator's pilot from that rest, as 'cueing run' "
                            "scores; default: both pilots from their first logged samples (a log may start "
                            "mid-run)")
    score.add_argument("--seat", help="seat command log (seat.csv of 'cueing run': time_s,load_g,lateral_g); "
                                      "without it the seat is scored as idle")
    score.add_argument("--max-gap", type=float, metavar="SECONDS",
                       help="longest gap in the simulator log that is interpolated over (default: 5 of its steps; "
                            "a longer one is refused, since the motion across it would be invented)")
    score.add_argument("--max-step-ratio", type=float, metavar="RATIO",
                       help="coarsest simulator (and seat) log scored, its median step over the vehicle's (default 2: "
                            "between coarser samples the spline invents the motion)")
    score.add_argument("--out", default="cueing-score", help="report directory (default: cueing-score)")
    score.add_argument("--json", help="also write every figure as JSON to this file")
    score.set_defaults(run=_score)

    omct = sub.add_parser("omct", help="the Objective Motion Cueing Test of a filter on a platform",
                          description="The Objective Motion Cueing Test of a filter on a platform: 10 tests x 12 "
                                      "frequencies. A run the filter fails (a pose beyond the plausible, a time-out) "
                                      "is FAILED in the table, with its error below it, and the rest measured and "
                                      "written; the exit status is then 1 (2: an error before any result).")
    omct.add_argument("--filter", type=_filter, default="classical", help=FILTER_HELP)
    omct.add_argument("--params", help="filter parameter TOML file: ClassicalParams, or MPCWeights with --filter mpc")
    omct.add_argument("--time-limit", type=float, metavar="SECONDS", help=TIME_LIMIT_HELP)
    omct.add_argument("--timeout", type=float, metavar="SECONDS", help=TIMEOUT_HELP)
    omct.add_argument("--platform", default="hexapod-1.2m", help="platform name or TOML file (default: hexapod-1.2m)")
    omct.add_argument("--head", type=_head, default=(0.0, 0.0, -1.0),
                      help="pilot's head in the platform frame, X,Y,Z [m] (default 0,0,-1)")
    omct.add_argument("--out", default="cueing-omct", help="output directory (default: cueing-omct)")
    omct.add_argument("--json", help="also write the results as JSON to this file")
    omct.set_defaults(run=_omct)

    from cueing.server.cli import add_serve_arguments, serve_command
    from cueing.tuning.cli import add_tune_arguments, tune_command

    tune = sub.add_parser("tune", help="tune the classical washout (or the MPC's weights) for a platform and its maneuvers")
    add_tune_arguments(tune)
    tune.set_defaults(run=tune_command)

    serve = sub.add_parser("serve", help="real-time motion server: simulator telemetry in, platform commands out (UDP)")
    add_serve_arguments(serve)
    serve.set_defaults(run=serve_command)

    plat = sub.add_parser("platform", help="the built-in platforms, and a check of a platform file")
    plat_sub = plat.add_subparsers(dest="action", required=True)
    plat_sub.add_parser("list", help="list the built-in platforms").set_defaults(run=_platforms_list)
    check = plat_sub.add_parser("check", help="load a platform (name or TOML file) and show what the filters get: "
                                              "its legs, its reach, and whether the safety limiter takes its stroke")
    check.add_argument("platform", help="platform name or TOML file")
    check.set_defaults(run=_platform_check)

    man = sub.add_parser("maneuvers", help="the built-in maneuver library")
    man_sub = man.add_subparsers(dest="action", required=True)
    man_sub.add_parser("list", help="list the built-in maneuvers").set_defaults(run=_maneuvers_list)
    export = man_sub.add_parser("export", help="write a maneuver as a motion CSV log")
    export.add_argument("name", help="maneuver name (see 'cueing maneuvers list')")
    export.add_argument("file", help="output CSV path")
    export.add_argument("--force", action="store_true", help="overwrite the output file if it exists")
    export.set_defaults(run=_maneuvers_export)
    return parser


def _parse(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    """``parser.parse_args(argv)``, but an unknown argument is reported by the subcommand's parser,
    with its usage (argparse's own gave the top-level ``usage: cueing ...``)."""
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction) and args.command in action.choices:
                action.choices[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
        parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    return args


def main(argv: list[str] | None = None) -> int:
    if getattr(sys.stdout, "errors", None) == "strict" and hasattr(sys.stdout, "reconfigure"):
        # A file name that is not UTF-8 (sys.argv's surrogate escapes of its bytes) is printed as
        # \udcNN, as stderr prints it, not a UnicodeEncodeError after the files were written.
        sys.stdout.reconfigure(errors="backslashreplace")
    argv = _head_values_joined(sys.argv[1:] if argv is None else list(argv))
    try:  # build_parser imports the serve and tune commands' modules: seconds on a loaded machine
        args = _parse(build_parser(), argv)
    except KeyboardInterrupt as stop:
        return _interrupt_status(stop)
    except Exception as error:
        if interrupted(error):  # a Ctrl-C that an import turned into an ImportError
            return _interrupt_status(error)
        raise
    try:
        with _stop_signals_as_interrupts():
            status = args.run(args)
        if sys.stdout is not None:  # None when the shell closed it (`cueing ... >&-`)
            sys.stdout.flush()  # a reader that has gone shows here, not in the interpreter's exit
        return status
    except ToolkitError as error:  # every error raised on purpose
        print(f"cueing: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as stop:  # the user's own stop, not a failure (tune and serve say more)
        return _interrupt_status(stop)
    except BrokenPipeError:
        if not _stdout_reader_gone():
            raise  # a pipe of the command's own (not stdout's): a real failure
        # The reader of stdout left early (`cueing run ... | head`). Every command writes its files
        # before it prints, so nothing is lost. Stdout goes to /dev/null so that the interpreter's
        # last flush does not fail again, and the status is a SIGPIPE death's, as a shell shows it.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return SIGPIPE_STATUS
    except OSError as error:
        if error.filename is None and error.errno in _FULL_OR_READ_ONLY:
            # A write that failed where the file was flushed, not where it was named (`--json
            # /dev/full`, a full disk): the system's reason is the message.
            print(f"cueing: error: writing an output failed: {error.strerror or error}; what was written before "
                  "it is kept", file=sys.stderr)
            return 2
        if error.filename is None:
            raise  # not a path of the user's: a real failure
        # A path the user gave that cannot be read or written: --out naming a file, --params a
        # directory, a directory that cannot be made. What was written before it stays.
        path = error.filename if error.filename2 is None else f"{error.filename} -> {error.filename2}"
        print(f"cueing: error: {path}: {error.strerror or error}", file=sys.stderr)
        return 2
    except Exception as error:
        if interrupted(error):  # a Ctrl-C that an import turned into an ImportError
            return _interrupt_status(error)
        raise


def _stdout_reader_gone() -> bool:
    """True when stdout's reader has gone: a pipe whose reading end has closed (poll: an error) or
    a socket whose peer has (a hang-up)."""
    try:
        import select

        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no file behind stdout (captured), or no poll()
        return False


if __name__ == "__main__":
    raise SystemExit(main())
