"""``cueing tune``: the command-line front of :func:`cueing.tuning.tune`.

:mod:`cueing.cli` adds the subcommand with :func:`add_tune_arguments` and runs it with
:func:`tune_command`; ``python -m cueing.tuning.cli`` is the same command. ``tune_command``
returns 0 on success, 130 after Ctrl-C (checkpoint saved) and raises the toolkit's errors
(``InputError``...) for ``main`` to print without a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import warnings
from pathlib import Path

from cueing.errors import InputError


def _assignment(text: str):
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, e.g. surge.hp_omega=1.5, got {text!r}")
    try:
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number after {name}=, got {value!r}") from None


def _bound(text: str):
    name, sep, rest = text.partition("=")
    lo, sep2, hi = rest.partition(":")
    try:
        if not (sep and sep2 and name):
            raise ValueError
        return name.strip(), (float(lo), float(hi))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=LOWER:UPPER, e.g. surge.hp_omega=0.5:3, got {text!r}") from None


#: Argument names of :func:`cueing.tuning.tune` (and of what it calls) -> the options of ``cueing tune``
#: (see :func:`cueing.cli.naming_options`); ``name`` is the maneuver loader's for an item of ``maneuvers``.
TUNE_OPTIONS = {"maneuvers": "--maneuvers", "held_out": "--held-out", "name": None, "name_or_path": "--platform",
                "filter": "--filter", "budget": "--budget", "popsize": "--popsize", "seed": "--seed",
                "margin": "--margin", "time_limit": "--time-limit", "free": "--free", "fixed": "--fix",
                "bounds": "--bound", "workers": "--workers", "scheduler": "--scheduler", "resume": "--resume",
                "head_position": "--head"}


def _once(pairs, option: str, what: str, show) -> dict:
    """``{name: value}`` of an option's repeated NAME=... ``pairs``; a name given twice is an
    InputError (dict() kept the last of two, silently)."""
    values = {}
    for name, value in pairs:
        if name in values:
            raise InputError(f"{option} {name}: expected one {what}, got two ({show(values[name])} and {show(value)})")
        values[name] = value
    return values


def _same_tune(out: Path, result) -> bool:
    """Whether ``out`` holds ``result`` already: its ``params.toml`` reads as the same parameters,
    and its ``result.json`` has the same filter, maneuver sets and costs (and an optimum table only
    if ``result`` has one). Anything unreadable is another tune's."""
    try:
        if type(result.params).from_toml(out / "params.toml") != result.params:  # a hand edit counts too
            return False
        earlier, now = json.loads((out / "result.json").read_text()), result.as_dict()
        if earlier.get("optimum") and not now.get("optimum"):
            return False
        # As JSON text: NaN equals NaN there, and floats round-trip exactly.
        return all(json.dumps(earlier.get(key), sort_keys=True) == json.dumps(now.get(key), sort_keys=True)
                   for key in ("filter", "params", "tuning", "held_out", "before", "after"))
    except Exception:  # noqa: BLE001 - whatever is wrong with the earlier files, they are kept, not judged
        return False


def _keep_earlier_tune(out: Path, result) -> None:
    """Move an earlier finished tune's files in ``out`` to ``out/earlier-<its time>/`` unless it
    is ``result`` itself (a rerun, :func:`_same_tune`): a tune with other options would replace
    them, and a finished tune is computed work. The optima cache stays (its entries are reused by
    key)."""
    import time

    from cueing.tuning.report import REPORT_FILES

    earlier = out / "result.json"
    if not earlier.is_file() or _same_tune(out, result):
        return
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(earlier.stat().st_mtime))
    keep, n = out / f"earlier-{stamp}", 1
    while keep.exists():
        n += 1
        keep = out / f"earlier-{stamp}-{n}"
    keep.mkdir()
    for name in (*type(result).FILES, *REPORT_FILES):
        if (out / name).is_file():
            (out / name).replace(keep / name)
    print(f"cueing tune: {out} held a finished tune with other results; it is kept in {keep}", file=sys.stderr)


def add_tune_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``cueing tune``."""
    from cueing.cli import _head  # cueing run's --head, parsed alike (cueing.cli imports this module lazily)
    from cueing.felt_motion import DEFAULT_HEAD_POSITION
    from cueing.tuning.driver import DEFAULT_BUDGET, DEFAULT_POPSIZE, MPC_DEFAULT_BUDGET, MPC_DEFAULT_POPSIZE

    parser.add_argument("--filter", choices=("classical", "mpc"), default="classical",
                        help="washout to tune: the classical washout's parameters (default) or the MPC's "
                             "weights (about 200 times slower per candidate: a small default budget)")
    parser.add_argument("--platform", default="hexapod-1.2m", help="platform name or TOML file (default: hexapod-1.2m)")
    parser.add_argument("--head", type=_head, default=DEFAULT_HEAD_POSITION, metavar="X,Y,Z",
                        help="pilot's head in the platform frame, X,Y,Z [m] (default 0,0,-1): the tuned parameters "
                             "hold for this head; run them with the same --head")
    parser.add_argument("--maneuvers", nargs="+", metavar="NAME_OR_CSV",
                        help="tuning maneuvers: built-in names or motion CSV files (default: the built-in library "
                             "less the held-out maneuvers)")
    parser.add_argument("--held-out", nargs="+", metavar="NAME_OR_CSV",
                        help="maneuvers scored but not tuned on (default with the built-in library: the 737 Dutch "
                             "roll, roll into turn and turbulence; none with --maneuvers)")
    parser.add_argument("--budget", type=int,
                        help=f"candidate evaluations, each over every tuning maneuver, at least 10 (default "
                             f"{DEFAULT_BUDGET}; {MPC_DEFAULT_BUDGET} with --filter mpc)")
    parser.add_argument("--popsize", type=int,
                        help=f"differential-evolution population, at least 5 (more than a quarter of the budget is cut to that) "
                             f"(default {DEFAULT_POPSIZE}; {MPC_DEFAULT_POPSIZE} with --filter mpc)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the search (default 0)")
    parser.add_argument("--out", default="cueing-tune", help="output directory (default: cueing-tune)")
    parser.add_argument("--params", help="start parameter TOML: ClassicalParams, or MPCWeights with --filter mpc "
                                          "(default: the built-in defaults)")
    parser.add_argument("--free", nargs="+", metavar="NAME",
                        help="parameters to search, or 'all' (default: every classical parameter but "
                             "tilt.angle_limit and the roll, pitch and yaw stiffening_excursion, which 'all' or their "
                             "names free; with --filter mpc the seven washout weights)")
    parser.add_argument("--bound", type=_bound, action="append", default=[], metavar="NAME=LO:HI",
                        help="bounds of a parameter (SI units; repeatable); a bounded parameter is searched")
    parser.add_argument("--fix", type=_assignment, action="append", default=[], metavar="NAME=VALUE",
                        help="hold a parameter at a value (SI units; repeatable)")
    parser.add_argument("--workers", type=int, help="local worker processes (default: every core; 1: serial)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="Dask scheduler, e.g. tcp://10.0.0.5:8786 (needs the 'dask' extra)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the interrupted tune whose checkpoint is in --out (one interrupted after its "
                             "search: write its results without searching again)")
    parser.add_argument("--drop-infeasible", action="store_true",
                        help="drop (with a warning) tuning maneuvers no parameter set keeps inside the envelope "
                             "instead of stopping")
    parser.add_argument("--margin", type=float,
                        help="share of every leg limit kept free before the limiter (default 0.02; 0 with "
                             "--filter mpc, which keeps its own)")
    parser.add_argument("--time-limit", type=float, metavar="SECONDS",
                        help="stop searching after this long (the result then depends on the machine)")
    parser.add_argument("--optimum", action="store_true",
                        help="also solve the offline optimum of every maneuver and report cost(filter) / "
                             "cost(optimum) for the default and tuned classical and the MPC (20-35 minutes "
                             "for the built-in maneuvers on two cores; cached in OUT/optimum-cache.json)")
    parser.add_argument("--optimum-interval", type=float, default=0.2, metavar="SECONDS",
                        help="first grid of the offline optimum (default 0.2 s; halved while that lowers its "
                             "cost by more than 5 %% or a filter costs less, down to 0.05 s)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


def _results_interrupted(out: Path, checkpoint: Path, result) -> int:
    """Say what a Ctrl-C while the tune's results were written left, and how to get the rest.

    Whether ``result``'s params.toml and result.json are on disk is read from the files, not kept
    in a flag: a Ctrl-C just after ``save()`` had renamed them into place came before a flag was set,
    and the message said they were not written. (An earlier tune's files were moved aside first.)
    """
    saved = _same_tune(out, result)
    what = (f"its params.toml and result.json are saved in {out}, its report is incomplete" if saved
            else f"its files were not written to {out}")
    print(f"cueing tune: interrupted while writing the tune's results; {what}; run again with --resume to "
          f"write them from the finished search in {checkpoint}, without searching again", file=sys.stderr)
    return 130


@contextlib.contextmanager
def _plain_warnings():
    """Warnings (``--drop-infeasible``'s above all) printed as "cueing tune: warning: ...", not as
    Python prints them (its file, line number and source line, meaningless to a user of the command)."""
    def show(message, category, filename, lineno, file=None, line=None):
        kind = "" if issubclass(category, UserWarning) else f" ({category.__name__})"
        print(f"cueing tune: warning{kind}: {message}", file=sys.stderr if file is None else file)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def tune_command(args) -> int:
    """Run ``cueing tune`` from parsed arguments; writes params.toml, result.json, report.md and plots."""
    from cueing.cli import interrupted, naming_options
    from cueing.tuning.driver import tune
    from cueing.tuning.report import import_dependencies, write_report
    from cueing.tuning.search import CHECKPOINT_FORMAT, TuningInterrupted
    from cueing.washout import ClassicalParams
    from cueing.washout.mpc import MPCWeights

    if args.optimum and not (math.isfinite(args.optimum_interval) and args.optimum_interval > 0):
        # checked first: a bad one was found only after the whole tune, in the optimum's table
        raise InputError(f"--optimum-interval: expected a positive number of seconds, got {args.optimum_interval!r}")
    from cueing.felt_motion import DEFAULT_HEAD_POSITION

    if args.optimum and tuple(args.head) != tuple(DEFAULT_HEAD_POSITION):
        # The ratio table's optimum and filters are at the default head: its ratios would be another problem's.
        head = ",".join(f"{v:g}" for v in DEFAULT_HEAD_POSITION)
        raise InputError(f"--optimum: expected the default --head ({head}), which the ratio table is computed at, got "
                         f"{','.join(f'{v:g}' for v in args.head)}: tune with --head without --optimum")
    bounds = _once(args.bound, "--bound", "LOWER:UPPER", lambda pair: f"{pair[0]:g}:{pair[1]:g}")
    fixed = _once(args.fix, "--fix", "VALUE", lambda value: f"{value:g}")
    out = Path(args.out)
    checkpoint = out / "checkpoint.json"
    if checkpoint.exists() and not args.resume:
        try:
            state = json.loads(checkpoint.read_text())
            unfinished = state.get("format") == CHECKPOINT_FORMAT and state.get("phase") != "done"
        except (OSError, ValueError, AttributeError) as error:
            # Not "pass --resume": --resume then refused it as corrupt.
            raise InputError(f"{checkpoint}: not a checkpoint a tune can continue ({type(error).__name__}: "
                             f"{error}); it was left untouched: move it away (or choose another --out) to start "
                             "afresh") from None
        if unfinished:
            raise InputError(f"{checkpoint}: holds an unfinished tune; pass --resume to continue it, or remove the "
                             "file (or choose another --out) to start afresh")
    kind = MPCWeights if args.filter == "mpc" else ClassicalParams
    start = kind.from_toml(args.params) if args.params else None
    free = None
    if args.free:
        free = "all" if args.free == ["all"] else args.free
    try:
        with naming_options(TUNE_OPTIONS, args), _plain_warnings():
            result = tune(args.maneuvers, args.held_out, args.platform, filter=args.filter, start=start, free=free,
                          bounds=bounds or None, fixed=fixed or None, budget=args.budget,
                          popsize=args.popsize, seed=args.seed, workers=args.workers, scheduler=args.scheduler,
                          checkpoint=checkpoint, resume=args.resume, margin=args.margin, head_position=args.head,
                          drop_infeasible=args.drop_infeasible, progress=not args.quiet, time_limit=args.time_limit)
    except TuningInterrupted as stop:  # during the search or the evaluation of its result
        print(f"cueing tune: {stop.command_line}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:  # the search never began (it and what follows raise TuningInterrupted)
        kept = f"{checkpoint} is as it was" if checkpoint.exists() else "nothing had been computed"
        print(f"cueing tune: interrupted before the search began; {kept}", file=sys.stderr)
        return 130
    try:
        _keep_earlier_tune(out, result)
        if args.optimum:
            from cueing import maneuvers as library
            from cueing.tuning.optimum import ratio_table
            from platforms import load_platform

            platform = load_platform(args.platform)
            motions = [(n, library.load(n)) for n in list(result.tuning) + list(result.held_out)]
            result.save(out)  # the tune is kept whatever happens to the solves
            try:
                result.optimum = ratio_table(motions, platform, result.start, result.params,
                                             interval=args.optimum_interval, cache=out / "optimum-cache.json",
                                             workers=args.workers, progress=not args.quiet)
            except KeyboardInterrupt:
                write_report(result, out, platform=args.platform)
                print(f"cueing tune: interrupted during the optimum; the tune is saved in {out}, the optima solved "
                      f"so far in {out}/optimum-cache.json (a rerun with --optimum reuses them)", file=sys.stderr)
                return 130
        import_dependencies()  # before the files: from them on a Ctrl-C must say how to get the report back
        result.save(out)
        report = write_report(result, out, platform=args.platform)
    except KeyboardInterrupt:  # seconds of writing after minutes of search: say how to get them back
        return _results_interrupted(out, checkpoint, result)
    except OSError as error:
        if error.filename is None:
            raise
        # A path that cannot be written (params.toml a directory, the disk full): the search is
        # not lost, and the message says how to write its results without searching again.
        print(f"cueing: error: {error.filename}: {error.strerror or error}; the finished search is kept in "
              f"{checkpoint}: make the path writable and run the same command again with --resume to write "
              "the results without searching again", file=sys.stderr)
        return 2
    except Exception as error:  # a Ctrl-C in an import (matplotlib's) comes out as an ImportError
        if not interrupted(error):
            raise
        return _results_interrupted(out, checkpoint, result)
    print(f"{result.title} tuned for {result.options['platform']}: {result.search_text()}, {result.time_text()}, "
          f"seed {result.seed}")
    if result.stop_text():
        print(f"{result.stop_text()[0].upper()}{result.stop_text()[1:]}.")
    print(result.table())
    if result.optimum:
        from cueing.tuning.optimum import text

        print("\ncost(filter) / cost(optimum), per maneuver:")
        sets = {n: "tuning" for n in result.tuning} | {n: "held-out" for n in result.held_out}
        print(text(result.optimum, sets))
    if not result.feasible:
        print("\nWARNING: no feasible parameter set was found; the parameters written are the least violating.")
    print(f"\nwrote {out}/params.toml ({result.run_command(f'{out}/params.toml')}), {out}/result.json, {report}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m cueing.tuning.cli``: ``cueing tune`` itself (its errors and a reader that leaves early
    handled as by every ``cueing`` command)."""
    from cueing.cli import main as cueing_main

    return cueing_main(["tune", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(main())
