"""The tune's report: Markdown with plots (perception per channel, leg use, convergence) next to result.json."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cueing.perception import CHANNELS
from cueing.tuning.result import TuneResult, _cut, _short


def import_dependencies() -> None:
    """Import what :func:`write_report` imports (matplotlib above all), ahead of it: a Ctrl-C while
    the report is written then lands in its work, where ``cueing tune`` says how to get it back.
    One that lands in an import's lock callback is only printed by Python ("Exception ignored"),
    and the tune ran on to status 0 (seen once in CI)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401
    from cueing import evaluation, maneuvers, plots, toml_io  # noqa: F401
    from cueing.tuning import objective, optimum, space  # noqa: F401


def _evaluations(result: TuneResult, name: str, platform, motion=None):
    """Evaluate start and tuned parameters on one maneuver (for the time-history plots), with the
    tune's pilot, weights, head position and seat (a result saved before they were recorded: the
    defaults)."""
    from cueing import maneuvers, toml_io
    from cueing.cost import CostWeights
    from cueing.evaluation import DEFAULT_HEAD_POSITION, evaluate
    from cueing.perception import Pilot, PilotParams
    from cueing.tuning.objective import make_washout
    from platforms import SeatParams, SustainedForceSeat

    options = result.options
    head = options.get("head_position", DEFAULT_HEAD_POSITION)
    pilot = Pilot(toml_io.from_dict(PilotParams, options["pilot"])) if "pilot" in options else Pilot()
    weights = toml_io.from_dict(CostWeights, options["weights"]) if "weights" in options else None
    seat = options.get("seat", {})
    seat = None if seat is None else SustainedForceSeat(toml_io.from_dict(SeatParams, seat))
    motion = maneuvers.load(name) if motion is None else motion
    return [evaluate(make_washout(p, platform, motion.dt, seat, pilot, head), motion, platform, pilot=pilot,
                     weights=weights, head_position=head)
            for p in (result.start, result.params)]


def _bar_pair(ax, labels, before, after, ylabel):
    x = np.arange(len(labels))
    ax.bar(x - 0.2, before, 0.4, label="before (start)")
    ax.bar(x + 0.2, after, 0.4, label="after (tuned)")
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=40, ha="right", fontsize=7)
    ax.set_ylabel(ylabel)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)


#: What :func:`write_report` writes into its directory.
REPORT_FILES = ("report.md", "channels.png", "leg_use.png", "convergence.png", "perception_before.png",
                "perception_after.png", "legs_after.png")


def write_report(result: TuneResult, directory, platform=None, maneuver: str | None = None, motions=None) -> Path:
    """Write ``report.md`` and its PNG plots into ``directory`` (next to ``result.save``'s files).

    Parameters
    ----------
    result : TuneResult
    directory : path
    platform : StewartPlatform or str, optional
        Default: the tune's platform.
    maneuver : str, optional
        The maneuver whose time histories are drawn (default: the tuning maneuver with the largest
        cut).
    motions : dict, optional
        ``{name: HeadMotion}`` for maneuvers that are not built-in names or files.

    Returns
    -------
    Path of ``report.md``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cueing import plots
    from platforms import StewartPlatform, load_platform

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    platform = platform or result.options.get("platform", "hexapod-1.2m")
    if not isinstance(platform, StewartPlatform):
        platform = load_platform(platform)
    motions = motions or {}
    everything = list(result.tuning) + list(result.held_out)

    # 1. Perception per channel, before and after: each channel's share of each maneuver's
    #    start cost, averaged over the tuning (and held-out) maneuvers.
    fig, axes = plt.subplots(1, 2 if result.held_out else 1, figsize=(12 if result.held_out else 7, 4), squeeze=False)
    for ax, (label, names) in zip(axes[0], (("tuning", result.tuning), ("held-out", result.held_out))):
        # A maneuver the start perceives without error (a motionless one) has no shares: left out.
        names = [n for n in names if result.before[n]["total"] > 0]
        b = [np.mean([result.before[n]["channels"][c] / result.before[n]["total"] for n in names] or [0.0])
             for c in CHANNELS]
        a = [np.mean([result.after[n]["channels"][c] / result.before[n]["total"] for n in names] or [0.0])
             for c in CHANNELS]
        _bar_pair(ax, CHANNELS, b, a, "share of the start cost")
        ax.set_title(f"perception error per channel, {label} maneuvers (mean of cost / start cost)", fontsize=9)
    channels_png = plots._save(fig, directory / "channels.png")

    # 2. Leg use before the limiter, per maneuver.
    fig, ax = plt.subplots(figsize=(12, 4))
    use = lambda e: max(e["envelope"]["stroke"], e["envelope"]["speed"], e["envelope"]["acceleration"])  # noqa: E731
    _bar_pair(ax, [_short(n, 24) for n in everything], [min(use(result.before[n]), 2.0) for n in everything],
              [use(result.after[n]) for n in everything], "largest leg use (1 = limit)")
    ax.axhline(1.0, color="red", lw=1, ls="--")
    ax.axhline(1.0 - result.options.get("margin", 0.0), color="red", lw=0.8, ls=":")
    ax.set_title("leg stroke / speed / acceleration use of the pose before the safety limiter (clipped at 2)",
                 fontsize=9)
    use_png = plots._save(fig, directory / "leg_use.png")

    # 3. Convergence.
    fig, ax = plt.subplots(figsize=(7, 4))
    hist = [h for h in result.history if h.get("best_objective") is not None]
    if hist:
        ax.plot([h["evaluations"] for h in hist], [h["best_objective"] for h in hist], "o-", ms=3)
        polish = [h for h in hist if h["phase"] == "polish"]
        if polish:
            ax.axvline(polish[0]["evaluations"], color="grey", ls="--", lw=1, label="polish starts")
            ax.legend(fontsize=8)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best feasible objective (mean cost / start cost)")
    ax.grid(True, alpha=0.3)
    ax.set_title("convergence", fontsize=9)
    convergence_png = plots._save(fig, directory / "convergence.png")

    # 4. Time histories on one maneuver.
    if maneuver is None:
        maneuver = max(result.tuning, key=lambda n: _cut(result.before[n]["total"], result.after[n]["total"]))
    ev_before, ev_after = _evaluations(result, maneuver, platform, motions.get(maneuver))
    plots.perception_figure(ev_before, directory / "perception_before.png", f"{_short(maneuver, 60)}: start parameters")
    plots.perception_figure(ev_after, directory / "perception_after.png", f"{_short(maneuver, 60)}: tuned parameters")
    plots.legs_figure(ev_after, platform, directory / "legs_after.png")

    f = result.figures()
    lines = [f"# Washout tune for {platform.name}", ""]
    stop = f" ({result.stop_text()})" if result.stop_text() else ""  # "time limit (the time limit of 6 s ...)"
    lines += [f"{result.title} tuned over {len(result.tuning)} maneuvers ({len(result.held_out)} held out), "
              f"{result.search_text()}, seed {result.seed}, {result.time_text()} "
              f"({result.options.get('backend', '')}). Status: {result.status}{stop}; tuned parameters "
              f"{'feasible' if result.feasible else 'NOT feasible'}.", ""]
    from cueing.felt_motion import DEFAULT_HEAD_POSITION

    head = result.options.get("head_position", list(DEFAULT_HEAD_POSITION))
    lines += [f"Pilot's head at {', '.join(f'{v:.4g}' for v in head)} m in the platform frame"
              + (" (the default)" if not result.head_option() else
                 f"; the parameters hold for this head: run them with `{result.head_option().strip()}`")
              + ". With another head the tilt and the felt motion differ, and the limiter may act.", ""]
    lines += ["## Figures", "",
              "| set | maneuvers | mean cut of the perception error | raw total before | raw total after | "
              "raw cut | envelope violations before / after |", "|---|---|---|---|---|---|---|"]
    for label, v in f.items():
        lines.append(f"| {label} | {v['maneuvers']} | {100 * v['mean_cut']:.1f} % | {v['raw_total_before']:.4g} | "
                     f"{v['raw_total_after']:.4g} | {100 * v['raw_total_cut']:.1f} % | {v['violations_before']} / "
                     f"{v['violations_after']} |")
    lines += ["", "The objective is the mean over the tuning maneuvers of each maneuver's total perception error "
              "divided by its value with the start parameters (so every maneuver counts alike; raw totals differ "
              "by orders of magnitude and are dominated by sustained load factors no platform can hold). "
              "Envelope figures are those of the pose *before* the safety limiter, which a feasible tune keeps "
              f"within {100 * (1 - result.options.get('margin', 0.0)):.0f} % of every leg limit, so the limiter "
              "never acts.", ""]
    lines += ["## Per maneuver", "", "| maneuver | set | cost before | cost after | cut | leg use before | "
              "leg use after | limiter samples after |", "|---|---|---|---|---|---|---|---|"]
    for label, names in (("tuning", result.tuning), ("held-out", result.held_out)):
        for n in names:
            b, a = result.before[n], result.after[n]
            lines.append(f"| {_short(n, 60)} | {label} | {b['total']:.4g} | {a['total']:.4g} | "
                         f"{100 * _cut(b['total'], a['total']):.1f} % | {100 * use(b):.0f} % | {100 * use(a):.0f} % | "
                         f"{a['limited_samples']} |")
    if result.optimum:
        from cueing.tuning.optimum import markdown

        sets = {n: "tuning" for n in result.tuning} | {n: "held-out" for n in result.held_out}
        lines += [""] + markdown(result.optimum, sets)
    else:
        lines += ["", "How far these are from the best any filter can do on this platform: run `cueing tune "
                  "--optimum` (the offline optimum per maneuver, and cost(filter) / cost(optimum) for the default "
                  "and tuned classical and the MPC; 20-35 minutes for the built-in maneuvers on two cores, cached)."]
    if result.attribution:
        f_all = result.figures()
        lines += ["", "## What each channel's tuning does", "",
                  "The mean cut with one channel's free parameters put back to their start values and the rest "
                  "as tuned; a start value the tune refuses (the built-in tilt rate limit, above the pilot's "
                  "canal threshold) is put back to its bound instead, as the last column says. A channel whose "
                  "reversal lowers the tuning cut but raises the held-out one is where the tune trades the "
                  "held-out maneuvers for the tuning ones; fixing it (`--fix`, at the values put back) or adding "
                  "maneuvers like the held-out ones to the tuning set are the remedies.", "",
                  "| channel put back | tuning mean cut | held-out mean cut | outside the envelope | refused start "
                  "values put back at the bound |", "|---|---|---|---|---|",
                  f"| none (as tuned) | {100 * f_all['tuning']['mean_cut']:.1f} % | "
                  + (f"{100 * f_all['held_out']['mean_cut']:.1f} %" if "held_out" in f_all else "-") + " | none | - |"]
        for row in result.attribution_figures():
            held = f"{100 * row['held_out']:.1f} %" if result.held_out else "-"
            outside = ", ".join(_short(n, 30) for n in row["outside_envelope"]) or "none"
            if not row["allowed"]:  # a result saved before the clip
                clipped = "not clipped: scored with a start value the tune refuses"
            else:
                clipped = ", ".join(f"{n} {used:.4g} (start {value:.4g})"
                                    for n, (value, used) in row["clipped"].items()) or "none"
            lines.append(f"| {row['channel']} | {100 * row['tuning']:.1f} % | {held} | {outside} | {clipped} |")
    lines += ["", "## Parameters", "", "| parameter | start | tuned | bounds |", "|---|---|---|---|"]
    from cueing.tuning.space import family_of, fixable, get

    for name, (lo, hi) in result.space["free"].items():
        flag = result.options.get("at_bounds", {}).get(name)
        value = get(result.start, name)
        outside = "" if fixable(name, value, result.space.get("tilt_rate_max", math.radians(2.0)),
                                family_of(result.start)) else " (refused by the tune)"
        lines.append(f"| {name} | {value:.4g}{outside} | {get(result.params, name):.4g}"
                     f"{' (at ' + flag + ' bound)' if flag else ''} | {lo:.4g} .. {hi:.4g} |")
    fixed = ", ".join(f"{n} = {v:.4g}" for n, v in result.space["fixed"].items())
    lines += ["", f"Fixed: {fixed or 'none'}.", ""]
    if result.filter == "mpc":
        lines += ["Tilt rate: the MPC's constraint keeps every roll and pitch rate the vehicle does not make "
                  "below 0.9 of the pilot's canal threshold, whatever its weights. The weights are searched on a "
                  "log scale.", ""]
    else:
        lines += [f"Tilt rate: the tuned tilt rate limit is {math.degrees(result.params.tilt.rate_limit):.2f} deg/s, "
                  f"at or below the pilot's rotation threshold of "
                  f"{result.options.get('tilt_rate_max_deg_s', float('nan')):.2f} deg/s by construction (its upper "
                  "bound).", ""]
    if result.options.get("dropped"):
        lines += ["Dropped from the tuning set (no parameter set inside the bounds keeps them inside the "
                  "envelope), scored as held-out:", ""]
        lines += [f"- {n}: {why}" for n, why in result.options["dropped"].items()] + [""]
    lines += ["## Plots", "",
              f"![perception per channel]({channels_png.name})", "",
              f"![leg use]({use_png.name})", "",
              f"![convergence]({convergence_png.name})", "",
              f"Time histories on {_short(maneuver, 60)} (the tuning maneuver with the largest cut):", "",
              "![perception, start](perception_before.png)", "", "![perception, tuned](perception_after.png)", "",
              "![legs, tuned](legs_after.png)", "",
              ("Files: `params.toml` (load with `MPCWeights.from_toml` or `cueing run --filter mpc --params`), "
               if result.filter == "mpc" else
               "Files: `params.toml` (load with `ClassicalParams.from_toml` or `cueing run --params`), ") +
              "`result.json` (every figure above, per maneuver and per channel, and the convergence history).", ""]
    path = directory / "report.md"
    path.write_text(plots.printable("\n".join(lines)), encoding="utf-8")
    return path
