"""Tuning: feasibility first, real washout kept, reproducible, resumable, parallel, bad input named."""

import argparse
import json
import math
import os
import re
import signal
import sys
import time

import numpy as np
import pytest

from cueing import STANDARD_GRAVITY, HeadMotion, InputError
from cueing.tuning import ParameterSpace, Record, TuneResult, TuningInterrupted, rank_key, tune
from cueing.tuning.cli import add_tune_arguments, tune_command
from cueing.tuning.driver import resolve_free
from cueing.tuning.search import Progress, Search, read_checkpoint
from cueing.washout import ClassicalParams, ClassicalWashout, TiltChannel
from platforms import PoseTrajectory, load_platform

G = STANDARD_GRAVITY
PLATFORM = load_platform("hexapod-1.2m")
DT = 0.01


def _motion(duration, fx=None, fy=None, wz=None):
    t = np.arange(0.0, duration, DT)
    f = np.zeros((t.size, 3))
    f[:, 2] = -G
    w = np.zeros((t.size, 3))
    if fx is not None:
        f[:, 0] = fx(t)
    if fy is not None:
        f[:, 1] = fy(t)
    if wz is not None:
        w[:, 2] = wz(t)
    return HeadMotion(t, f, w)


def _step(t, amplitude, on, off):
    """A smoothed rectangular pulse (0.5-s cosine ramps)."""
    ramp = lambda x: np.clip(x / 0.5, 0.0, 1.0)  # noqa: E731
    return amplitude * (0.5 - 0.5 * np.cos(np.pi * ramp(t - on))) * (0.5 - 0.5 * np.cos(np.pi * ramp(off - t)))


# Two short maneuvers: a sustained 2 m/s^2 surge acceleration (held 6 s, a sustained cue that a
# filter without washout would follow off the end of the legs) and a sway doublet.
SURGE = _motion(12.0, fx=lambda t: _step(t, 2.0, 1.0, 7.0))
SWAY = _motion(8.0, fy=lambda t: _step(t, 1.5, 1.0, 2.5) - _step(t, 1.5, 3.0, 4.5))
SMALL = {"surge-hold": SURGE, "sway-doublet": SWAY}
FREE = ["sway.gain", "sway.hp_omega"]
QUIET = dict(progress=False, workers=1)
# The defaults tilt at 3 deg/s, above the 2-deg/s canal threshold a tune must respect; tests that
# compare against the start use a start that obeys it.
START = ClassicalParams(tilt=TiltChannel(rate_limit=math.radians(2.0)))


def _desired_use(params, motion):
    washout = ClassicalWashout(params, PLATFORM, DT)
    washout.run(motion)
    report = PLATFORM.check(PoseTrajectory(motion.t, washout.last_desired_pose))
    return max(report.stroke_use.max(), report.speed_use.max(), report.acceleration_use.max())


@pytest.fixture(scope="module")
def small_tune():
    return tune(SMALL, free=FREE, budget=48, popsize=8, seed=3, start=START, **QUIET)


# ---------------------------------------------------------------------- the required test
def test_perception_only_tune_removes_washout_and_the_envelope_keeps_it():
    """A perception-only cost drives the surge break frequency to its lower bound (no washout);
    with the envelope constraint the tuned filter keeps real washout and stays inside."""
    lower = 0.2
    # No tilt coordination: the surge channel is the only cue of the sustained force.
    common = dict(free=["surge.gain", "surge.hp_omega"], bounds={"surge.hp_omega": (lower, 5.0)}, fixed={"tilt.gain": 0.0}, budget=60,
                  popsize=10, seed=1, **QUIET)
    free_run = tune({"surge-hold": SURGE}, envelope=False, **common)
    constrained = tune({"surge-hold": SURGE}, **common)
    assert free_run.params.surge.hp_omega == pytest.approx(lower, abs=0.05)
    # ...which the platform cannot follow: far beyond the legs before the limiter.
    assert _desired_use(free_run.params, SURGE) > 1.5
    assert constrained.feasible
    assert constrained.params.surge.hp_omega > 3 * lower
    use = _desired_use(constrained.params, SURGE)
    assert use <= 0.98 + 1e-9
    assert constrained.after["surge-hold"]["limited_samples"] == 0
    # On the real platform the boundless tune is held in by the limiter alone.
    assert free_run.after["surge-hold"]["limited_samples"] > 0
    assert constrained.after["surge-hold"]["envelope"]["ok"] and not free_run.after["surge-hold"]["envelope"]["ok"]


# ---------------------------------------------------------------------- the search itself
def test_small_tune_is_reproducible_feasible_and_not_worse(small_tune):
    again = tune(SMALL, free=FREE, budget=48, popsize=8, seed=3, start=START, **QUIET)
    assert again.params == small_tune.params
    assert again.history == [dict(h, elapsed_s=again.history[i]["elapsed_s"]) for i, h in enumerate(small_tune.history)]
    other = tune(SMALL, free=FREE, budget=48, popsize=8, seed=4, start=START, **QUIET)
    assert other.params != small_tune.params
    assert small_tune.feasible
    assert small_tune.objective_after <= small_tune.objective_before
    for name in SMALL:
        assert small_tune.after[name]["envelope"]["ok"]
        assert small_tune.after[name]["limited_samples"] == 0
    assert small_tune.evaluations <= 48
    # only the free parameters moved
    p, s = small_tune.params, small_tune.start
    assert (p.surge, p.heave, p.roll, p.tilt) == (s.surge, s.heave, s.roll, s.tilt)
    assert small_tune.objective_after < 0.95  # a real improvement, inside the bounds
    assert small_tune.options["at_bounds"] == {}


class _Toy:
    """A backend on a 2-D toy: objective (x0 - 0)^2 + x1, infeasible (violation 0.5 - x0) for x0 < 0.5.

    The infeasible half holds the lowest objectives, so a penalty-free "cost first" search would
    end there; feasibility first must not."""

    workers = 1
    name = "toy"

    def map(self, xs):
        out = []
        for x in xs:
            violation = max(0.0, 0.5 - x[0])
            out.append(Record(x=list(x), violation=violation, objective=(x[0] ** 2 + x[1]) if violation == 0 else math.inf,
                              costs=None, use=[0.0], worst=["stroke"], limited=[0]))
        return out

    def close(self, cancel=False):
        pass


def test_feasibility_first_never_returns_an_infeasible_best():
    bounds = {"surge.gain": (0.0, 1.0), "surge.hp_omega": (0.2, 1.0)}
    space = ParameterSpace(bounds=bounds, fixed=resolve_free(ClassicalParams(), free=[], bounds=bounds))
    assert space.free == ("surge.gain", "surge.hp_omega")
    # Seed only infeasible members but one barely feasible one.
    search = Search(space, _Toy(), budget=200, popsize=10, seed=0, polish=0.2,
                    seeds=[np.array([0.0, 0.2]), np.array([0.05, 0.2]), np.array([0.99, 1.0])],
                    checkpoint=None, options={}, progress=Progress(200, False))
    best = search.run()
    assert best.feasible and best.x[0] >= 0.5
    assert best.objective == pytest.approx(0.25 + 0.2, abs=0.02)
    # the order itself: any feasible beats any infeasible, infeasible ones by violation
    assert rank_key(0.0, 1e12) < rank_key(1e-9, 0.0)
    assert rank_key(0.1, math.inf) < rank_key(0.2, math.inf)


class _Bowl:
    """A backend on a separable bowl, sum_k (x_k - 0.4)^2, feasible everywhere (x in the unit box)."""

    workers = 1
    name = "bowl"

    def map(self, xs):
        return [Record(x=list(x), violation=0.0, objective=float(np.sum((np.asarray(x) - 0.4) ** 2)), costs=None,
                       use=[0.0], worst=["stroke"], limited=[0]) for x in xs]

    def close(self, cancel=False):
        pass


def test_the_polish_moves_every_improving_coordinate_at_once():
    names = ("surge.gain", "sway.gain", "heave.gain", "roll.gain", "pitch.gain", "yaw.gain")
    bounds = {n: (0.0, 1.0) for n in names}
    space = ParameterSpace(bounds=bounds, fixed=resolve_free(ClassicalParams(), free=[], bounds=bounds))
    search = Search(space, _Bowl(), budget=1000, popsize=5, seed=0, polish=0.5, seeds=[], checkpoint=None,
                    options={}, progress=Progress(1000, False))
    # Three polish steps (0.05) from the bottom in every coordinate.
    center = np.full(6, 0.25)
    search.polish_state = {"center": center.tolist(), "record": _Bowl().map([center])[0].as_dict(),
                           "step": 0.05, "iteration": 0, "start_evaluations": 0}
    search.phase = "polish"
    for _ in range(3):
        search._polish_iteration()
    # A compass search alone would have moved three of the 18 steps; each iteration scores the
    # 12 compass points and the two combined moves.
    np.testing.assert_allclose(search.polish_state["center"], 0.4, atol=1e-12)
    assert search.evaluations == 3 * (12 + 2) and search.polish_state["step"] == 0.05
    search._polish_iteration()  # at the bottom: nothing improves, so the step halves
    assert search.polish_state["step"] == 0.025 and search.evaluations == 3 * 14 + 12


# ---------------------------------------------------------------------- checkpoint, resume, Ctrl-C
def _interrupt_at(generation):
    def progress(phase, step, **_):
        if phase == "de" and step == generation:
            raise KeyboardInterrupt
    return progress


def test_resume_continues_the_interrupted_run_exactly(tmp_path):
    ck = tmp_path / "ck.json"
    kw = dict(free=FREE, budget=56, popsize=8, seed=5, workers=1)
    whole = tune(SMALL, progress=False, **kw)
    with pytest.raises(TuningInterrupted) as stop:
        tune(SMALL, progress=_interrupt_at(3), checkpoint=ck, **kw)
    assert stop.value.generation == 2 and stop.value.checkpoint == ck  # generation 3 was in flight: lost
    saved = json.loads(ck.read_text())
    assert saved["generation"] == 2 and saved["phase"] == "de"
    resumed = tune(SMALL, progress=False, checkpoint=ck, resume=True, **kw)
    assert resumed.params == whole.params
    assert resumed.generations == whole.generations and resumed.evaluations == whole.evaluations
    assert resumed.options["resumed_from_generation"] == 2
    best_saved = min(r["objective"] for r in saved["records"] if r["violation"] == 0)
    assert resumed.objective_after <= best_saved + 1e-12


def test_a_resumed_tune_reports_the_time_of_every_session(tmp_path):
    # The elapsed time after a resume was the last session's alone.
    ck = tmp_path / "ck.json"
    kw = dict(free=FREE, budget=40, popsize=5, seed=5, workers=1)

    def slow_then_interrupt(phase, step, **_):
        if phase == "de" and step == 1:
            time.sleep(1.0)  # a first session whose search took a second or more
        if phase == "de" and step == 3:
            raise KeyboardInterrupt

    with pytest.raises(TuningInterrupted):
        tune(SMALL, progress=slow_then_interrupt, checkpoint=ck, **kw)
    saved = json.loads(ck.read_text())
    assert saved["elapsed_s"] >= 1.0 and saved["sessions"] == 1
    resumed = tune(SMALL, progress=False, checkpoint=ck, resume=True, **kw)
    this = resumed.options["elapsed_this_session_s"]
    assert resumed.options["sessions"] == 2 and resumed.options["earlier_sessions_s"] == saved["elapsed_s"]
    assert resumed.elapsed_s == pytest.approx(saved["elapsed_s"] + this, abs=1e-3) and resumed.elapsed_s >= 1.0 + this
    assert resumed.time_text() == f"{resumed.elapsed_s:.0f} s over 2 sessions ({this:.0f} s this one)"
    # The history's times run on over the sessions.
    assert [h["elapsed_s"] for h in resumed.history] == sorted(h["elapsed_s"] for h in resumed.history)
    # A checkpoint written before the time was recorded: this session's, said to be.
    ck.write_text(json.dumps({k: v for k, v in saved.items() if k not in ("elapsed_s", "sessions")}))
    old = tune(SMALL, progress=False, checkpoint=ck, resume=True, **kw)
    assert old.options["earlier_sessions_s"] is None and old.elapsed_s == old.options["elapsed_this_session_s"]
    assert "s this session (session 2; the earlier sessions' time was not recorded)" in old.time_text()


def test_the_summary_says_what_the_search_did_and_that_the_time_limit_stopped_it(small_tune, tmp_path, capsys):
    # "13 DE generations and a polish" when no polish had run, and the terminal never said that the
    # time limit had stopped the search (report.md only: "Status: time limit").
    from cueing.tuning.report import write_report

    iterations = sum(h["phase"] == "polish" for h in small_tune.history)
    assert iterations > 0 and small_tune.status == "finished" and small_tune.stop_text() == ""
    assert small_tune.search_text() == (f"{small_tune.evaluations} evaluations in {small_tune.generations} DE "
                                        f"generations and a polish of {iterations} iterations")
    out = tmp_path / "tune"
    argv = ["--maneuvers", "seed-lateral-aircraft", "--budget", "2000", "--popsize", "5", "--workers", "1",
            "--free", "sway.gain", "--out", str(out), "--quiet", "--time-limit", "0.001"]
    assert tune_command(_args(*argv)) == 0
    printed = capsys.readouterr().out
    result = TuneResult.load(out)
    assert result.status == "time limit" and result.evaluations < 2000
    assert not any(h["phase"] == "polish" for h in result.history)
    assert (f"The time limit of 0.001 s stopped the search after {result.evaluations} of the budget's 2000 "
            "evaluations: the result depends on the machine.") in printed
    assert "and no polish (the time limit stopped the search before it)" in printed
    text = (out / "report.md").read_text()
    assert "and a polish" not in text and "no polish (the time limit stopped the search before it)" in text
    assert "Status: time limit (the time limit of 0.001 s stopped the search after" in text
    # Its report from the result saved: the same words.
    assert "no polish (the time limit" in write_report(result, tmp_path / "again").read_text()


def test_ctrl_c_after_the_search_keeps_it_and_resume_only_evaluates_it(tmp_path, monkeypatch):
    # Ctrl-C while the finished search's result was evaluated (seconds after minutes of search) was
    # a raw KeyboardInterrupt: the checkpoint held the search, but nothing said so.
    from cueing.tuning import driver

    ck = tmp_path / "ck.json"
    kw = dict(free=FREE, budget=20, popsize=5, seed=5, workers=1, progress=False)
    whole = tune(SMALL, **kw)
    evaluate_all = driver._evaluate_all

    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(driver, "_evaluate_all", interrupted)
    with pytest.raises(TuningInterrupted, match=r"after the search.*ck\.json.*without searching again") as stop:
        tune(SMALL, checkpoint=ck, **kw)
    assert stop.value.evaluations == whole.evaluations and json.loads(ck.read_text())["phase"] == "done"
    monkeypatch.setattr(driver, "_evaluate_all", evaluate_all)
    resumed = tune(SMALL, checkpoint=ck, resume=True, **kw)
    assert resumed.params == whole.params and resumed.evaluations == whole.evaluations
    assert resumed.after == whole.after


def test_corrupt_or_foreign_checkpoint_is_named_and_left_alone(tmp_path):
    ck = tmp_path / "ck.json"
    ck.write_text('{"format": "cueing-tune-checkpoint", "version": 1, "generation": 3, "popul')
    before = ck.read_text()
    with pytest.raises(InputError, match="ck.json.*corrupt"):
        tune(SMALL, free=FREE, budget=20, popsize=5, checkpoint=ck, resume=True, **QUIET)
    assert ck.read_text() == before
    tune(SMALL, free=FREE, budget=20, popsize=5, checkpoint=ck, seed=1, **QUIET)
    with pytest.raises(InputError, match=r"other options: the seed \(--seed\) \(recorded 1, now 2\); resume with the"):
        tune(SMALL, free=FREE, budget=20, popsize=5, checkpoint=ck, seed=2, resume=True, **QUIET)
    with pytest.raises(InputError, match=r"other options: the parameters searched.*--params\) \(.*\); the seed \("):
        tune(SMALL, free=FREE[:-1], budget=20, popsize=5, checkpoint=ck, seed=2, resume=True, **QUIET)
    saved = json.loads(ck.read_text())
    # Hand damage that restore() would have met as a TypeError or a KeyError, past the checks.
    for key, value, why in (("population", saved["population"][:-1], "population and records do not match"),
                            ("history", 5, "'history' is not a list of entries"),
                            ("history", [5], "'history' is not a list of entries"),
                            ("generation", "3", "'generation' is not a count"),
                            ("evaluations", -1, "'evaluations' is not a count"),
                            ("phase", "searching", "unknown phase 'searching'"),
                            ("polish", 7, "'polish' is not a polish state"),
                            ("polish", {"center": [0.5]}, "'record'")):
        ck.write_text(json.dumps({**saved, key: value}))
        with pytest.raises(InputError, match=rf"ck.json: corrupt checkpoint \({re.escape(why)}"):
            read_checkpoint(ck, saved["fingerprint"])
    # Counts the checkpoint itself contradicts: 10**6 evaluations ended the search at once and were
    # reported as spent. DE generation k follows 5 (k + 1) evaluations; the history's last entry is the count.
    spent, de = saved["history"][-1]["evaluations"], [h for h in saved["history"] if h["phase"] == "de"]
    assert saved["phase"] == "done" and len(de) >= 2 and de[1]["evaluations"] == 10
    history = json.loads(json.dumps(saved["history"]))
    history[1]["evaluations"] = 11
    for damage, why in (({"evaluations": 10**6}, f"'evaluations' is 1000000, but the history ends at {spent} "),
                        ({"evaluations": 10**6, "history": saved["history"] + [dict(saved["history"][-1],
                                                                                      evaluations=10**6)]},
                         f"history entry {len(saved['history'])} (polish iteration"),
                        ({"generation": len(de) + 5}, f"'generation' is {len(de) + 5}, but the history holds "
                                                      f"{len(de) - 1} DE generations"),
                        ({"history": history}, "history entry 1 (DE generation 1) records 11 evaluations; generation "
                                               "1 of a population of 5 makes 10")):
        ck.write_text(json.dumps({**saved, **damage}))
        text = ck.read_text()
        with pytest.raises(InputError, match=rf"ck.json: corrupt checkpoint \({re.escape(why)}.*left untouched"):
            tune(SMALL, free=FREE, budget=20, popsize=5, checkpoint=ck, seed=1, resume=True, **QUIET)
        assert ck.read_text() == text


def test_resume_takes_the_same_motion_files_however_their_paths_are_spelt(tmp_path, monkeypatch):
    # The options were compared literally: ./man/sway.csv, man/sway.csv and the absolute path were
    # "other options", and the refusal showed no recorded value, only that the maneuvers differed.
    from cueing.io import write_motion

    (tmp_path / "man").mkdir()
    write_motion(tmp_path / "man" / "sway.csv", SWAY)
    write_motion(tmp_path / "man" / "surge.csv", SURGE)
    monkeypatch.chdir(tmp_path)
    ck = tmp_path / "ck.json"
    kw = dict(free=FREE, budget=40, popsize=5, seed=5, workers=1)
    whole = tune(["man/sway.csv"], progress=False, **kw)
    with pytest.raises(TuningInterrupted):
        tune(["man/sway.csv"], progress=_interrupt_at(2), checkpoint=ck, **kw)
    saved = ck.read_text()
    for spelt in ("./man/sway.csv", str(tmp_path / "man" / "sway.csv")):
        ck.write_text(saved)
        resumed = tune([spelt], progress=False, checkpoint=ck, resume=True, **kw)
        assert resumed.params == whole.params and resumed.evaluations == whole.evaluations
        assert resumed.tuning == [spelt]
    # Another motion, and another seed: refused, naming what was recorded and what is asked now.
    ck.write_text(saved)
    with pytest.raises(InputError, match=r"other options: the tuning maneuvers \(--maneuvers, --held-out\) "
                                         r'\(recorded \["man/sway.csv"\], now \["man/surge.csv"\]\); '
                                         r"the seed \(--seed\) \(recorded 5, now 6\); resume with the same"):
        tune(["man/surge.csv"], progress=False, checkpoint=ck, resume=True, **dict(kw, seed=6))
    with pytest.raises(InputError, match=r"the parameters searched.*\(fixed.sway.hp_omega: recorded absent, now 0.4; "
                                         r"free.sway.hp_omega: recorded \[.*\], now absent; "):
        tune(["man/sway.csv"], progress=False, checkpoint=ck, resume=True, **dict(kw, free=FREE[:1],
                                                                                   fixed={"sway.hp_omega": 0.4}))
    assert ck.read_text() == saved


def test_an_interrupted_cli_tune_says_how_to_resume_on_the_command_line(tmp_path, monkeypatch, capsys):
    # "run again with resume=True (cueing tune --resume)": the library's argument, to a user of the command.
    from cueing.tuning import driver

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(driver, "_evaluate_all", interrupt)
    argv = ["--maneuvers", "seed-lateral-aircraft", "--budget", "10", "--popsize", "5", "--workers", "1",
            "--free", "sway.gain", "--out", str(tmp_path / "tune"), "--quiet"]
    assert tune_command(_args(*argv)) == 130
    err = capsys.readouterr().err
    assert "run the same command again with --resume to evaluate its result" in err and "resume=True" not in err
    with pytest.raises(TuningInterrupted, match=r"run again with resume=True to evaluate") as stop:
        tune(SMALL, free=FREE, budget=10, popsize=5, checkpoint=tmp_path / "ck.json", **QUIET)
    assert "--resume" not in str(stop.value)


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, match", [
    (dict(free=["surge.gian"]), "unknown parameter 'surge.gian'.*surge.gain"),
    (dict(bounds={"sway.hp_omega": (3.0, 1.0)}), "sway.hp_omega: lower bound 3 is above the upper bound 1"),
    (dict(fixed={"surge.hp_omega": -1.0}), "surge.hp_omega.*> 0"),
    (dict(bounds={"tilt.rate_limit": (0.001, math.radians(5))}), "rotation threshold"),
    (dict(free=["surge.gain"], fixed={"surge.gain": 0.5}), "surge.gain"),
    (dict(bounds={"tilt.pivot": (0.5, 1.5)}), r"tilt.pivot: expected a finite value >= 0 and <= 1 "),
    (dict(fixed={"tilt.angle_limit": math.pi / 2}), r"tilt.angle_limit: expected a finite value > 0 and < 1.5708"),
    # Raw errors, or accepted: a time limit of 0 or -1 stopped the search early, nan was ignored.
    (dict(polish="a"), r"polish: expected a finite number \[-\], got 'a'"),
    (dict(margin="2 %"), r"margin: expected a finite number \[-\], got '2 %'"),
    (dict(time_limit=-1.0), r"time_limit: expected a finite value > 0, got -1.0"),
    (dict(time_limit=math.nan), r"time_limit: expected a finite value > 0"),
    (dict(scheduler="foo"), r"scheduler: could not reach the Dask scheduler at 'foo'"),
    # Raw TypeErrors and ValueErrors from inside the tune (the last two were caught already).
    (dict(bounds=[("surge.gain", (0.3, 0.4)), ("surge.gain",)]), r"bounds: expected a dict .* got list"),
    (dict(free=5), r"free: expected a parameter name, a list of names or 'all', got 5"),
    (dict(free=[5]), r"free: unknown parameter 5 of the classical washout"),
    (dict(bounds="x"), r"bounds: expected a dict \{parameter name: ...\} or None, got str"),
    (dict(fixed=[0.5]), r"fixed: expected a dict \{parameter name: ...\} or None, got list"),
    (dict(head_position="abc"), r"head_position: expected numbers, got text: 'abc'"),
    (dict(weights={"neck": 1.0}), r"weights: expected CostWeights, got dict"),
    (dict(seat="yes"), r"seat: expected SustainedForceSeat or None, got str"),
])
def test_bad_parameters_are_input_errors(kwargs, match):
    with pytest.raises(InputError, match=match):
        tune(SMALL, budget=20, **QUIET, **kwargs)


@pytest.mark.parametrize("workers", [0, -2, 2.5, True, "2"])
def test_a_worker_count_that_is_no_positive_whole_number_is_refused(workers):
    with pytest.raises(InputError, match=rf"workers: expected a positive whole number of processes, got {workers!r}"):
        tune(SMALL, budget=20, progress=False, workers=workers)


def test_a_pool_of_more_workers_than_the_cores_can_share_is_refused():
    # 100000 workers forked thousands of processes, each perceiving the maneuvers in its
    # initializer, before the first candidate, and kept a 2-core machine loaded for minutes.
    import os

    from cueing.tuning.backends import MAX_WORKERS_PER_CORE

    most = MAX_WORKERS_PER_CORE * len(os.sched_getaffinity(0))
    with pytest.raises(InputError, match=rf"workers: expected at most {most} local processes .* got 100000"):
        tune(SMALL, budget=20, progress=False, workers=100000)
    with pytest.raises(InputError, match=rf"got {most + 1};"):
        tune(SMALL, budget=20, progress=False, workers=most + 1)


def test_the_pivot_may_be_fixed_at_the_head_itself():
    # Its range [0, 1] includes 1 (the head), unlike the tilt's angle limit, which must stay below pi / 2.
    space = ParameterSpace(fixed=resolve_free(ClassicalParams(), fixed={"tilt.pivot": 1.0}))
    assert "tilt.pivot" not in space.free and space.params(space.vector(ClassicalParams())).tilt.pivot == 1.0


def test_stiffening_is_searched_on_a_log_scale_from_a_linear_start():
    space = ParameterSpace(fixed=resolve_free(ClassicalParams()))
    names = [f"{t}.stiffening_excursion" for t in ("surge", "sway", "heave")]
    index = [space.free.index(n) for n in names]
    # The start's inf (a linear channel) enters at the upper bound, 1 m; the middle of the unit
    # cube is the bounds' geometric mean, 0.1 m; the conservative set is the stiffest spring.
    np.testing.assert_array_equal(space.x0()[index], 1.0)
    np.testing.assert_allclose(space.scale(np.full(space.dimension, 0.5))[index], 0.1, rtol=1e-12)
    np.testing.assert_array_equal(space.conservative()[index], 0.01)
    linear = ParameterSpace(fixed=resolve_free(ClassicalParams(), fixed={"sway.stiffening_excursion": math.inf}))
    assert "sway.stiffening_excursion" not in linear.free
    assert linear.params(linear.x0()).sway.stiffening_excursion == math.inf
    with pytest.raises(InputError, match="sway.stiffening_excursion: expected a finite value > 0"):
        ParameterSpace(bounds={"sway.stiffening_excursion": (0.01, math.inf)})
    with pytest.raises(InputError, match=r"heave.stiffening_excursion: expected a finite value > 0 \[m\], got 0.0"):
        ParameterSpace(bounds={"heave.stiffening_excursion": (0.0, 0.5)})


def test_the_rotational_stiffening_is_searched_only_when_asked_for():
    names = [f"{r}.stiffening_excursion" for r in ("roll", "pitch", "yaw")]
    default = ParameterSpace(fixed=resolve_free(ClassicalParams()))
    assert not set(names) & set(default.free) and default.dimension == 39
    held = default.params(default.x0())
    assert all(getattr(held, r).stiffening_excursion == math.inf for r in ("roll", "pitch", "yaw"))
    every = ParameterSpace(fixed=resolve_free(ClassicalParams(), free="all"))
    assert set(names) <= set(every.free) and every.dimension == 42
    index = [every.free.index(n) for n in names]
    # Log scale from 5 mrad to 1 rad: the linear start enters at 1 rad, the conservative set is
    # the stiffest spring (the least rotation).
    np.testing.assert_array_equal(every.x0()[index], 1.0)
    np.testing.assert_allclose(every.scale(np.full(every.dimension, 0.5))[index], math.sqrt(0.005), rtol=1e-12)
    np.testing.assert_array_equal(every.conservative()[index], 0.005)
    with pytest.raises(InputError, match=r"yaw.stiffening_excursion: expected a finite value > 0 \[rad\], got -0.1"):
        ParameterSpace(bounds={"yaw.stiffening_excursion": (-0.1, 0.5)})


def test_unreachable_maneuver_is_named_or_dropped():
    # A surge channel forced to follow a sustained force with almost no washout cannot stay in.
    kw = dict(free=["sway.gain"], bounds={"surge.hp_omega": (0.2, 0.3)},
              fixed={"surge.gain": 1.0, "surge.hp_omega_b": 0.0}, budget=20, popsize=5, **QUIET)
    with pytest.raises(InputError, match=r"surge-hold.*stroke"):
        tune(SMALL, **kw)
    with pytest.warns(UserWarning, match="dropping surge-hold"):
        result = tune(SMALL, drop_infeasible=True, **kw)
    assert result.tuning == ["sway-doublet"] and "surge-hold" in result.held_out
    assert "surge-hold" in result.options["dropped"]


def test_a_maneuver_that_starts_moving_is_unreachable_from_neutral_at_rest():
    # The platform starts at neutral and at rest: a maneuver whose log starts mid-roll (0.6 rad/s)
    # asks the roll channel to start at speed at once. Only the limiter could hold that inside,
    # so no parameter set is feasible, and the tune says which maneuver and why, before searching.
    rolling = HeadMotion(SWAY.t, SWAY.specific_force, np.tile([0.6, 0.0, 0.0], (len(SWAY), 1)))
    with pytest.raises(InputError, match=r"rolling: .*acceleration limit.*at t = 0 s"):
        tune({"rolling": rolling, "surge-hold": SURGE}, free=FREE, budget=20, popsize=5, **QUIET)


# ---------------------------------------------------------------------- result files and the CLI
def test_result_saves_and_loads(small_tune, tmp_path):
    small_tune.save(tmp_path)
    assert ClassicalParams.from_toml(tmp_path / "params.toml") == small_tune.params
    loaded = TuneResult.load(tmp_path)
    assert loaded.params == small_tune.params and loaded.start == small_tune.start
    assert loaded.figures() == small_tune.figures()
    assert loaded.before == small_tune.before and loaded.history == small_tune.history
    assert loaded.attribution == small_tune.attribution and loaded.attribution_figures() == small_tune.attribution_figures()
    with pytest.raises(InputError, match="no tune result"):
        TuneResult.load(tmp_path / "elsewhere")


@pytest.mark.parametrize("seat", ["none", "custom"])
def test_the_reports_time_histories_are_scored_as_the_tune_scored(seat, tmp_path):
    # The report's time histories were evaluated with the default pilot, weights, head and seat,
    # whatever the tune had used: their cost differed from the tune's own tables.
    from cueing.cost import CostWeights
    from cueing.perception import Pilot
    from cueing.tuning.report import _evaluations
    from platforms import SeatParams, SustainedForceSeat

    custom = SustainedForceSeat(SeatParams(com_height=0.3, tuberosity_spacing=0.14))
    result = tune({"sway-doublet": SWAY}, free=FREE, budget=10, popsize=5, seed=1, start=START,
                  seat=None if seat == "none" else custom, head_position=(0.0, 0.0, -0.6),
                  weights=CostWeights(neck=0.2, otolith_y=3.0), pilot=Pilot("reid-nahon"), **QUIET)
    result.save(tmp_path)
    result = TuneResult.load(tmp_path)  # what a report of a saved tune reads
    before, after = _evaluations(result, "sway-doublet", PLATFORM, SWAY)
    assert before.cost.total == pytest.approx(result.before["sway-doublet"]["total"], rel=1e-9)
    assert after.cost.total == pytest.approx(result.after["sway-doublet"]["total"], rel=1e-9)
    assert (after.seat_command is None) == (seat == "none")


def test_a_motionless_maneuver_is_tuned_and_reported_without_a_division_by_zero(tmp_path):
    # Its start cost is 0: the report's per-channel shares divided by it, after the search and the
    # result files (a ZeroDivisionError, no report.md; --resume failed the same way).
    from cueing.tuning.report import write_report

    still = {"still": _motion(2.0), "sway-doublet": SWAY}
    result = tune(still, free=FREE, budget=10, popsize=5, **QUIET)
    assert result.before["still"]["total"] == 0.0 == result.after["still"]["total"]
    text = write_report(result, tmp_path, motions=still).read_text()
    assert "| still |" in text and (tmp_path / "channels.png").stat().st_size > 1000


def test_report_has_figures_and_plots(small_tune, tmp_path):
    from cueing.tuning.report import write_report

    path = write_report(small_tune, tmp_path, motions=SMALL)
    text = path.read_text()
    assert "| tuning |" in text and "surge.hp_omega" in text
    assert "## What each channel's tuning does" in text and "| sway | 0.0 % |" in text
    for png in ("channels.png", "leg_use.png", "convergence.png", "perception_before.png", "perception_after.png",
                "legs_after.png"):
        assert (tmp_path / png).stat().st_size > 1000
        assert f"({png})" in text


def _args(*argv):
    parser = argparse.ArgumentParser()
    add_tune_arguments(parser)
    return parser.parse_args(list(argv))


def test_cli_writes_params_result_and_report(tmp_path, capsys):
    out = tmp_path / "tune"
    argv = ["--maneuvers", "seed-lateral-aircraft", "--held-out", "seed-common-lateral-force", "--budget", "20",
            "--popsize", "5", "--workers", "1", "--free", "sway.gain", "sway.hp_omega", "--out", str(out), "--quiet"]
    assert tune_command(_args(*argv)) == 0
    printed = capsys.readouterr().out
    assert "seed-lateral-aircraft" in printed and "held-out" in printed
    params = ClassicalParams.from_toml(out / "params.toml")
    assert params == TuneResult.load(out).params
    assert (out / "report.md").exists() and json.loads((out / "result.json").read_text())["figures"]["held_out"]
    assert "cueing tune --optimum" in (out / "report.md").read_text()  # how to get the ratio table
    # an unfinished checkpoint is not overwritten without --resume
    state = json.loads((out / "checkpoint.json").read_text())
    (out / "checkpoint.json").write_text(json.dumps(dict(state, phase="de")))
    with pytest.raises(InputError, match="unfinished tune.*--resume"):
        tune_command(_args(*argv))
    # a corrupt one is not "unfinished, pass --resume" (--resume then refused it as corrupt)
    (out / "checkpoint.json").write_text("{not json")
    with pytest.raises(InputError, match=r"checkpoint.json: not a checkpoint a tune can continue \(JSONDecodeError"):
        tune_command(_args(*argv))
    assert (out / "checkpoint.json").read_text() == "{not json"


def test_cli_tunes_for_the_head_given_as_cueing_run_takes_it(tmp_path, capsys):
    # cueing tune had no --head: its parameters held for the default head only (with another,
    # cueing run --head=... made the limiter act).
    from cueing import maneuvers
    from cueing.cli import main
    from cueing.evaluation import evaluate
    from platforms import SustainedForceSeat

    out = tmp_path / "tune"
    argv = ["tune", "--maneuvers", "seed-lateral-aircraft", "--budget", "10", "--popsize", "5", "--workers", "1",
            "--free", "sway.gain", "--out", str(out), "--quiet"]
    assert main(argv + ["--head", "-0.3,0.1,-0.8"]) == 0  # a negative first value, as cueing run takes it
    printed = capsys.readouterr().out
    result = TuneResult.load(out)
    assert result.options["head_position"] == [-0.3, 0.1, -0.8]
    motion = maneuvers.load("seed-lateral-aircraft")

    def cost(params, head):
        washout = ClassicalWashout(params, PLATFORM, motion.dt, SustainedForceSeat(), head_position=head)
        return evaluate(washout, motion, PLATFORM, head_position=head).cost.total

    name = "seed-lateral-aircraft"
    assert result.after[name]["total"] == pytest.approx(cost(result.params, (-0.3, 0.1, -0.8)), rel=1e-9)
    assert result.after[name]["total"] != pytest.approx(cost(result.params, (0.0, 0.0, -1.0)), rel=1e-6)
    assert f"cueing run --params {out}/params.toml --head=-0.3,0.1,-0.8" in printed
    # params.toml says what it was tuned for (it held the parameters alone; a trial ran one on
    # another platform with no way to tell).
    assert (out / "params.toml").read_text().startswith(
        "# Classical washout tuned by cueing tune for hexapod-1.2m, the pilot's head at -0.3, 0.1, -0.8 m\n"
        "# Run it: cueing run --params <this file> --head=-0.3,0.1,-0.8\n[")
    assert "run them with `--head=-0.3,0.1,-0.8`" in (out / "report.md").read_text()
    # The default head is the library's; a bad one is cueing run's error, before any work.
    assert _args().head == (0.0, 0.0, -1.0)
    for bad, why in (("1,2", "expected three finite numbers X,Y,Z in metres, got '1,2'"),
                     ("0,0,-1000", "not millimetres")):
        with pytest.raises(SystemExit):
            main(argv + ["--out", str(tmp_path / "bad"), "--head", bad])
        err = capsys.readouterr().err
        assert "argument --head: expected" in err and why in err and "Traceback" not in err
    # The ratio table is at the default head: with another, --optimum is refused before any work.
    assert main(argv + ["--out", str(tmp_path / "bad"), "--head", "0,0,-0.8", "--optimum"]) == 2
    assert "--optimum: expected the default --head (0,0,-1), which the ratio table is computed at, got 0,0,-0.8" \
        in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_cli_says_a_dropped_maneuver_plainly(tmp_path, capsys):
    # It was Python's UserWarning, with "cli.py:208" and the source line of the call.
    from cueing.io import write_motion

    write_motion(tmp_path / "surge.csv", SURGE)
    write_motion(tmp_path / "sway.csv", SWAY)
    argv = ["--maneuvers", str(tmp_path / "surge.csv"), str(tmp_path / "sway.csv"), "--budget", "10", "--popsize",
            "5", "--workers", "1", "--free", "sway.gain", "--bound", "surge.hp_omega=0.2:0.3", "--fix", "surge.gain=1",
            "--fix", "surge.hp_omega_b=0", "--out", str(tmp_path / "tune"), "--quiet", "--drop-infeasible"]
    assert tune_command(_args(*argv)) == 0
    err = capsys.readouterr().err
    assert f"cueing tune: warning: dropping {tmp_path / 'surge.csv'} from the tuning maneuvers: even the most" in err
    assert "UserWarning" not in err and ".py:" not in err and "warnings.warn" not in err
    assert TuneResult.load(tmp_path / "tune").tuning == [str(tmp_path / "sway.csv")]


def test_ctrl_c_just_after_the_results_are_saved_says_they_are(tmp_path, monkeypatch, capsys):
    # The Ctrl-C of the test below once came after result.json was in place but before the CLI had
    # noted it: "its files were not written", about files that were.
    from cueing.tuning.result import TuneResult

    save = TuneResult.save

    def save_then_interrupt(self, directory):
        save(self, directory)
        raise KeyboardInterrupt

    monkeypatch.setattr(TuneResult, "save", save_then_interrupt)
    out = tmp_path / "tune"
    argv = ["--maneuvers", "seed-lateral-aircraft", "--budget", "10", "--popsize", "5", "--workers", "1",
            "--free", "sway.gain", "--out", str(out), "--quiet"]
    assert tune_command(_args(*argv)) == 130
    err = capsys.readouterr().err
    assert "params.toml and result.json are saved" in err and "report is incomplete" in err and "--resume" in err
    assert TuneResult.load(out).params.sway.gain > 0


def test_ctrl_c_while_the_report_is_written_says_how_to_get_it_back(tmp_path):
    # A real Ctrl-C once result.json is written, so inside the report (its plots take a second):
    # it was a traceback, and nothing said that --resume writes the results without searching.
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "tune"
    argv = [sys.executable, "-m", "cueing.cli", "tune", "--maneuvers", "seed-lateral-aircraft", "--budget", "10",
            "--popsize", "5", "--workers", "1", "--free", "sway.gain", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            # as at a terminal: a suite started in the background has SIGINT ignored
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    while not (out / "result.json").exists() and proc.poll() is None:
        time.sleep(0.002)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "report is incomplete" in err and "--resume" in err
    assert not (out / "report.md").exists()  # written last, so a partial report is not taken for one
    params = (out / "params.toml").read_bytes()
    again = subprocess.run(argv + ["--resume"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert again.returncode == 0, again.stderr
    assert (out / "params.toml").read_bytes() == params and (out / "report.md").exists()
    assert not list(out.glob("earlier-*"))  # the same tune: written in place


def test_results_that_cannot_be_written_say_the_search_is_kept(tmp_path, capsys):
    # params.toml a directory: "cueing: error: .../params.toml: Is a directory", and nothing said
    # that the finished search was in the checkpoint and --resume writes it without searching.
    from cueing.cli import main

    out = tmp_path / "tune"
    (out / "params.toml").mkdir(parents=True)
    argv = ["tune", "--maneuvers", "seed-lateral-aircraft", "--budget", "10", "--popsize", "5", "--workers", "1",
            "--free", "sway.gain", "--out", str(out), "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"cueing: error: {out / 'params.toml'}: Is a directory; the finished search is kept in" in err
    assert "run the same command again with --resume" in err
    (out / "params.toml").rmdir()
    assert main(argv + ["--resume"]) == 0
    assert (out / "params.toml").is_file() and (out / "report.md").is_file()


@pytest.mark.slow
def test_a_new_tune_keeps_a_finished_one_with_other_results(tmp_path, capsys):
    # A finished tune in --out was replaced by the next one, whatever its options: computed work lost.
    from cueing.tuning.report import REPORT_FILES

    out = tmp_path / "tune"
    argv = ["--maneuvers", "seed-lateral-aircraft", "--budget", "10", "--popsize", "5", "--workers", "1",
            "--free", "sway.gain", "--out", str(out), "--quiet"]
    assert tune_command(_args(*argv)) == 0
    # What the tune writes is what it would keep (the report's list is the report's files).
    assert sorted(p.name for p in out.iterdir()) == sorted([*TuneResult.FILES, *REPORT_FILES, "checkpoint.json"])
    params = (out / "params.toml").read_bytes()
    # A rerun with the same options: the same parameters, replaced in place.
    assert tune_command(_args(*argv)) == 0
    assert not list(out.glob("earlier-*")) and (out / "params.toml").read_bytes() == params
    first = {name: (out / name).read_bytes() for name in TuneResult.FILES + ("report.md",)}
    # Other options, other parameters: the first tune is moved aside, byte for byte.
    assert tune_command(_args(*argv, "--seed", "3", "--bound", "sway.gain=0.2:0.3")) == 0
    (kept,) = out.glob("earlier-*")
    assert f"it is kept in {kept}" in capsys.readouterr().err
    assert {name: (kept / name).read_bytes() for name in first} == first
    assert sorted(p.name for p in kept.iterdir()) == sorted([*TuneResult.FILES, *REPORT_FILES])
    assert ClassicalParams.from_toml(out / "params.toml") != ClassicalParams.from_toml(kept / "params.toml")
    assert 0.2 <= ClassicalParams.from_toml(out / "params.toml").sway.gain <= 0.3
    # The same parameters with another held-out set are another result; so is one whose params.toml
    # is not even text (kept, not a traceback after the tune).
    second = (out / "params.toml").read_bytes()
    assert tune_command(_args(*argv, "--seed", "3", "--bound", "sway.gain=0.2:0.3",
                              "--held-out", "seed-common-lateral-force")) == 0
    assert len(list(out.glob("earlier-*"))) == 2 and (out / "params.toml").read_bytes() == second
    (out / "params.toml").write_bytes(b"\xff\xfe")
    assert tune_command(_args(*argv)) == 0
    kept = [p / "params.toml" for p in out.glob("earlier-*")]
    assert len(kept) == 3 and b"\xff\xfe" in [p.read_bytes() for p in kept]


# ---------------------------------------------------------------------- parallel backends
@pytest.mark.slow
def test_attribution_puts_one_channel_back_to_its_start_values(small_tune):
    import dataclasses

    from cueing.evaluation import evaluate

    # Only sway is free: putting it back is the start itself, so the costs are the "before" ones.
    assert list(small_tune.attribution) == ["sway"]
    assert small_tune.attribution["sway"]["parameters"] == FREE
    for name, cost in small_tune.attribution["sway"]["costs"].items():
        assert cost == pytest.approx(small_tune.before[name]["total"], rel=1e-9)
    assert small_tune.attribution_figures()[0]["tuning"] == pytest.approx(0.0, abs=1e-9)
    # Two channels: putting the tilt back keeps the tuned sway; the costs are evaluate()'s.
    result = tune(SMALL, free=["sway.gain", "tilt.gain"], budget=24, popsize=6, seed=1, start=START, **QUIET)
    assert sorted(result.attribution) == ["sway", "tilt"]
    reverted = dataclasses.replace(result.params, tilt=dataclasses.replace(result.params.tilt, gain=START.tilt.gain))
    assert reverted.sway == result.params.sway
    for name, motion in SMALL.items():
        cost = evaluate(ClassicalWashout(reverted, PLATFORM, DT), motion, PLATFORM).cost.total
        assert result.attribution["tilt"]["costs"][name] == pytest.approx(cost, rel=1e-9)


def test_the_table_names_the_channel_whose_reversal_helps_the_held_out_most(small_tune):
    import dataclasses

    split = dataclasses.replace(small_tune, tuning=["surge-hold"], held_out=["sway-doublet"])
    after = split.after["sway-doublet"]["total"]
    before = split.before["sway-doublet"]["total"]
    costs = {"surge-hold": split.after["surge-hold"]["total"], "sway-doublet": min(before, after) * 0.5}
    helps = dataclasses.replace(split, attribution={"sway": {"parameters": FREE, "costs": costs, "outside_envelope": []}})
    assert "sway channel put back to its start values (the largest held-out gain)" in helps.table()
    assert f"held-out {100 * (1 - after / before):.1f} % -> {100 * (1 - costs['sway-doublet'] / before):.1f} %" \
        in helps.table()
    # Not when putting it back leaves the request outside the envelope, nor when it does not help.
    outside = dataclasses.replace(split, attribution={"sway": {"parameters": FREE, "costs": costs,
                                                               "outside_envelope": ["surge-hold"]}})
    assert "put back" not in outside.table()
    same = dict(costs, **{"sway-doublet": after})
    assert "put back" not in dataclasses.replace(split, attribution={
        "sway": {"parameters": FREE, "costs": same, "outside_envelope": []}}).table()


def test_a_channel_is_put_back_only_to_values_the_tune_allows(tmp_path):
    # The built-in tilt rate limit (3 deg/s) is above the 2-deg/s canal threshold the tune holds
    # it below: "tilt channel put back to its start values" scored a set the tune refuses, and
    # advertised its gain (6.9 -> 13.5 %), which --fix tilt.rate_limit=0.05236 could not give.
    import dataclasses

    from cueing.evaluation import evaluate
    from cueing.tuning.report import write_report

    result = tune(SMALL, free=["sway.gain", "sway.stiffening_excursion", "tilt.rate_limit"], budget=12, popsize=6,
                  seed=1, **QUIET)
    # No stiffening (inf) is outside the search's bounds but a value the tune takes fixed: put back as it is.
    assert result.attribution["sway"]["values"]["sway.stiffening_excursion"] == math.inf
    assert result.attribution["sway"]["clipped"] == {}
    bound = result.space["free"]["tilt.rate_limit"][1]
    assert bound == pytest.approx(math.radians(2.0)) and ClassicalParams().tilt.rate_limit > bound
    entry = result.attribution["tilt"]
    assert entry["values"] == {"tilt.rate_limit": bound}
    assert entry["clipped"] == {"tilt.rate_limit": [ClassicalParams().tilt.rate_limit, bound]}

    def cost(rate, name):
        params = dataclasses.replace(result.params, tilt=dataclasses.replace(result.params.tilt, rate_limit=rate))
        return evaluate(ClassicalWashout(params, PLATFORM, DT), SMALL[name], PLATFORM).cost.total

    for name in SMALL:
        assert entry["costs"][name] == pytest.approx(cost(bound, name), rel=1e-9)
        assert entry["costs"][name] != pytest.approx(cost(ClassicalParams().tilt.rate_limit, name), rel=1e-6)
    # Said wherever the gain is shown: the table's line and the report's section.
    split = dataclasses.replace(result, tuning=["surge-hold"], held_out=["sway-doublet"])
    costs = dict(entry["costs"], **{"sway-doublet": 0.5 * min(split.before["sway-doublet"]["total"],
                                                               split.after["sway-doublet"]["total"])})
    helps = dataclasses.replace(split, attribution={"tilt": dict(entry, costs=costs, outside_envelope=[])})
    assert (f"tilt channel put back to its start values, with tilt.rate_limit at its bound {bound:.4g} (start "
            f"{ClassicalParams().tilt.rate_limit:.4g}, which the tune refuses) (the largest held-out") in helps.table()
    text = write_report(helps, tmp_path, motions=SMALL).read_text()
    assert f"| tilt.rate_limit {bound:.4g} (start 0.05236) |" in text and "0.05236 (refused by the tune)" in text
    # A result saved before the clip scored the start itself: never advertised, marked in the report.
    old = {"parameters": entry["parameters"], "costs": costs, "outside_envelope": []}
    unclipped = dataclasses.replace(split, attribution={"tilt": old})
    assert unclipped.attribution_figures()[0]["allowed"] is False and "put back" not in unclipped.table()
    assert "scored with a start value the tune refuses" in write_report(unclipped, tmp_path, motions=SMALL).read_text()


def test_process_pool_and_dask_give_the_serial_result(small_tune):
    distributed = pytest.importorskip("distributed")
    pooled = tune(SMALL, free=FREE, budget=48, popsize=8, seed=3, start=START, workers=2, progress=False)
    assert pooled.params == small_tune.params
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        on_dask = tune(SMALL, free=FREE, budget=48, popsize=8, seed=3, start=START, scheduler=client,
                       progress=False)
        assert on_dask.options["backend"].startswith("dask")
        by_address = tune(SMALL, free=FREE, budget=20, popsize=5, seed=3, scheduler=cluster.scheduler_address,
                          progress=False)
    assert on_dask.params == small_tune.params
    assert by_address.evaluations <= 20


def test_a_request_outside_the_envelope_is_scored_without_the_limiter():
    """The requests are checked first: the same record as the full run, less the limiter's counts."""
    from cueing.perception import Pilot
    from cueing.tuning.objective import Context, score_params
    from cueing.washout import TranslationalChannel

    space = ParameterSpace(fixed=resolve_free(START, FREE), start=START)
    ctx = Context(space=space, names=list(SMALL), motions=list(SMALL.values()), platform=PLATFORM,
                  pilot_params=Pilot().params)
    # Inside: bit for bit the record of the full path (need_costs runs every maneuver through the limiter).
    inside, full = score_params(ctx, START), score_params(ctx, START, need_costs=True)
    assert inside.feasible and inside.as_dict() == full.as_dict()
    # Outside: a surge channel with almost no washout on the sustained surge.
    outside = ClassicalParams(surge=TranslationalChannel(gain=1.0, hp_omega=0.2, hp_omega_b=0.0))
    quick, full = score_params(ctx, outside), score_params(ctx, outside, need_costs=True)
    assert not quick.feasible and quick.violation == full.violation > 0 and quick.use == full.use
    assert quick.worst == full.worst and quick.limited == [None, None] and full.limited[0] > 0


@pytest.mark.parametrize("name", ["hexapod-1.2m", "hexapod-24in"])
def test_a_candidates_envelope_use_is_the_reports(name):
    """The search's shortcut (no violation list) gives the full check's use and kind, on a platform
    with the limiter's conditioned margin (24in) and one without."""
    from cueing.tuning.objective import envelope_use, peak_use

    platform = load_platform(name)
    t = np.arange(0.0, 3.0, 0.01)
    for scale in (0.02, 0.2):  # inside; beyond the stroke
        pose = scale * np.column_stack([1.0 - np.cos(0.5 * k * t) for k in range(1, 7)])
        use, kind, report = envelope_use(platform, t, pose)
        assert peak_use(platform, t, pose) == (use, kind) and (use < 1) == (scale < 0.1)


def test_pool_workers_run_one_blas_thread():
    """A worker per core, each with one BLAS thread: the BLAS threads' busy waiting took the cores
    the other workers needed (the default tune 112 s against 91-97 s)."""
    from threadpoolctl import threadpool_info

    from cueing.perception import Pilot
    from cueing.tuning.backends import ProcessBackend
    from cueing.tuning.objective import Context

    ctx = Context(space=ParameterSpace(fixed=resolve_free(START, FREE), start=START), names=list(SMALL),
                  motions=list(SMALL.values()), platform=PLATFORM, pilot_params=Pilot().params)
    backend = ProcessBackend(ctx, workers=2)
    try:
        pools = backend._pool.submit(threadpool_info).result()
    finally:
        backend.close()
    blas = [p for p in pools if p["user_api"] == "blas"]
    assert blas and all(p["num_threads"] == 1 for p in blas)


def test_the_search_scores_what_evaluate_scores():
    """The objective's shortcut (no second envelope check) gives evaluate's cost to the last bit."""
    from cueing.evaluation import evaluate
    from cueing.perception import Pilot
    from cueing.tuning.objective import Context, perception_cost, score_params

    pilot = Pilot()
    space = ParameterSpace(fixed=resolve_free(START, FREE), start=START)
    ctx = Context(space=space, names=list(SMALL), motions=list(SMALL.values()), platform=PLATFORM,
                  pilot_params=pilot.params)
    record = score_params(ctx, START)
    for motion, cost in zip(SMALL.values(), record.costs):
        washout = ClassicalWashout(START, PLATFORM, DT)
        assert cost == evaluate(washout, motion, PLATFORM, pilot).cost.total
        trajectory, seat = washout.run_with_seat(motion)
        assert perception_cost(ctx, washout, motion, trajectory, seat, pilot.perceive(motion)) == cost


def _process_gone(pid: int) -> bool:
    """No process ``pid``, or only its zombie (a container's init may not reap it)."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_a_pool_worker_ends_when_its_parent_is_killed(tmp_path):
    # The workers of a tune killed with SIGKILL ran on through their current task (an optimum's
    # solve of minutes) before they found the pool's pipe closed. Both of a tune's pools set up
    # their workers with start_worker; here one whose task would sleep two minutes.
    import subprocess
    import textwrap

    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent("""
        import multiprocessing, os, time
        from cueing.tuning.workers import start_worker

        def work(_):
            print(os.getpid(), flush=True)
            time.sleep(120)

        if __name__ == "__main__":
            pool = multiprocessing.get_context("fork").Pool(1, initializer=start_worker, initargs=(os.getpid(),))
            pool.map(work, [0])
    """))
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    worker = None
    try:
        worker = int(parent.stdout.readline())
        assert not _process_gone(worker)  # the premise: busy in its task
        parent.kill()
        parent.wait(10)
        deadline = time.monotonic() + 10.0
        while not _process_gone(worker) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _process_gone(worker)
    finally:
        parent.kill()
        parent.stdout.close()
        if worker is not None and not _process_gone(worker):  # a failure leaves no sleeper behind
            os.kill(worker, signal.SIGKILL)


def test_a_params_comment_with_control_characters_still_reads_back(tmp_path):
    # A platform's name may hold one; TOML's comments take none but the tab (the review: the file
    # was unreadable, and the next tune took it for another tune's).
    from cueing import toml_io

    path = toml_io.write(tmp_path / "params.toml", ClassicalParams(), comment="tuned for my\x1bhexapod\x7f\nline two\t!")
    assert path.read_text().startswith("# tuned for my?hexapod?\n# line two\t!\n")
    assert ClassicalParams.from_toml(path) == ClassicalParams()
