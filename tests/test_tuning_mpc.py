"""Tuning the MPC washout's weights: the classical tune's search, objective, constraints and files."""

import argparse
import math

import numpy as np
import pytest

from cueing import STANDARD_GRAVITY, HeadMotion, InputError
from cueing.evaluation import evaluate
from cueing.io import write_motion
from cueing.tuning import TuneResult, tune, write_report
from cueing.tuning.cli import add_tune_arguments, tune_command
from cueing.tuning.objective import MPC_TUNING_TIME_LIMIT
from cueing.tuning.space import MPC_CATALOGUE, ParameterSpace
from cueing.washout import ClassicalParams
from cueing.washout.mpc import MPCWashout, MPCWeights
from platforms import load_platform

PLATFORM = load_platform("hexapod-1.2m")
DT = 0.01
WASHOUT_WEIGHTS = ("position", "angle", "yaw", "velocity", "angular_velocity", "effort", "smoothness")


def _sway_doublet() -> HeadMotion:
    t = np.arange(0.0, 6.0, DT)
    f = np.zeros((t.size, 3))
    f[:, 2] = -STANDARD_GRAVITY
    f[:, 1] = 1.5 * np.sin(2 * np.pi * 0.4 * t) * np.exp(-((t - 2.5) / 1.2) ** 2)
    return HeadMotion(t, f, np.zeros((t.size, 3)))


SWAY = _sway_doublet()


@pytest.fixture(scope="module")
def mpc_tune():
    return tune({"sway-doublet": SWAY}, filter="mpc", budget=12, popsize=5, seed=1, workers=1, progress=False)


def test_the_weights_are_searched_on_a_log_scale():
    space = ParameterSpace(start=MPCWeights())
    assert space.free == WASHOUT_WEIGHTS  # the channel weights stay the scoring cost's unless bounded
    # The geometric mean of a log-scaled parameter's bounds is the middle of the search's unit cube.
    middle = np.sqrt(space.lower * space.upper)
    assert np.allclose(space.unit(middle), 0.5)
    assert np.allclose(space.scale(space.unit(space.x0())), space.x0())
    for name, lo, hi in zip(space.free, space.lower, space.upper):
        assert lo < getattr(MPCWeights(), name) < hi, name  # the defaults lie inside the default bounds


def test_mpc_tune_is_feasible_not_worse_and_scored_as_evaluate_scores(mpc_tune):
    assert mpc_tune.filter == "mpc" and isinstance(mpc_tune.params, MPCWeights)
    assert mpc_tune.start == MPCWeights() and mpc_tune.feasible
    assert mpc_tune.objective_after <= mpc_tune.objective_before == pytest.approx(1.0)
    assert mpc_tune.params.otolith_y == 1.0 and mpc_tune.params != mpc_tune.start
    for name in WASHOUT_WEIGHTS:
        lo, hi = MPC_CATALOGUE[name][2]
        assert lo <= getattr(mpc_tune.params, name) <= hi, name
    assert mpc_tune.after["sway-doublet"]["limited_samples"] == 0
    assert mpc_tune.after["sway-doublet"]["envelope"]["ok"]
    # The tune's figure against an independent evaluate() of the tuned filter.
    ev = evaluate(MPCWashout(PLATFORM, weights=mpc_tune.params, time_limit=MPC_TUNING_TIME_LIMIT), SWAY, PLATFORM)
    assert ev.cost.total == pytest.approx(mpc_tune.after["sway-doublet"]["total"], rel=1e-9)


def test_mpc_tune_saves_loads_and_reports(mpc_tune, tmp_path):
    mpc_tune.save(tmp_path)
    assert MPCWeights.from_toml(tmp_path / "params.toml") == mpc_tune.params
    loaded = TuneResult.load(tmp_path)
    assert loaded.filter == "mpc" and loaded.params == mpc_tune.params and loaded.start == mpc_tune.start
    text = write_report(loaded, tmp_path, motions={"sway-doublet": SWAY}).read_text()
    assert "MPC washout's weights tuned" in text and "| position |" in text and "log scale" in text
    assert "cueing run --filter mpc --params" in text


@pytest.mark.parametrize("kwargs, match", [
    (dict(filter="lqr"), "filter: expected one of classical, mpc"),
    (dict(filter="mpc", free=["surge.gain"]), "unknown parameter 'surge.gain' of the mpc washout.*position"),
    (dict(filter="mpc", bounds={"position": (0.0, 100.0)}), "position: expected a lower bound > 0.*log scale"),
    (dict(filter="mpc", start=ClassicalParams()), "start: expected MPCWeights"),
    (dict(filter="mpc", fixed={"smoothness": -1.0}), "smoothness.*>= 0"),
])
def test_bad_mpc_tunes_are_input_errors(kwargs, match):
    with pytest.raises(InputError, match=match):
        tune({"sway-doublet": SWAY}, budget=10, workers=1, progress=False, **kwargs)


def test_cli_tunes_the_mpc_from_a_motion_file(tmp_path, capsys):
    csv = write_motion(tmp_path / "sway.csv", SWAY)
    out = tmp_path / "tune"
    parser = add_tune_arguments(argparse.ArgumentParser())
    args = parser.parse_args(["--filter", "mpc", "--maneuvers", str(csv), "--budget", "10", "--popsize", "5",
                              "--workers", "1", "--free", "position", "smoothness", "--out", str(out), "--quiet"])
    assert tune_command(args) == 0
    printed = capsys.readouterr().out
    assert "MPC washout's weights tuned" in printed and "cueing run --filter mpc --params" in printed
    result = TuneResult.load(out)
    assert set(result.space["free"]) == {"position", "smoothness"}
    assert result.options["margin"] == 0.0 and result.evaluations <= 10
    assert MPCWeights.from_toml(out / "params.toml").angle == MPCWeights().angle  # held at the start
    assert math.isfinite(result.objective_after)
