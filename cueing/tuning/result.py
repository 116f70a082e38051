"""The outcome of a tune: parameters, before/after figures, history; saved as TOML + JSON, reported as Markdown."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cueing import toml_io
from cueing.errors import InputError
from cueing.washout import ClassicalParams
from cueing.washout.mpc import MPCWeights

#: The parameter type of each tuned filter.
_PARAMS_TYPES = {"classical": ClassicalParams, "mpc": MPCWeights}

RESULT_FORMAT = "cueing-tune-result"
RESULT_VERSION = 1


def summarise(evaluation, desired_use: dict, limited: int) -> dict:
    """The JSON figures of one maneuver's evaluation: total, per-channel share, envelope use."""
    return {
        "total": float(evaluation.cost.total),
        "channels": {name: float(c.contribution) for name, c in evaluation.cost.channels.items()},
        "envelope": desired_use,
        "limited_samples": int(limited),
    }


def _cut(before: float, after: float) -> float:
    return 1.0 - after / before if before > 0 else 0.0


@dataclass
class TuneResult:
    """What :func:`cueing.tuning.tune` returns.

    Attributes
    ----------
    params : ClassicalParams or MPCWeights
        The tuned parameters.
    start : ClassicalParams or MPCWeights
        The parameters the tune started from and is compared against (the defaults unless given).
    tuning, held_out : list of str
        Maneuver names the tune was fitted to, and the ones kept out of it.
    before, after : dict
        ``{maneuver: {"total", "channels": {channel: share}, "envelope": {"stroke", "speed",
        "acceleration", "ok", "violations"}, "limited_samples"}}`` for every maneuver (tuning and
        held-out), with the start and the tuned parameters. Envelope figures are those of the pose
        *before* the safety limiter; ``limited_samples`` counts the samples the limiter changed.
    objective_before, objective_after : float
        The objective on the tuning maneuvers: mean of cost / cost at the start (so 1.0 before).
    evaluations : int
        Candidate evaluations spent (each on every tuning maneuver).
    generations : int
    history : list of dict
        One entry per generation and polish iteration: evaluations, best objective, feasible count.
    space : dict
        Free parameters with their bounds, fixed ones with their values.
    feasible : bool
        The tuned parameters keep every tuning maneuver inside the envelope, with the margin.
    seed : int
    options : dict
        Platform, budget, population, margin, workers/backend, dropped maneuvers.
    elapsed_s : float
        Seconds the tune took, over every session of a resumed one (the earlier sessions' search as
        their checkpoints recorded; ``options["elapsed_this_session_s"]`` the last session's).
    status : str
        ``"finished"``, ``"time limit"``.
    optimum : dict or None
        With ``cueing tune --optimum``: per maneuver, the offline optimum's cost and each filter's
        ``cost / cost(optimum)`` (:func:`cueing.tuning.optimum.ratio_table`).
    filter : str
        The washout tuned: ``"classical"`` or ``"mpc"``.
    attribution : dict
        Per classical channel, every maneuver's cost with that channel's free parameters put back
        to their start values (``{channel: {"parameters", "costs": {maneuver: total},
        "outside_envelope": [maneuvers]}}``); empty for the MPC. :meth:`attribution_figures`
        summarises it.
    """

    params: ClassicalParams
    start: ClassicalParams
    tuning: list
    held_out: list
    before: dict
    after: dict
    objective_before: float
    objective_after: float
    evaluations: int
    generations: int
    history: list
    space: dict
    feasible: bool
    seed: int
    options: dict = field(default_factory=dict)
    elapsed_s: float = 0.0
    status: str = "finished"
    optimum: dict | None = None
    filter: str = "classical"
    attribution: dict = field(default_factory=dict)

    @property
    def title(self) -> str:
        """What was tuned, for a heading: "Classical washout" or "MPC washout's weights"."""
        return "MPC washout's weights" if self.filter == "mpc" else "Classical washout"

    # ------------------------------------------------------------------ figures
    def totals(self, names, which: str) -> float:
        table = self.before if which == "before" else self.after
        return float(sum(table[n]["total"] for n in names))

    def mean_ratio(self, names) -> float:
        """Mean over ``names`` of after / before (the objective's measure, on any set)."""
        if not names:
            return math.nan
        return float(np.mean([self.after[n]["total"] / self.before[n]["total"] if self.before[n]["total"] > 0
                              else 1.0 for n in names]))

    def figures(self) -> dict:
        """The headline figures: cuts on tuning and held-out maneuvers, violations."""
        out = {}
        for label, names in (("tuning", self.tuning), ("held_out", self.held_out)):
            if not names:
                continue
            before, after = self.totals(names, "before"), self.totals(names, "after")
            out[label] = {
                "maneuvers": len(names),
                "mean_cut": 1.0 - self.mean_ratio(names),
                "raw_total_before": before, "raw_total_after": after, "raw_total_cut": _cut(before, after),
                "violations_after": int(sum(self.after[n]["envelope"]["violations"] for n in names)),
                "limited_samples_after": int(sum(self.after[n]["limited_samples"] for n in names)),
                "violations_before": int(sum(self.before[n]["envelope"]["violations"] for n in names)),
            }
        return out

    def attribution_figures(self) -> list[dict]:
        """Per channel put back to its start values (one the tune refuses clipped into its bounds):
        the mean cut on the tuning and the held-out maneuvers (against the start, as :meth:`figures`),
        the maneuvers then outside the envelope, ``clipped`` (``{name: [start value, value put
        back]}``) and ``allowed``: False for a result saved before the clip whose channel was scored
        with a start value the tune refuses."""
        from cueing.tuning.space import fixable, get

        rows = []
        rate_max = self.space.get("tilt_rate_max", math.radians(2.0))
        for channel, entry in self.attribution.items():
            costs = entry["costs"]
            if "values" in entry:
                clipped, allowed = dict(entry.get("clipped", {})), True
            else:  # written before the clip: the start values as they were
                clipped = {}
                allowed = all(fixable(n, get(self.start, n), rate_max) for n in entry["parameters"])
            row = {"channel": channel, "outside_envelope": list(entry["outside_envelope"]), "clipped": clipped,
                   "allowed": allowed}
            for label, names in (("tuning", self.tuning), ("held_out", self.held_out)):
                ratios = [costs[n] / self.before[n]["total"] if self.before[n]["total"] > 0 else 1.0
                          for n in names if n in costs]
                row[label] = 1.0 - float(np.mean(ratios)) if ratios else math.nan
            rows.append(row)
        return rows

    def search_text(self) -> str:
        """"840 evaluations in 44 DE generations and a polish of 9 iterations", and why there was
        no polish when there was none."""
        polish = sum(h.get("phase") == "polish" for h in self.history)
        if polish:
            cut = ", cut short by the time limit" if self.status == "time limit" else ""
            how = f"a polish of {polish} iteration{'s' if polish > 1 else ''}{cut}"
        elif self.status == "time limit":
            how = "no polish (the time limit stopped the search before it)"
        elif not self.feasible:
            how = "no polish (no feasible point to polish)"
        elif self.options.get("polish") == 0:
            how = "no polish (none asked for)"
        else:
            how = "no polish"
        return f"{self.evaluations} evaluations in {self.generations} DE generations and {how}"

    def time_text(self) -> str:
        """"95 s", or for a resumed tune "130 s over 2 sessions (35 s this one)"."""
        sessions = self.options.get("sessions", 1)
        if sessions <= 1:
            return f"{self.elapsed_s:.0f} s"
        this = self.options.get("elapsed_this_session_s", self.elapsed_s)
        if self.options.get("earlier_sessions_s") is None:
            return f"{this:.0f} s this session (session {sessions}; the earlier sessions' time was not recorded)"
        return f"{self.elapsed_s:.0f} s over {sessions} sessions ({this:.0f} s this one)"

    def stop_text(self) -> str:
        """Why the search stopped short of its budget ("" when it did not)."""
        if self.status != "time limit":
            return ""
        limit = self.options.get("time_limit")
        limit = f" of {limit:g} s" + (" (this session's)" if self.options.get("sessions", 1) > 1 else "") \
            if limit is not None else ""
        return (f"the time limit{limit} stopped the search after {self.evaluations} of the budget's "
                f"{self.options.get('budget', '?')} evaluations: the result depends on the machine")

    def table(self) -> str:
        """Before/after per maneuver, fixed width."""
        lines = [f"{'maneuver':<30} {'set':<8} {'before':>11} {'after':>11} {'cut':>7} {'use before':>10} "
                 f"{'use after':>9}", "-" * 92]
        for label, names in (("tuning", self.tuning), ("held-out", self.held_out)):
            for n in names:
                b, a = self.before[n], self.after[n]
                lines.append(f"{_short(n):<30} {label:<8} {b['total']:11.4g} {a['total']:11.4g} "
                             f"{100 * _cut(b['total'], a['total']):6.1f}% {_use(b):>10} {_use(a):>9}")
        lines.append("-" * 92)
        for label, f in self.figures().items():
            lines.append(f"{label:<9} mean cut {100 * f['mean_cut']:5.1f} %   raw total {f['raw_total_before']:.4g} -> "
                         f"{f['raw_total_after']:.4g} ({100 * f['raw_total_cut']:.1f} %)   envelope violations "
                         f"{f['violations_before']} -> {f['violations_after']}")
        rows = [r for r in self.attribution_figures()
                if self.held_out and not r["outside_envelope"] and r["allowed"]]
        best = max(rows, key=lambda r: r["held_out"], default=None)
        figures = self.figures()
        if best is not None and best["held_out"] > figures["held_out"]["mean_cut"] + 0.01:
            lines.append(f"{best['channel']} channel put back to its start values{clip_note(best['clipped'])} "
                         f"(the largest held-out gain): "
                         f"held-out {100 * figures['held_out']['mean_cut']:.1f} % -> {100 * best['held_out']:.1f} %, "
                         f"tuning {100 * figures['tuning']['mean_cut']:.1f} % -> {100 * best['tuning']:.1f} %; "
                         "see the report")
        return "\n".join(lines)

    # ------------------------------------------------------------------ files
    def as_dict(self) -> dict:
        return {"format": RESULT_FORMAT, "version": RESULT_VERSION, "status": self.status, "filter": self.filter,
                "params": self.params.to_dict(), "start": self.start.to_dict(),
                "tuning": list(self.tuning), "held_out": list(self.held_out),
                "figures": self.figures(), "objective_before": self.objective_before,
                "objective_after": self.objective_after, "evaluations": self.evaluations,
                "generations": self.generations, "feasible": self.feasible, "seed": self.seed,
                "elapsed_s": self.elapsed_s, "space": self.space, "options": self.options,
                "before": self.before, "after": self.after, "history": self.history,
                "optimum": self.optimum, "attribution": self.attribution}

    #: What :meth:`save` writes into its directory.
    FILES = ("params.toml", "result.json")

    def save(self, directory) -> Path:
        """Write ``params.toml`` (for ``ClassicalParams.from_toml`` or ``MPCWeights.from_toml``, and
        ``cueing run --params``) and ``result.json`` (every figure) to ``directory``; returns the directory."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        toml_io.write(directory / "params.toml", self.params, comment=self._provenance())
        tmp = directory / ".result.json.tmp"
        tmp.write_text(json.dumps(self.as_dict(), indent=1, allow_nan=True))
        tmp.replace(directory / "result.json")
        return directory

    def head_option(self) -> str:
        """" --head=X,Y,Z" for a tune with another head than the default ("" otherwise): the parameters
        hold for the head they were tuned for (with another, the limiter may act)."""
        from cueing.felt_motion import DEFAULT_HEAD_POSITION

        head = self.options.get("head_position", list(DEFAULT_HEAD_POSITION))
        if [float(v) for v in head] == [float(v) for v in DEFAULT_HEAD_POSITION]:
            return ""
        return " --head=" + ",".join(f"{v:.10g}" for v in head)

    def run_command(self, params_path: str) -> str:
        """The ``cueing run`` command of the tuned parameters in ``params_path``."""
        run = "cueing run --filter mpc --params" if self.filter == "mpc" else "cueing run --params"
        return f"{run} {params_path}{self.head_option()}"

    def _provenance(self) -> str:
        """What params.toml was tuned for, as its comment (the file itself holds only the parameters)."""
        platform, head = self.options.get("platform"), self.options.get("head_position")
        where = f"for {platform}" if platform else ""
        if head is not None:
            where += f", the pilot's head at {', '.join(f'{float(x):g}' for x in head)} m"
        return f"{self.title} tuned by cueing tune {where}".rstrip() + f"\nRun it: {self.run_command('<this file>')}"

    @classmethod
    def load(cls, directory) -> "TuneResult":
        """Read what :meth:`save` wrote; the parameters come from ``params.toml``."""
        directory = Path(directory)
        path = directory / "result.json"
        try:
            d = json.loads(path.read_text())
        except FileNotFoundError:
            raise InputError(f"{path}: no tune result here") from None
        except (OSError, json.JSONDecodeError) as error:
            raise InputError(f"{path}: not a readable tune result ({error})") from None
        if not isinstance(d, dict) or d.get("format") != RESULT_FORMAT:
            raise InputError(f"{path}: not a {RESULT_FORMAT} file")
        kind = _PARAMS_TYPES.get(d.get("filter", "classical"))
        if kind is None:
            raise InputError(f"{path}: unknown filter {d.get('filter')!r}; expected one of {', '.join(_PARAMS_TYPES)}")
        params = kind.from_toml(directory / "params.toml")
        try:
            return cls(params=params, start=kind.from_dict(d["start"]), tuning=d["tuning"],
                       held_out=d["held_out"], before=d["before"], after=d["after"],
                       objective_before=d["objective_before"], objective_after=d["objective_after"],
                       evaluations=d["evaluations"], generations=d["generations"], history=d["history"],
                       space=d["space"], feasible=d["feasible"], seed=d["seed"], options=d["options"],
                       elapsed_s=d["elapsed_s"], status=d["status"], optimum=d.get("optimum"),
                       filter=d.get("filter", "classical"), attribution=d.get("attribution", {}))
        except KeyError as error:
            raise InputError(f"{path}: tune result without {error}") from None


def clip_note(clipped: dict) -> str:
    """", with tilt.rate_limit at its bound 0.03491 (start 0.05236, which the tune refuses)" for
    ``{name: [start value, value put back]}``; "" when nothing was clipped."""
    if not clipped:
        return ""
    parts = ", ".join(f"{n} at its bound {used:.4g} (start {value:.4g}" for n, (value, used) in clipped.items())
    return f", with {parts}, which the tune refuses)"


def _short(name: str, width: int = 30) -> str:
    name = Path(name).name if ("/" in name or name.endswith(".csv")) else name
    return name if len(name) <= width else name[: width - 1] + "~"


def _use(entry) -> str:
    e = entry["envelope"]
    u = max(e["stroke"], e["speed"], e["acceleration"])
    return f"{100 * u:.0f}%" + ("" if e["ok"] else "!")
