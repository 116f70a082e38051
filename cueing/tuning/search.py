"""The search: differential evolution with feasibility-first selection, then a bounded pattern-search polish.

Why a DE of our own and not ``scipy.optimize.differential_evolution``
--------------------------------------------------------------------
The scheme is SciPy's default one, ``best1bin`` with dither and synchronous ("deferred")
updating: each generation every member i gets the trial ``best + F (x_r1 - x_r2)`` (F drawn from
U(0.5, 1) once per generation, r1 != r2 != i), binomial crossover with CR = 0.7 and at least one
mutated coordinate, out-of-bounds coordinates redrawn uniformly in bounds, a Latin-hypercube
initial population. It is written out here (60 lines) because the issue asks for three things
SciPy's public function cannot give without private internals or double evaluation:

- **Feasibility first** with the envelope computed in the same run as the cost. SciPy's
  ``constraints=`` evaluates the constraint function separately from the objective (every washout
  run twice); here one score gives both, and :func:`~cueing.tuning.objective.rank_key` compares
  (feasible, objective | violation) exactly as Lampinen's rules do.
- **Checkpoint and resume that lose at most one generation**: after every generation the
  population, its scores, the generation count and the generator's bit state go to a JSON file
  (temp file + rename); resuming restores all of it, so a resumed run continues bit for bit as the
  uninterrupted one would have (tested), without re-scoring the saved population.
- **Parallel scoring with per-worker data** (see :mod:`cueing.tuning.backends`).

Seeding
-------
The initial population holds the start parameters (projected into the bounds) and the
conservative set (:meth:`ParameterSpace.conservative`), which the up-front check has shown to be
feasible: so a feasible member exists from generation 0, and since selection never replaces a
feasible member by an infeasible one, **the result is feasible whenever the maneuvers passed the
check**.

Polish
------
A compass (pattern) search in the unit-scaled box from the DE's best feasible point: each
iteration scores the 2n points ``x +- s e_k`` in parallel, then the two combined moves ``x +
s sum_k d_k e_k`` and ``x + s/2 sum_k d_k e_k`` over the coordinates whose own move was feasible
and better (``d_k`` its sign), moves to the best of them all that is feasible and better, else
halves s (from 0.05 of each range down to 1/1024). Infeasible points are never accepted, so the
polish keeps feasibility. It gets a fixed share of the budget (default 25 %).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from cueing.errors import CueingError, InputError
from cueing.tuning.objective import Record, rank_key
from platforms.numbers import is_real

CHECKPOINT_FORMAT = "cueing-tune-checkpoint"
CHECKPOINT_VERSION = 1

#: DE control parameters (SciPy's defaults).
MUTATION = (0.5, 1.0)
CROSSOVER = 0.7
POLISH_STEP = 0.05
POLISH_MIN_STEP = 1.0 / 1024


class TuningInterrupted(CueingError):
    """Ctrl-C during a tune: the last complete generation is in the checkpoint (if one was asked for).

    Attributes
    ----------
    checkpoint : Path or None
    generation : int
        Generations completed and saved.
    evaluations : int
    """

    def __init__(self, message, checkpoint=None, generation=0, evaluations=0, command_line=None):
        super().__init__(message)
        self.checkpoint = checkpoint
        self.generation = generation
        self.evaluations = evaluations
        #: The message for a user of ``cueing tune`` (``--resume``, not ``resume=True``).
        self.command_line = message if command_line is None else command_line


def interrupted(template: str, *args, **kwargs) -> TuningInterrupted:
    """A :class:`TuningInterrupted` whose ``template`` says how to resume at ``{resume}``: ``resume=True``
    for the library's caller, ``--resume`` for the command line's (see ``command_line``)."""
    # replace(), not format(): the template holds the checkpoint's path, which may hold braces
    return TuningInterrupted(template.replace("{resume}", "run again with resume=True"), *args,
                             command_line=template.replace("{resume}", "run the same command again with --resume"),
                             **kwargs)


# ---------------------------------------------------------------------- checkpoint files
def fingerprint(options: dict) -> str:
    """A short hash of everything a resumed run must share with the one it continues."""
    text = json.dumps(options, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def write_checkpoint(path: Path, state: dict) -> None:
    """Write ``state`` as JSON atomically (temp file in the same directory, fsync, rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    data = json.dumps(state, allow_nan=True)
    try:
        with open(tmp, "w") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:  # Ctrl-C mid-write: the previous checkpoint stays, the partial file goes
        tmp.unlink(missing_ok=True)
        raise


#: What each part of a tune's options is, for a user who resumes with another (its API and CLI names).
_OPTION_NAMES = {"space": "the parameters searched, their bounds or fixed values (free, bounds, fixed, start; "
                          "--free, --bound, --fix, --params)",
                 "maneuvers": "the tuning maneuvers (--maneuvers, --held-out)", "platform": "the platform (--platform)",
                 "pilot": "the pilot", "weights": "the cost weights", "head": "the head position",
                 "seat": "the seat", "margin": "the margin (--margin)", "envelope": "the envelope constraint",
                 "popsize": "the population (--popsize)", "seed": "the seed (--seed)"}


def option_fingerprints(options: dict) -> dict:
    """The fingerprint of each part of ``options``, so that a mismatch can say which part differs."""
    return {key: fingerprint({key: value}) for key, value in options.items()}


def read_checkpoint(path: Path, expected_fingerprint: str, options: dict | None = None) -> dict:
    """The saved state; InputError naming the file when it is unreadable, corrupt or from other options
    (which of them, given ``options`` and a checkpoint that records its parts' fingerprints)."""
    path = Path(path)
    try:
        state = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no checkpoint to resume from (run without --resume to start afresh)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise InputError(f"{path}: corrupt checkpoint, not readable JSON ({error}); it was left untouched: "
                         "move it away to start afresh") from None
    try:
        if state.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"not a {CHECKPOINT_FORMAT} file")
        if state.get("version") != CHECKPOINT_VERSION:
            raise ValueError(f"version {state.get('version')!r}, this toolkit reads {CHECKPOINT_VERSION}")
        for key in ("generation", "evaluations", "phase", "population", "records", "rng", "history", "seed"):
            if key not in state:
                raise ValueError(f"missing {key!r}")
        population = np.asarray(state["population"], dtype=float)
        if population.ndim != 2 or len(state["records"]) != population.shape[0] or not np.all(np.isfinite(population)):
            raise ValueError("population and records do not match")
        [Record.from_dict(r) for r in state["records"]]
        np.random.Generator(np.random.PCG64()).bit_generator.state = state["rng"]
        # What restore() and the report take as they are (a hand-edited "history": 5 was a TypeError).
        for key in ("generation", "evaluations"):
            if not (isinstance(state[key], int) and not isinstance(state[key], bool) and state[key] >= 0):
                raise ValueError(f"{key!r} is not a count")
        if state["phase"] not in ("init", "de", "polish", "done"):
            raise ValueError(f"unknown phase {state['phase']!r}")
        if not (isinstance(state["history"], list) and all(isinstance(h, dict) for h in state["history"])):
            raise ValueError("'history' is not a list of entries")
        _check_counts(state, *population.shape)
        elapsed, sessions = state.get("elapsed_s"), state.get("sessions", 1)
        if elapsed is not None and not (is_real(elapsed) and math.isfinite(elapsed) and elapsed >= 0):
            raise ValueError("'elapsed_s' is not a number of seconds")
        if not (_count(sessions) and sessions >= 1):
            raise ValueError("'sessions' is not a count")
        polish = state.get("polish")
        if polish is not None:
            if not isinstance(polish, dict):
                raise ValueError("'polish' is not a polish state")
            Record.from_dict(polish["record"])
            if np.asarray(polish["center"], dtype=float).shape != population.shape[1:]:
                raise ValueError("the polish centre does not match the population")
    except (ValueError, TypeError, KeyError, AttributeError) as error:
        raise InputError(f"{path}: corrupt checkpoint ({error}); it was left untouched: move it away to start "
                         "afresh") from None
    if state.get("fingerprint") != expected_fingerprint:
        saved = state.get("option_fingerprints")
        recorded = state.get("options") if isinstance(state.get("options"), dict) else None
        differ = []
        if options is not None and isinstance(saved, dict):
            differ = [key for key, value in option_fingerprints(options).items() if saved.get(key) != value]
            if recorded is not None and "maneuvers" in differ and _same_motions(recorded.get("maneuvers"),
                                                                                options["maneuvers"]):
                differ.remove("maneuvers")  # the same motions spelt otherwise (./man/a.csv, an absolute path)
                if not differ:
                    return state
        if differ:
            which = "; ".join(_OPTION_NAMES.get(key, key) + _recorded_against(recorded, options, key)
                              for key in differ)
            what = f"other options: {which}"
        else:
            what = ("other options (maneuvers, platform, bounds, fixed parameters, seed, population, pilot or "
                    "weights)")
        raise InputError(f"{path}: the checkpoint was written by a tune with {what}; resume with the same "
                         "options, or remove the file to start afresh")
    return state


def _count(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _check_counts(state: dict, popsize: int, dimension: int) -> None:
    """ValueError unless the generations and evaluations are what the history implies.

    A search appends one history entry a generation (DE step k after ``popsize (k + 1)``
    evaluations, the initial population's included) and one a polish iteration (1 to
    ``2 dimension + 2`` evaluations: the compass points and the two combined moves), and its
    evaluations are those of its last entry. A hand-set ``evaluations: 1000000`` ended the search
    at once and was reported as spent.
    """
    history = state["history"]
    phases = [h.get("phase") for h in history]
    de = [h for h in history if h.get("phase") == "de"]
    polish = [h for h in history if h.get("phase") == "polish"]
    if phases != ["de"] * len(de) + ["polish"] * len(polish):
        raise ValueError("the history is not DE generations followed by polish iterations")
    for k, h in enumerate(de):
        if h.get("step") != k or h.get("evaluations") != popsize * (k + 1):
            raise ValueError(f"history entry {k} (DE generation {h.get('step')!r}) records {h.get('evaluations')!r} "
                             f"evaluations; generation {k} of a population of {popsize} makes {popsize * (k + 1)}")
    last = de[-1]["evaluations"] if de else 0
    for k, h in enumerate(polish, start=1):
        spent = h.get("evaluations")
        if h.get("step") != k or not (_count(spent) and 1 <= spent - last <= 2 * dimension + 2):
            raise ValueError(f"history entry {len(de) + k - 1} (polish iteration {h.get('step')!r}) records "
                             f"{spent!r} evaluations after {last}; an iteration makes 1 to {2 * dimension + 2}")
        last = spent
    generation = len(de) - 1 if de else 0
    if state["generation"] != generation:
        raise ValueError(f"'generation' is {state['generation']}, but the history holds {generation} DE generations")
    if state["evaluations"] != last:
        raise ValueError(f"'evaluations' is {state['evaluations']}, but the history ends at {last} evaluations")
    if state["phase"] != "init" and not de:
        raise ValueError(f"phase {state['phase']!r} with no generation in the history")
    if state["phase"] == "init" and history:
        raise ValueError("phase 'init' with a history")


def _same_motions(recorded, now) -> bool:
    """Whether two ``[[name, motion hash], ...]`` lists hold the same motions in the same order,
    however their names are spelt (a path relative to another directory, or absolute)."""
    try:
        return [h for _, h in recorded] == [h for _, h in now]
    except (TypeError, ValueError):
        return False


#: What :func:`_recorded_against` shows for an entry one side does not have.
_ABSENT = object()


def _show(value, width: int = 60) -> str:
    if value is _ABSENT:
        return "absent"
    text = json.dumps(value, sort_keys=True, default=str)
    return text if len(text) <= width else text[: width - 3] + "..."


def _leaves(value, prefix: str = "") -> dict:
    """``{"a.b": leaf}`` of nested dicts (lists are leaves)."""
    if isinstance(value, dict) and value:
        out = {}
        for key, item in value.items():
            out.update(_leaves(item, f"{prefix}.{key}" if prefix else str(key)))
        return out
    return {prefix: value}


def _recorded_against(recorded, options, key: str, most: int = 3) -> str:
    """" (recorded X, now Y)" for one differing part of the options, its first few differing entries
    named; "" when the checkpoint did not record its options (written before they were)."""
    if recorded is None or options is None or key not in options:
        return ""
    then, now = recorded.get(key), json.loads(json.dumps(options[key], default=str))
    if key == "maneuvers" and isinstance(then, list):
        then, now = [m[0] if isinstance(m, list) and m else m for m in then], [m[0] for m in now]
        return f" (recorded {_show(then)}, now {_show(now)})" if then != now else \
            " (the same names, other motion data)"
    a, b = _leaves(then), _leaves(now)
    changed = [k for k in sorted(set(a) | set(b)) if a.get(k, _ABSENT) != b.get(k, _ABSENT)]
    if changed == [""]:
        return f" (recorded {_show(then)}, now {_show(now)})"
    parts = [f"{k}: recorded {_show(a.get(k, _ABSENT), 30)}, now {_show(b.get(k, _ABSENT), 30)}"
             for k in changed[:most]]
    more = f"; {len(changed) - most} more" if len(changed) > most else ""
    return f" ({'; '.join(parts)}{more})"


# ---------------------------------------------------------------------- progress
class Progress:
    """One line per generation on stderr: a bar, the evaluations, the best cost, elapsed and time left."""

    def __init__(self, budget: int, enabled=True, stream=None):
        self.budget = budget
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.n0 = None

    def __call__(self, phase: str, step: int, evaluations: int, best: Record, feasible: int, population: int):
        if not self.enabled:
            return
        if callable(self.enabled):
            self.enabled(phase=phase, step=step, evaluations=evaluations, best=best, feasible=feasible)
            return
        elapsed = time.perf_counter() - self.t0
        if self.n0 is None:
            self.n0 = (evaluations, elapsed)
        done = min(1.0, evaluations / self.budget) if self.budget else 1.0
        n_done, t_done = evaluations - self.n0[0], elapsed - self.n0[1]
        left = (self.budget - evaluations) * t_done / n_done if n_done > 0 else math.nan
        bar = "#" * int(round(24 * done)) + "." * (24 - int(round(24 * done)))
        cost = f"{best.objective:.4f}" if best.feasible else f"infeasible (violation {best.violation:.3g})"
        eta = f"{left:4.0f}s" if math.isfinite(left) else "   ?"
        print(f"tune [{bar}] {phase} {step:>3}  evals {evaluations:>5}/{self.budget}  best {cost}  "
              f"feasible {feasible}/{population}  {elapsed:5.0f}s elapsed, {eta} left", file=self.stream, flush=True)


# ---------------------------------------------------------------------- the search
class Search:
    """The state machine of one tune: DE generations, then polish iterations; checkpointable.

    Parameters
    ----------
    space : ParameterSpace
    backend
        ``map(xs) -> list[Record]``.
    budget : int
        Candidate evaluations in all (each scores every tuning maneuver).
    popsize : int
        Members of the DE population.
    seed : int
    polish : float
        Share of the budget for the polish.
    seeds : list of ndarray
        Vectors put in the initial population (the start and the conservative set).
    checkpoint : Path or None
    options : dict
        What the fingerprint is made of.
    progress : Progress
    time_limit : float or None
        Seconds after which no new generation or polish iteration starts (the result is then not
        reproducible from the seed: it depends on the machine).
    """

    def __init__(self, space, backend, budget, popsize, seed, polish, seeds, checkpoint, options, progress,
                 time_limit=None):
        self.space, self.backend = space, backend
        self.budget, self.popsize, self.seed = int(budget), int(popsize), int(seed)
        self.polish_budget = int(round(polish * self.budget))
        self.de_budget = self.budget - self.polish_budget
        self.seeds = [space.unit(s) for s in seeds]
        self.checkpoint = Path(checkpoint) if checkpoint is not None else None
        self.fingerprint = fingerprint(options)
        self.option_fingerprints = option_fingerprints(options)
        # as JSON reads them back: what a refused resume shows as recorded
        self.options = json.loads(json.dumps(options, default=str))
        self.progress = progress
        self.time_limit = time_limit
        self.t0 = time.perf_counter()
        self.rng = np.random.default_rng(self.seed)
        self.generation = 0
        self.evaluations = 0
        self.phase = "init"
        self.population = None
        self.records: list[Record] = []
        self.history: list[dict] = []
        self.polish_state = None
        self.stopped = None
        # Search seconds of the sessions before a resume, as their checkpoints recorded (None:
        # written before it was recorded), and the sessions so far, this one included.
        self.earlier_s = 0.0
        self.sessions = 1
        self.saved = (0, 0, "init")  # (generation, evaluations, phase) of the last checkpoint written

    # -- state -----------------------------------------------------------------------------
    def state(self) -> dict:
        return {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "fingerprint": self.fingerprint,
                "option_fingerprints": self.option_fingerprints, "options": self.options,
                "seed": self.seed, "generation": self.generation, "evaluations": self.evaluations,
                "phase": self.phase, "population": self.population.tolist(),
                "records": [r.as_dict() for r in self.records], "rng": self.rng.bit_generator.state,
                "history": self.history, "polish": self.polish_state, "popsize": self.popsize,
                "elapsed_s": None if self.earlier_s is None else round(self.elapsed(), 3), "sessions": self.sessions}

    def restore(self, state: dict) -> None:
        self.generation, self.evaluations = int(state["generation"]), int(state["evaluations"])
        self.phase = state["phase"]
        self.population = np.asarray(state["population"], dtype=float)
        self.records = [Record.from_dict(r) for r in state["records"]]
        self.rng.bit_generator.state = state["rng"]
        self.history = list(state["history"])
        self.polish_state = state.get("polish")
        self.earlier_s = state.get("elapsed_s", None)
        self.sessions = state.get("sessions", 1) + 1

    def elapsed(self) -> float:
        """Search seconds so far, over every session (this one's alone when the earlier ones' are unknown)."""
        return (self.earlier_s or 0.0) + time.perf_counter() - self.t0

    def save(self) -> None:
        if self.checkpoint is not None:
            write_checkpoint(self.checkpoint, self.state())
            self.saved = (self.generation, self.evaluations, self.phase)

    # -- helpers ---------------------------------------------------------------------------
    def _score(self, units) -> list[Record]:
        xs = [self.space.scale(u) for u in units]
        records = self.backend.map(xs)
        self.evaluations += len(records)
        return records

    def best_index(self) -> int:
        return min(range(len(self.records)), key=lambda i: rank_key(self.records[i].violation,
                                                                   self.records[i].objective))

    @property
    def best(self) -> Record:
        if self.phase in ("polish", "done") and self.polish_state is not None:
            return Record.from_dict(self.polish_state["record"])
        return self.records[self.best_index()]

    def _report(self, phase, step):
        best = self.best
        feasible = sum(r.feasible for r in self.records)
        self.history.append({"phase": phase, "step": step, "evaluations": self.evaluations,
                             "elapsed_s": round(self.elapsed(), 3),
                             "best_objective": best.objective if best.feasible else None,
                             "best_violation": best.violation, "feasible": feasible,
                             "population": len(self.records)})
        self.progress(phase, step, self.evaluations, best, feasible, len(self.records))

    def _out_of_time(self) -> bool:
        if self.time_limit is not None and time.perf_counter() - self.t0 > self.time_limit:
            self.stopped = "time limit"
            return True
        return False

    # -- phases ----------------------------------------------------------------------------
    def _initialise(self) -> None:
        n, P = self.space.dimension, self.popsize
        # Latin hypercube: one sample per stratum and dimension, strata shuffled per dimension.
        strata = np.argsort(self.rng.random((P, n)), axis=0)
        pop = (strata + self.rng.random((P, n))) / P
        for k, s in enumerate(self.seeds[:P]):
            pop[k] = s
        self.population = pop
        self.records = self._score(pop)
        self.phase = "de"
        self._report("de", 0)
        self.save()

    def _generation(self) -> None:
        P, n = self.population.shape
        best = self.best_index()
        F = self.rng.uniform(*MUTATION)
        trials = np.empty_like(self.population)
        for i in range(P):
            candidates = [j for j in range(P) if j != i]
            r1, r2 = self.rng.choice(candidates, 2, replace=False)
            mutant = self.population[best] + F * (self.population[r1] - self.population[r2])
            cross = self.rng.random(n) < CROSSOVER
            cross[self.rng.integers(n)] = True
            trial = np.where(cross, mutant, self.population[i])
            out = (trial < 0) | (trial > 1)
            if out.any():
                trial[out] = self.rng.random(int(out.sum()))
            trials[i] = trial
        records = self._score(trials)
        for i, rec in enumerate(records):
            old = self.records[i]
            if rank_key(rec.violation, rec.objective) <= rank_key(old.violation, old.objective):
                self.population[i] = trials[i]
                self.records[i] = rec
        self.generation += 1
        self._report("de", self.generation)
        self.save()

    def _start_polish(self) -> None:
        i = self.best_index()
        self.polish_state = {"center": self.population[i].tolist(), "record": self.records[i].as_dict(),
                             "step": POLISH_STEP, "iteration": 0, "start_evaluations": self.evaluations}
        self.phase = "polish" if self.records[i].feasible and self.polish_budget > 0 else "done"

    def _polish_iteration(self) -> None:
        st = self.polish_state
        center, step = np.asarray(st["center"]), st["step"]
        left = self.budget - self.evaluations
        points = []
        for k in range(center.size):
            for sign in (1.0, -1.0):
                p = center.copy()
                p[k] = min(1.0, max(0.0, p[k] + sign * step))
                if p[k] != center[k]:
                    points.append(p)
        points = points[:left]
        if not points:
            self.phase = "done"
            return
        records = self._score(points)
        here = Record.from_dict(st["record"])
        # The combined moves: every coordinate that improved alone, at once, at the step and at
        # half of it (two points, one round on two workers). A compass search moves along one
        # coordinate an iteration; the tune's objective is nearly separable near its optimum.
        combined = self._combined_moves(center, step, points, records, here)[:self.budget - self.evaluations]
        if combined:
            points = points + combined
            records = records + self._score(combined)
        best_k = min(range(len(records)), key=lambda k: rank_key(records[k].violation, records[k].objective))
        r = records[best_k]
        if r.feasible and rank_key(r.violation, r.objective) < rank_key(here.violation, here.objective):
            st["center"], st["record"] = points[best_k].tolist(), r.as_dict()
        else:
            st["step"] = step / 2
        st["iteration"] += 1
        if st["step"] < POLISH_MIN_STEP or self.evaluations >= self.budget:
            self.phase = "done"
        self._report("polish", st["iteration"])
        self.save()

    @staticmethod
    def _combined_moves(center, step, points, records, here) -> list:
        """The points ``center + f step sum_k d_k e_k`` for ``f`` 1 and 1/2, ``d_k`` the sign of
        the compass move along coordinate ``k`` that is feasible and better than ``here`` (the
        better of the two when both are); [] when fewer than two coordinates improved."""
        here_key = rank_key(here.violation, here.objective)
        best = {}
        for p, rec in zip(points, records):
            key = rank_key(rec.violation, rec.objective)
            if not rec.feasible or key >= here_key:
                continue
            k = int(np.flatnonzero(p != center)[0])
            if k not in best or key < best[k][0]:
                best[k] = (key, np.sign(p[k] - center[k]))
        if len(best) < 2:
            return []
        direction = np.zeros_like(center)
        for k, (_, sign) in best.items():
            direction[k] = sign
        return [np.clip(center + f * step * direction, 0.0, 1.0) for f in (1.0, 0.5)]

    def run(self, resume_state: dict | None = None) -> Record:
        """Run to the end of the budget (or the time limit); returns the best record."""
        if resume_state is not None:
            self.restore(resume_state)
            self.saved = (self.generation, self.evaluations, self.phase)
        try:
            if self.phase == "init":
                self._initialise()
            while self.phase == "de":
                if self.evaluations + self.popsize > self.de_budget or self._out_of_time():
                    self._start_polish()
                    break
                self._generation()
            while self.phase == "polish":
                if self._out_of_time():
                    self.phase = "done"
                    break
                self._polish_iteration()
            self.phase = "done"
            self.save()
        except KeyboardInterrupt:
            # Only consistent states are saved (after a whole generation or polish step), so the
            # checkpoint on disk is the last complete one: at most the generation in flight is lost.
            self.backend.close(cancel=True)
            generation, evaluations, phase = self.saved
            where = (f"the checkpoint {self.checkpoint} holds {evaluations} evaluations ({phase} generation "
                     f"{generation}); {{resume}} to continue" if self.checkpoint is not None
                     else "no checkpoint was asked for, so the run is lost")
            raise interrupted(f"interrupted; {where}", self.checkpoint, generation, evaluations) from None
        return self.best
