"""The ratio table cost(filter) / cost(optimum): the optimum bounds the filters, the cache is used."""

import json

import pytest

from cueing import maneuvers
from cueing.errors import CueingError
from cueing.tuning.optimum import FILTERS, markdown, ratio_table, text
from cueing.washout import ClassicalParams
from cueing.washout.mpc import MPCWeights
from platforms import load_platform

PLATFORM = load_platform("hexapod-1.2m")


@pytest.mark.slow
def test_the_optimum_bounds_every_filter_and_is_cached(tmp_path):
    motions = [(n, maneuvers.load(n)) for n in ("seed-lateral-aircraft",)]
    tuned = ClassicalParams.from_dict(ClassicalParams().to_dict() | {"sway": {"gain": 0.3}})
    cache = tmp_path / "cache.json"
    table = ratio_table(motions, PLATFORM, ClassicalParams(), tuned, cache=cache, workers=1, progress=False)
    entry = table["seed-lateral-aircraft"]
    assert entry["optimum"]["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert not entry["optimum"]["from_cache"]
    assert [f for f in FILTERS if f in entry] == ["default classical", "tuned classical", "mpc", "mpc preview"]
    for label in FILTERS[:3] + FILTERS[4:]:
        # The optimum drives the filters' seat too: it must be the lowest.
        assert entry[label]["ratio"] >= 1.0, label
        assert entry[label]["cost"] == pytest.approx(entry[label]["ratio"] * entry["optimum"]["cost"])
        assert entry[label]["envelope_ok"], label
    # The tuned column really is the tuned parameters (a different sway gain changes the cost).
    assert entry["tuned classical"]["cost"] != entry["default classical"]["cost"]
    assert json.loads(cache.read_text())
    again = ratio_table(motions, PLATFORM, ClassicalParams(), tuned, cache=cache, workers=1, progress=False)
    assert again["seed-lateral-aircraft"]["optimum"]["from_cache"]
    assert again["seed-lateral-aircraft"]["optimum"]["cost"] == entry["optimum"]["cost"]
    assert again["seed-lateral-aircraft"]["mpc"]["cost"] == entry["mpc"]["cost"]  # the filters are deterministic
    assert "seed-lateral-aircraft" in "\n".join(markdown(table)) and "seed-lateral-aircraft" in text(table)
    # After an MPC tune: the tuned MPC's column instead of the tuned classical's (same cached optimum).
    weights = MPCWeights(position=50.0)
    mpc = ratio_table(motions, PLATFORM, MPCWeights(), weights, cache=cache, workers=1, progress=False)
    row = mpc["seed-lateral-aircraft"]
    assert row["optimum"]["from_cache"] and "tuned classical" not in row
    assert row["mpc"]["cost"] == entry["mpc"]["cost"]  # the default weights: the same filter as before
    assert row["tuned mpc"]["cost"] != row["mpc"]["cost"] and row["tuned mpc"]["ratio"] >= 1.0
    assert "tuned MPC" in "\n".join(markdown(mpc)) and "tuned classical" not in "\n".join(markdown(mpc))
    with pytest.raises(CueingError, match="tuned: expected parameters of the mpc washout"):
        ratio_table(motions, PLATFORM, MPCWeights(), tuned, cache=cache, workers=1, progress=False)


@pytest.mark.slow
def test_cueing_tune_optimum_writes_the_ratio_table(tmp_path, capsys):
    from cueing.cli import main
    from cueing.tuning import TuneResult

    out = tmp_path / "tune"
    assert main(["tune", "--maneuvers", "seed-lateral-aircraft", "--budget", "20", "--popsize", "5", "--workers", "1",
                 "--free", "sway.gain", "--out", str(out), "--quiet", "--optimum"]) == 0
    printed = capsys.readouterr().out
    assert "cost(filter) / cost(optimum)" in printed
    result = TuneResult.load(out)
    entry = result.optimum["seed-lateral-aircraft"]
    # The tuned column is the tune's own figure: the same evaluation as the before/after table.
    assert entry["tuned classical"]["cost"] == pytest.approx(result.after["seed-lateral-aircraft"]["total"], rel=1e-9)
    assert entry["default classical"]["cost"] == pytest.approx(result.before["seed-lateral-aircraft"]["total"], rel=1e-9)
    report = (out / "report.md").read_text()
    assert "## Against the offline optimum" in report and "| seed-lateral-aircraft | tuning |" in report
    assert (out / "optimum-cache.json").exists()


@pytest.mark.slow
def test_a_filter_below_a_coarse_optimum_triggers_finer_solves_until_the_grid_converges(tmp_path):
    # On a 0.4-s grid the optimum cannot follow a 0.5-Hz sway doublet that the filters can: the
    # table must halve the grid while that lowers the cost by more than GRID_TOLERANCE or a filter
    # is still below it, down to FINEST_INTERVAL, and keep the lowest cost.
    from cueing.tuning.optimum import FINEST_INTERVAL, GRID_TOLERANCE

    COARSE = 0.4  # (0.8 s took IPOPT 4 times as long, for the same test: 43 s)

    motions = [("seed-lateral-aircraft", maneuvers.load("seed-lateral-aircraft"))]
    coarse = ratio_table(motions, PLATFORM, ClassicalParams(), interval=COARSE, workers=1, progress=False, refine=False)
    entry = coarse["seed-lateral-aircraft"]
    lowest = min(entry[f]["cost"] for f in FILTERS if f in entry)
    assert lowest < entry["optimum"]["cost"]  # the premise: 0.4 s is too coarse here
    refined = ratio_table(motions, PLATFORM, ClassicalParams(), interval=COARSE, workers=1, progress=False,
                          cache=tmp_path / "c.json")["seed-lateral-aircraft"]
    optimum = refined["optimum"]
    grids = optimum["grids"]
    assert [g for g, _ in grids] == pytest.approx([COARSE / 2**k for k in range(len(grids))])
    assert len(grids) >= 2 and optimum["grid_s"] < COARSE
    assert optimum["coarse"]["cost"] == pytest.approx(entry["optimum"]["cost"])
    assert optimum["cost"] == min(c for _, c in grids) < entry["optimum"]["cost"]
    # Stopped because converged with no filter below, or at the finest grid.
    last, before = grids[-1][1], grids[-2][1]
    converged = last >= before * (1 - GRID_TOLERANCE) and min(refined[f]["cost"] for f in FILTERS if f in refined) >= optimum["cost"]
    assert converged or grids[-1][0] == pytest.approx(FINEST_INTERVAL)
    cached = json.loads((tmp_path / "c.json").read_text())
    assert len(cached) == len(grids) + ("warm_start" in optimum)  # every grid kept, and a solve from a filter
    again = ratio_table(motions, PLATFORM, ClassicalParams(), interval=COARSE, workers=1, progress=False,
                        cache=tmp_path / "c.json")["seed-lateral-aircraft"]
    assert again["optimum"]["from_cache"] and again["optimum"]["cost"] == optimum["cost"]


@pytest.mark.slow
def test_ctrl_c_during_the_optimum_keeps_the_tune_and_the_solved_optima(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "tune"
    # A quick maneuver and a 60-s one, solved side by side: the interrupt comes when the quick one
    # is done, and lands in the long one's solve (about 2.5 min against 20 s).
    proc = subprocess.Popen([sys.executable, "-m", "cueing.cli", "tune", "--maneuvers", "seed-lateral-aircraft",
                             "jsbsim-737-turbulence", "--budget", "20", "--popsize", "5",
                             "--free", "sway.gain", "--out", str(out), "--optimum", "--workers", "2"],
                            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                            # Ctrl-C as at a terminal: a suite started in the background by a
                            # non-interactive shell has SIGINT ignored, and a child inherits that.
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    finished = []
    for line in proc.stderr:
        if line.startswith("optimum ["):
            finished.append(line.strip())
            proc.send_signal(signal.SIGINT)
            break
    start = time.perf_counter()
    rest = proc.stderr.read()
    code = proc.wait(timeout=60)
    # What the run had printed, for a failure: which solves ended before the interrupt, and after.
    assert code == 130, f"exit {code}; before the interrupt: {finished}; after it: {rest[-1500:]!r}"
    assert time.perf_counter() - start < 30  # the running solve is stopped, not waited for
    assert "interrupted during the optimum" in rest and "Traceback" not in rest
    assert (out / "result.json").exists() and (out / "report.md").exists()
    assert "seed-lateral-aircraft" in finished[0]
    assert len(json.loads((out / "optimum-cache.json").read_text())) >= 1


def test_a_filter_still_below_the_optimum_is_the_start_of_one_more_solve(tmp_path):
    # The grid refinement cannot go on (the table's finest grid given as the interval) and the MPC
    # with preview is below the 0.8-s optimum: one more solve on that grid from the lowest
    # filter's motion and seat command, kept in the solves (for the cache) and as the optimum if
    # it costs less. On 0.8 s the MPC's motion is not a piecewise cubic on the grid: this start
    # finds the optimum found from rest (measured 5.4829 both, 22 December 2026).
    from cueing.evaluation import evaluate
    from cueing.perception import Pilot
    from cueing.tuning.optimum import FINEST_INTERVAL, _one, _refine
    from cueing.washout.mpc import MPCWashout

    name = "seed-lateral-aircraft"
    motion = maneuvers.load(name)
    entry = _one((name, motion, PLATFORM, ("classical", ClassicalParams().to_dict()), None, 0.8, None, None))
    vehicle = Pilot().perceive(motion)
    mpc = evaluate(MPCWashout(PLATFORM, preview=True, time_limit=1.0), motion, PLATFORM, vehicle=vehicle)
    assert mpc.cost.total == pytest.approx(entry["mpc preview"]["cost"])
    lowest = min((f for f in FILTERS if f in entry), key=lambda f: entry[f]["cost"])
    assert lowest == "mpc preview" and entry[lowest]["cost"] < entry["optimum"]["cost"]  # the premise
    coarse = entry["optimum"]["cost"]
    _refine(entry, motion, PLATFORM, vehicle, FINEST_INTERVAL, {}, {lowest: (mpc.trajectory, mpc.seat_command)})
    label, grid, cost = entry["optimum"]["warm_start"]
    assert (label, grid) == ("mpc preview", 0.8)
    warm = entry["solves"][-1]
    assert warm["start"] == "mpc preview" and warm["cache_suffix"].startswith("0.8|from ")
    assert warm["cost"] == cost and entry["optimum"]["cost"] == min(coarse, cost)
    assert entry["optimum"]["grids"] == [[0.8, coarse]]
    # An optimum found from a filter's motion says so in the report.
    from_filter = dict(entry, optimum=dict(entry["optimum"], **{k: warm[k] for k in ("start", "cost")}))
    assert "solved from the MPC preview's motion" in "\n".join(markdown({name: from_filter}))


def test_the_cache_key_changes_with_the_pilot_model(monkeypatch):
    """A cache solved under another sensor model (say a changed seat-pressure area) is not read."""
    import dataclasses

    import cueing.perception as perception
    from cueing.perception import PilotParams, SeatPressureParams
    from cueing.tuning.optimum import _model_key

    before = _model_key()
    assert _model_key() == before  # deterministic: the same model, the same key
    changed = PilotParams(seat=dataclasses.replace(SeatPressureParams(), contact_area=0.01))
    monkeypatch.setattr(perception, "PilotParams", lambda: changed)
    assert _model_key() != before


def test_the_cache_key_changes_with_the_scoring_code(monkeypatch, tmp_path):
    """Figures computed by another scoring rule (the same parameters, other code) are not read."""
    import sys

    import cueing.tuning.optimum as optimum

    rule = tmp_path / "scoring_rule_under_test.py"
    rule.write_text("def cost(error):\n    return error ** 2\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(optimum, "SCORING_MODULES", optimum.SCORING_MODULES + ("scoring_rule_under_test",))
    before = optimum._model_key()
    assert optimum._model_key() == before
    rule.write_text("def cost(error):\n    return abs(error)\n")
    assert optimum._model_key() != before
    sys.modules.pop("scoring_rule_under_test", None)
    # Every sensor model's file is in the key, not only the package's __init__.
    names = {p.name for p in optimum._module_sources(["cueing.perception"])}
    assert {"canal.py", "otolith.py", "neck.py", "seat_pressure.py", "__init__.py"} <= names


def test_the_mean_cuts_are_the_tunes_figure_for_every_filter_and_the_optimum():
    from cueing.tuning.optimum import markdown, mean_cuts, text

    def entry(default, tuned, optimum):
        def scored(cost):
            return {"cost": cost, "envelope_ok": True, "ratio": cost / optimum}
        return {"optimum": {"cost": optimum, "interval_s": 0.2}, "default classical": scored(default),
                "tuned classical": scored(tuned)}

    table = {"a": entry(100.0, 80.0, 40.0), "b": entry(10.0, 9.0, 1.0), "c": entry(50.0, 25.0, 5.0),
             "failed": {"optimum": {"error": "no convergence"}, "default classical": {"cost": 1.0}}}
    sets = {"a": "tuning", "b": "tuning", "c": "held-out", "failed": "tuning"}
    cuts = mean_cuts(table, sets)
    # Tuning: (0.2 + 0.1) / 2 for the tuned classical, (0.6 + 0.9) / 2 for the optimum; the failed
    # optimum's maneuver is left out of both.
    assert cuts["tuning"] == pytest.approx({"tuned classical": 0.15, "optimum": 0.75})
    assert cuts["held-out"] == pytest.approx({"tuned classical": 0.5, "optimum": 0.9})
    assert "tuning: tuned classical 15.0 %, optimum 75.0 %" in text(table, sets)
    assert "- held-out: tuned classical 50.0 %, optimum 90.0 %" in markdown(table, sets)


def test_a_ratio_just_above_one_is_not_printed_as_one():
    # A trial's seat doublet: the MPC with preview at 1.0047 of the optimum read "1" (.3g).
    from cueing.tuning.optimum import _ratio_cell

    assert _ratio_cell({"mpc": {"ratio": 1.0047, "envelope_ok": True}}, "mpc") == "1.005"
    assert _ratio_cell({"mpc": {"ratio": 0.9991, "envelope_ok": False}}, "mpc") == "0.999 (<1) (envelope!)"
    assert _ratio_cell({"mpc": {"ratio": 1712.4, "envelope_ok": True}}, "mpc") == "1.71e+03"
