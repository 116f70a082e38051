import os
import subprocess
import sys
from pathlib import Path

import pytest

from cueing.cli import main


def test_figures_seed_writes_every_figure(tmp_path):
    out = tmp_path / "figs"
    # The real console entry point, as the README runs it.
    result = subprocess.run([sys.executable, "-m", "cueing.cli", "figures", "seed", "--out", str(out)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in out.glob("*.png"))
    assert [n[:5] for n in names] == [f"fig{k}" for k in range(25, 41)]
    for path in out.glob("*.png"):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert path.stat().st_size > 10_000  # a drawn figure, not an empty canvas


def test_unknown_command_is_a_usage_error(capsys):
    try:
        main(["figures", "unknown"])
    except SystemExit as stop:
        assert stop.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_run_writes_trajectory_legs_and_plots(tmp_path):
    import numpy as np

    from platforms import load_platform

    out = tmp_path / "run"
    params = tmp_path / "p.toml"
    params.write_text("[surge]\ngain = 0.4\n")
    result = subprocess.run([sys.executable, "-m", "cueing.cli", "run", "--maneuver", "seed-otolith-impulse",
                             "--filter", "classical", "--params", str(params), "--platform", "hexapod-1.2m",
                             "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "total" in result.stdout and "envelope ok" in result.stdout
    for name in ("trajectory.csv", "legs.csv", "perception.png", "legs.png", "seat.png"):
        assert (out / name).stat().st_size > 0
    pose_lines = (out / "trajectory.csv").read_text().splitlines()
    assert pose_lines[1] == "time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad"
    pose = np.loadtxt(out / "trajectory.csv", delimiter=",", comments="#", skiprows=2)
    legs = np.loadtxt(out / "legs.csv", delimiter=",", comments="#", skiprows=2)
    platform = load_platform("hexapod-1.2m")
    assert pose[0, 0] == 0.0 and np.allclose(np.diff(pose[:, 0]), 0.01)
    np.testing.assert_allclose(legs[:, 1:], platform.leg_lengths(pose[:, 1:]), atol=1e-12)
    assert legs[:, 1:].max() < platform.leg_max and legs[:, 1:].min() > platform.leg_min


@pytest.mark.parametrize("command, written", [
    (["run", "--maneuver", "seed-otolith-impulse"], ["trajectory.csv", "legs.csv", "perception.png", "legs.png",
                                                     "seat.png"]),
    (["figures", "seed"], [f"fig{k}" for k in range(25, 41)]),
])
def test_a_reader_that_leaves_early_loses_nothing_and_sees_no_traceback(tmp_path, command, written):
    # `cueing ... | head`: the pipe's reading end is closed before the command prints. Unbuffered,
    # every print reaches the pipe at once, so one made before the files are written would lose them.
    import os

    from cueing.cli import SIGPIPE_STATUS

    out = tmp_path / "out"
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        result = subprocess.run([sys.executable, "-m", "cueing.cli", *command, "--out", str(out)], stdout=write_end,
                                stderr=subprocess.PIPE, text=True, timeout=300,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})
    finally:
        os.close(write_end)
    assert result.returncode == SIGPIPE_STATUS == 141, result.stderr
    assert "Traceback" not in result.stderr and "Exception ignored" not in result.stderr, result.stderr
    for name in written:
        assert [p.stat().st_size > 0 for p in out.glob(f"{name}*")] == [True], name


def test_python_dash_m_cueing_is_the_cueing_command():
    # It had no __main__: "No module named cueing.__main__", status 1.
    listed = subprocess.run([sys.executable, "-m", "cueing", "maneuvers", "list"], capture_output=True, text=True,
                            timeout=300)
    assert listed.returncode == 0 and "jsbsim-737-dutch-roll" in listed.stdout, listed.stderr
    bad = subprocess.run([sys.executable, "-m", "cueing", "run", "--maneuver", "nope"], capture_output=True, text=True,
                         timeout=300)
    assert bad.returncode == 2 and bad.stderr.startswith("cueing: error: --maneuver"), bad.stderr


def test_the_tunes_own_module_entry_is_cueing_tune(tmp_path):
    # `python -m cueing.tuning.cli` (what bench_tuning runs) handles a user's mistake and a reader
    # that leaves early as `cueing tune` does: before it had its own handler, the closed pipe
    # below ended it with a BrokenPipeError traceback and status 1.
    import os

    from cueing.cli import SIGPIPE_STATUS

    bad = subprocess.run([sys.executable, "-m", "cueing.tuning.cli", "--fix", "bogus.gain=1"], capture_output=True,
                         text=True, timeout=300)
    assert bad.returncode == 2 and "unknown parameter 'bogus.gain'" in bad.stderr, bad.stderr
    assert "Traceback" not in bad.stderr
    out = tmp_path / "tune"
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        result = subprocess.run([sys.executable, "-m", "cueing.tuning.cli", "--maneuvers", "seed-otolith-impulse",
                                 "--budget", "10", "--popsize", "5", "--workers", "1", "--out", str(out)],
                                stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=300,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})
    finally:
        os.close(write_end)
    assert result.returncode == SIGPIPE_STATUS, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    for name in ("params.toml", "result.json", "report.md"):
        assert (out / name).stat().st_size > 0, name


def test_a_closed_stdout_is_no_error(tmp_path):
    # `cueing maneuvers list >&-`: no stdout at all (sys.stdout is None in the command).
    import os

    result = subprocess.run([sys.executable, "-m", "cueing.cli", "maneuvers", "list"], stderr=subprocess.PIPE,
                            text=True, timeout=300, preexec_fn=lambda: os.close(1))
    assert result.returncode == 0 and "Traceback" not in result.stderr, result.stderr


def test_a_broken_pipe_that_is_not_stdout_is_not_swallowed(monkeypatch, capsys):
    # Only stdout's own reader leaving ends a command quietly; any other broken pipe is a failure.
    import cueing.cli as cli

    def fails(args):
        raise BrokenPipeError("a pipe of the command's own")

    monkeypatch.setattr(cli, "_maneuvers_list", fails)
    with pytest.raises(BrokenPipeError, match="own"):
        main(["maneuvers", "list"])


def test_a_path_that_cannot_be_used_is_an_error_not_a_traceback(tmp_path, capsys, monkeypatch):
    # Each ended in an OSError's traceback: --out naming a file, --params a directory, an export
    # to a directory; and a path that is not the user's (no filename) is still a failure.
    import cueing.cli as cli

    a_file, a_dir = tmp_path / "afile", tmp_path / "adir"
    a_file.write_text("")
    a_dir.mkdir()
    for argv, expected in ((["run", "--maneuver", "seed-otolith-impulse", "--out", str(a_file)],
                            f"cueing: error: --out: expected a directory this command can write, got '{a_file}'"),
                           (["run", "--maneuver", "seed-otolith-impulse", "--params", str(a_dir),
                             "--out", str(a_dir)], f"cueing: error: {a_dir}: "),
                           (["maneuvers", "export", "seed-otolith-impulse", str(a_dir)], f"cueing: error: {a_dir}: ")):
        assert main(argv) == 2
        assert expected in capsys.readouterr().err
    assert a_file.read_text() == ""
    # A maneuver file named as run's own output, in --out: refused, not overwritten.
    assert main(["maneuvers", "export", "seed-otolith-impulse", str(a_dir / "trajectory.csv")]) == 0
    capsys.readouterr()
    before = (a_dir / "trajectory.csv").read_bytes()
    assert main(["run", "--maneuver", str(a_dir / "trajectory.csv"), "--out", str(a_dir)]) == 2
    assert "--out: expected a file other than the inputs" in capsys.readouterr().err
    assert (a_dir / "trajectory.csv").read_bytes() == before

    def fails(args):
        raise OSError(5, "a device of the command's own")

    monkeypatch.setattr(cli, "_maneuvers_list", fails)
    with pytest.raises(OSError, match="own"):
        main(["maneuvers", "list"])


def test_serve_duration_must_be_a_positive_number(capsys):
    for duration in ("nan", "0", "-1"):  # nan ran forever; 0 and -1 returned at once, status 0
        assert main(["serve", "--duration", duration, "--input", "native://127.0.0.1:0"]) == 2
        assert "--duration: expected a positive number of seconds" in capsys.readouterr().err


def test_tune_checks_the_optimums_interval_before_it_tunes(tmp_path, capsys):
    # It was found bad only after the whole tune, in the optimum's table (and ignored without --optimum).
    assert main(["tune", "--optimum", "--optimum-interval", "0", "--out", str(tmp_path / "t")]) == 2
    assert "--optimum-interval: expected a positive number of seconds, got 0.0" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()


def test_run_reports_a_bad_parameter_file_without_a_traceback(tmp_path):
    params = tmp_path / "p.toml"
    params.write_text("[surge]\nwobble = 0.4\n")
    result = subprocess.run([sys.executable, "-m", "cueing.cli", "run", "--maneuver", "seed-otolith-impulse",
                             "--params", str(params), "--out", str(tmp_path / "o")],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 2
    assert "surge.wobble: unknown key" in result.stderr and "Traceback" not in result.stderr


def test_run_with_preview_moves_before_the_maneuver_does(tmp_path, capsys):
    # The seed's lateral aircraft maneuver is still for its first samples: the MPC with preview sees
    # the coming force over its horizon and moves before it, the causal MPC cannot. Each run also
    # accounts for every sample: solved in its budget or fallen back.
    import re

    import numpy as np

    from cueing import maneuvers

    motion = maneuvers.load("seed-lateral-aircraft")
    onset = int(np.argmax(np.abs(motion.specific_force[:, 1]) > 1e-6))
    assert onset > 20
    moved = {}
    for flags in ([], ["--preview"]):
        out = tmp_path / ("preview" if flags else "causal")
        assert main(["run", "--maneuver", "seed-lateral-aircraft", "--filter", "mpc", *flags, "--out", str(out)]) == 0
        pose = np.loadtxt(out / "trajectory.csv", delimiter=",", comments="#", skiprows=2)[:, 1:]
        moved[bool(flags)] = np.abs(pose[:onset]).max()
        solved = re.search(r"MPC: (\d+) of (\d+) samples solved \(3-ms budget\); fallbacks \(solver failure or "
                           r"budget spent\): (\d+) to the shifted plan, (\d+) to braking", capsys.readouterr().out)
        assert solved and int(solved[2]) == len(pose) == int(solved[1]) + int(solved[3]) + int(solved[4])
    assert moved[False] < 1e-9 < 1e-4 < moved[True]


def test_run_with_a_time_limit_is_the_mpc_with_that_budget(tmp_path, capsys):
    # --time-limit 1: no solve reaches it, so the run is the library's MPC with no budget, the same
    # on any machine (the default 3 ms depends on the load).
    import numpy as np

    from cueing import maneuvers
    from cueing.evaluation import evaluate
    from cueing.washout import MPCWashout

    out = tmp_path / "mpc"
    assert main(["run", "--maneuver", "seed-otolith-impulse", "--filter", "mpc", "--time-limit", "1",
                 "--out", str(out)]) == 0
    assert "samples solved (1000-ms budget)" in capsys.readouterr().out
    pose = np.loadtxt(out / "trajectory.csv", delimiter=",", comments="#", skiprows=2)[:, 1:]
    motion = maneuvers.load("seed-otolith-impulse")
    expected = evaluate(MPCWashout(platform="hexapod-1.2m", dt=motion.dt, time_limit=1.0), motion).trajectory.pose
    assert np.allclose(pose, expected, rtol=0, atol=1e-12)  # the CSV's 17 significant digits
    for argv, message in ((["--time-limit", "1"], "--time-limit: expected only with --filter mpc"),
                          (["--filter", "mpc", "--time-limit", "0"], "--time-limit: expected a finite value > 0")):
        assert main(["run", "--maneuver", "seed-otolith-impulse", *argv, "--out", str(tmp_path / "x")]) == 2
        assert message in capsys.readouterr().err


def test_run_says_how_often_the_safety_limiter_changed_the_pose(tmp_path, capsys):
    # The default classical washout asks more of the platform than it has in the F-16's pull-up:
    # the count printed is the samples whose written pose differs from what the filter asked for.
    import re

    import numpy as np

    from cueing import maneuvers
    from cueing.washout import ClassicalWashout

    out = tmp_path / "run"
    assert main(["run", "--maneuver", "jsbsim-f16-pull-up", "--out", str(out)]) == 0
    pose = np.loadtxt(out / "trajectory.csv", delimiter=",", comments="#", skiprows=2)[:, 1:]
    asked = ClassicalWashout().request(maneuvers.load("jsbsim-f16-pull-up")).poses
    changed = int(np.sum(np.abs(pose - asked).max(axis=1) > 1e-9))
    printed = re.search(r"safety limiter: changed (\d+) of (\d+) samples", capsys.readouterr().out)
    assert printed and (int(printed[1]), int(printed[2])) == (changed, len(pose))
    assert changed > 100


def test_run_preview_with_the_classical_filter_is_a_usage_error(tmp_path):
    result = subprocess.run([sys.executable, "-m", "cueing.cli", "run", "--maneuver", "seed-otolith-impulse",
                             "--preview", "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=300)
    assert result.returncode == 2
    assert "--preview: expected only with --filter mpc" in result.stderr and "Traceback" not in result.stderr


def test_omct_command_on_an_external_filter(tmp_path):
    import json
    from pathlib import Path

    program = Path(__file__).parent / "data" / "external_filter.py"
    result = subprocess.run([sys.executable, "-m", "cueing.cli", "omct", "--filter",
                             f"external:{sys.executable} {program}", "--out", str(tmp_path / "o"),
                             "--json", str(tmp_path / "omct.json")], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    figures = json.loads((tmp_path / "omct.json").read_text())
    assert len(figures["frequencies_rad_s"]) == 12 and "surge" in figures["tests"]
    assert (tmp_path / "o" / "omct.png").stat().st_size > 10_000
    assert "surge" in (tmp_path / "o" / "omct.txt").read_text()


@pytest.mark.parametrize("argv, message", [
    (["run", "--maneuver", "seed-otolith-impulse", "--platform", "nosuch"], "--platform: expected a built-in platform"),
    (["run", "--maneuver", "nosuch"], "--maneuver: expected a maneuver name"),
    (["run", "--maneuver", "seed-otolith-impulse", "--filter", "external:/nonexistent/filter"],
     "--filter: expected a program that can be started"),
    (["score", "--vehicle", "v.csv", "--simulator", "s.csv", "--platform", "nosuch"],
     "--platform: expected a built-in platform"),
    (["omct", "--platform", "nosuch"], "--platform: expected a built-in platform"),
    (["tune", "--platform", "nosuch"], "--platform: expected a built-in platform"),
    (["tune", "--maneuvers", "nosuch"], "--maneuvers: expected a maneuver name"),
    (["tune", "--held-out", "nosuch"], "--held-out: expected a maneuver name"),
    (["tune", "--budget", "3"], "--budget: expected a whole number of evaluations >= 10, got 3"),
    (["tune", "--time-limit", "-1"], "--time-limit: expected a finite value > 0"),
    (["tune", "--fix", "bogus=1"], "--fix: unknown parameter 'bogus'"),
    (["tune", "--bound", "surge.hp_omega=3:1"], "--bound surge.hp_omega: lower bound 3 is above the upper bound 1"),
    (["serve", "--platform", "nosuch"], "--platform: expected a built-in platform"),
    (["serve", "--loss-timeout", "99"], "--loss-timeout: expected at most 5 s, got 99.0"),
    (["serve", "--rate", "9000"], "--rate, --filter-rate: expected at most 5000 Hz"),
    (["serve", "--fade", "99"], "--fade: expected at most 60 s, got 99.0"),
])
def test_an_error_names_the_option_the_user_typed(tmp_path, capsys, monkeypatch, argv, message):
    # The library names its own arguments (name_or_path, loss_timeout_s, held_out, 'maneuvers: name: ...'),
    # which the user of the command never typed.
    monkeypatch.chdir(tmp_path)  # tune's default --out and score's default report directory
    if argv[0] == "serve":
        argv = [*argv, "--input", "native://127.0.0.1:0", "--duration", "0.1", "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"cueing: error: {message}"), err
    assert "Traceback" not in err


def test_option_names_replace_only_the_library_names_a_message_starts_with():
    from cueing.cli import with_options

    options = {"maneuvers": "--maneuvers", "name": None, "head_position": "--head", "fixed": "--fix",
               "bounds": "--bound", "input": "--input"}
    assert with_options("head_position: expected finite values", options) == "--head: expected finite values"
    assert with_options("maneuvers: name: expected a maneuver name, got 'x'", options) == \
        "--maneuvers: expected a maneuver name, got 'x'"
    assert with_options("bounds, fixed: every parameter is fixed", options) == "--bound, --fix: every parameter is fixed"
    assert with_options("fixed: fixed surge.gain: expected a number", options) == "--fix surge.gain: expected a number"
    assert with_options("input ?rate=: expected a whole number", options) == "--input ?rate=: expected a whole number"
    # A file's path, a parameter's key, a name not of this command, or a lone dropped name: as they were.
    for message in ("maneuvers.csv, line 3: expected", "fixed.toml: no such parameter file",
                    "surge.gain: unknown key", "name_or_path: expected", "name: expected a maneuver name"):
        assert with_options(message, options) == message
    # A value the user typed that reads like an argument's name (a file called "input"): as it was.
    assert with_options("input: no such parameter file", options, typed={"input"}) == "input: no such parameter file"


def test_a_parameter_file_named_like_an_option_keeps_its_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["serve", "--params", "output", "--input", "native://127.0.0.1:0", "--duration", "0.1", "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    # Once "--output: no such parameter file"; the option it came from in front of the path.
    assert err.startswith("cueing: error: --params: output: no such parameter file"), err


@pytest.mark.parametrize("command", [["run", "--maneuver", "seed-otolith-impulse"],
                                     ["score", "--vehicle", "v.csv", "--simulator", "s.csv"], ["omct"]])
def test_head_takes_a_negative_value_after_a_space(monkeypatch, capsys, command):
    # `--head -0.3,0,-1` ended in "argument --head: expected one argument": argparse reads a value
    # starting with '-' that is not one negative number as an option.
    import cueing.cli as cli

    heads = []
    for handler in ("_run", "_score", "_omct"):
        monkeypatch.setattr(cli, handler, lambda args: heads.append(args.head) or 0)
    assert main([*command, "--head", "-0.3,0,-1"]) == 0
    monkeypatch.setattr(sys, "argv", ["cueing", *command, "--head", "-1e-1,0.2,-1.5"])  # the console entry point
    assert main() == 0
    assert heads == [(-0.3, 0.0, -1.0), (-0.1, 0.2, -1.5)]
    # Not three numbers: the head's own message, not argparse's "expected one argument".
    with pytest.raises(SystemExit) as stop:
        main([*command, "--head", "-0.3,0"])
    assert stop.value.code == 2
    assert "argument --head: expected three finite numbers X,Y,Z in metres, got '-0.3,0'" in capsys.readouterr().err


def test_outputs_are_checked_before_anything_is_computed(tmp_path, capsys):
    # cueing omct --json my_filter.py replaced the team's filter by the figures; --out naming a
    # file, or --json in a directory that is not there, failed after the whole computation (45 s
    # of an external filter's OMCT) with a message that named neither option.
    program = tmp_path / "my_filter.py"
    program.write_text("print('a team filter')\n")
    source = program.read_bytes()
    from cueing.washout import ClassicalParams

    params = ClassicalParams().to_toml(tmp_path / "params.toml")
    params_text = params.read_text()
    a_file = tmp_path / "afile"
    a_file.write_text("")
    vehicle = tmp_path / "v.csv"
    for argv, message in (
            (["omct", "--filter", f"external:{sys.executable} {program}", "--json", str(program)],
             f"--json: expected a file other than the inputs, got '{program}'"),
            (["omct", "--params", str(params), "--json", str(params)], "--json: expected a file other than the inputs"),
            (["omct", "--out", str(a_file)], f"--out: expected a directory this command can write, got '{a_file}'"),
            (["omct", "--json", str(tmp_path / "nodir" / "o.json")], "--json: expected a file in an existing directory"),
            (["omct", "--json", str(tmp_path)], f"--json: expected a file, got '{tmp_path}', a directory"),
            (["score", "--vehicle", str(vehicle), "--simulator", str(vehicle), "--json", str(tmp_path / "no" / "s.json")],
             "--json: expected a file in an existing directory"),
            (["score", "--vehicle", str(vehicle), "--simulator", str(vehicle), "--out", str(a_file)],
             "--out: expected a directory this command can write"),
            (["run", "--maneuver", "seed-otolith-impulse", "--filter", f"external:{sys.executable} {program}",
              "--out", str(tmp_path)], None)):
        if message is None:  # the filter's program in --out under a name run writes: refused too
            program.rename(tmp_path / "legs.csv")
            argv[4] = f"external:{sys.executable} {tmp_path / 'legs.csv'}"
            message = "--out: expected a file other than the inputs"
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"cueing: error: {message}" in err and "Traceback" not in err
    assert (tmp_path / "legs.csv").read_bytes() == source and params.read_text() == params_text
    assert a_file.read_text() == "" and not (tmp_path / "nodir").exists() and not (tmp_path / "omct.txt").exists()


#: A directory no one here may write to, root included (procfs), for the os.access checks.
READ_ONLY_DIRECTORY = Path("/proc/sys")


@pytest.mark.skipif(not READ_ONLY_DIRECTORY.is_dir() or os.access(READ_ONLY_DIRECTORY, os.W_OK),
                    reason="no read-only directory for this user")
@pytest.mark.parametrize("command", ["omct", "score"])
def test_a_json_file_in_a_read_only_directory_is_refused_before_the_work(tmp_path, capsys, command):
    # It was found only when the JSON was written, after the OMCT's or the scoring's work.
    target = READ_ONLY_DIRECTORY / "o.json"
    vehicle = tmp_path / "v.csv"
    inputs = ["--vehicle", str(vehicle), "--simulator", str(vehicle)] if command == "score" else []
    assert main([command, *inputs, "--out", str(tmp_path / "out"), "--json", str(target)]) == 2
    err = capsys.readouterr().err
    assert (f"cueing: error: --json: expected a file this command can write, got '{target}' "
            f"('{READ_ONLY_DIRECTORY}' is not writable)") in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_an_unknown_argument_is_reported_with_the_subcommands_usage(capsys):
    # argparse printed the top-level "usage: cueing [-h] {figures,run,...}" for a typo in run's options.
    for argv, prog in ((["run", "--maneuver", "seed-otolith-impulse", "--bogus"], "cueing run"),
                       (["maneuvers", "list", "--x"], "cueing maneuvers")):
        with pytest.raises(SystemExit) as stop:
            main(argv)
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert f"usage: {prog} " in err and f"{prog}: error: unrecognized arguments: {argv[-1]}" in err


def test_a_head_in_millimetres_is_a_usage_error(capsys):
    # --head 0,0,-1000 (mm for m) ran, and scored about 9000 times the error.
    with pytest.raises(SystemExit) as stop:
        main(["run", "--maneuver", "seed-otolith-impulse", "--head=0,0,-1000"])
    assert stop.value.code == 2
    assert "--head: expected a head within 5 m of the platform's origin (X,Y,Z in metres, not millimetres)" \
        in capsys.readouterr().err


def test_a_run_without_a_seat_removes_an_earlier_runs_seat_log(tmp_path, capsys):
    # The classical run's seat.csv stayed beside an external filter's logs, and cueing score
    # --seat rx/seat.csv scored the external run with the classical one's seat (31.07 against 32.5).
    from pathlib import Path

    out = tmp_path / "rx"
    assert main(["run", "--maneuver", "seed-otolith-impulse", "--out", str(out)]) == 0
    assert (out / "seat.csv").is_file()
    program = Path(__file__).parent / "data" / "external_filter.py"
    assert main(["run", "--maneuver", "seed-otolith-impulse", "--filter", f"external:{sys.executable} {program}",
                 "--out", str(out)]) == 0
    assert not (out / "seat.csv").exists()
    assert "removed an earlier run's seat.csv: this filter drives no seat" in capsys.readouterr().out


@pytest.mark.parametrize("head", ["nan,0,-1", "0,inf,-1"])
def test_head_must_be_finite(capsys, head):
    # nan read as a number and the library refused it later as "head_position: ...".
    with pytest.raises(SystemExit) as stop:
        main(["run", "--maneuver", "seed-otolith-impulse", f"--head={head}"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert f"argument --head: expected three finite numbers X,Y,Z in metres, got '{head}'" in err
    assert "head_position" not in err


def test_tune_refuses_a_parameter_bounded_or_fixed_twice(tmp_path, capsys, monkeypatch):
    # The second --bound of a name replaced the first, silently.
    import cueing.tuning.driver as driver

    tuned = []

    class Tuned(Exception):
        pass

    def tune(*args, bounds=None, **kwargs):
        tuned.append(bounds)
        raise Tuned

    monkeypatch.setattr(driver, "tune", tune)
    out = tmp_path / "t"
    assert main(["tune", "--bound", "surge.hp_omega=0.5:3", "--bound", "sway.gain=0.2:0.8",
                 "--bound", "surge.hp_omega=1:2", "--out", str(out)]) == 2
    assert "cueing: error: --bound surge.hp_omega: expected one LOWER:UPPER, got two (0.5:3 and 1:2)" in \
        capsys.readouterr().err
    assert tuned == [] and not out.exists()
    with pytest.raises(Tuned):  # two names: both bounds reach the tune
        main(["tune", "--bound", "surge.hp_omega=0.5:3", "--bound", "sway.gain=0.2:0.8", "--out", str(out)])
    assert tuned == [{"surge.hp_omega": (0.5, 3.0), "sway.gain": (0.2, 0.8)}]
    assert main(["tune", "--fix", "surge.gain=0.5", "--fix", "surge.gain=0.7", "--out", str(out)]) == 2
    assert "cueing: error: --fix surge.gain: expected one VALUE, got two (0.5 and 0.7)" in capsys.readouterr().err
    assert len(tuned) == 1 and not out.exists()


def test_maneuvers_export_refuses_to_overwrite_a_file_without_force(tmp_path, capsys):
    from cueing import maneuvers
    from cueing.io import read_motion

    path = tmp_path / "kept.csv"
    path.write_text("a user's own file\n")
    assert main(["maneuvers", "export", "seed-otolith-impulse", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == (f"cueing: error: {path}: expected a file that does not exist, got an existing one; pass --force "
                   "to overwrite it\n")
    assert path.read_text() == "a user's own file\n"
    assert main(["maneuvers", "export", "seed-otolith-impulse", str(path), "--force"]) == 0
    assert (read_motion(path).specific_force == maneuvers.load("seed-otolith-impulse").specific_force).all()
    # A device is no file to keep: written to as before (/dev/stdout, a shell's >(gzip > f.gz)).
    assert main(["maneuvers", "export", "seed-otolith-impulse", os.devnull]) == 0


def test_ctrl_c_is_a_clean_stop_not_a_traceback(tmp_path, capsys):
    # A real SIGINT half a second into a run of the MPC over a 60-s flight (seconds of work): the
    # status a shell gives a Ctrl-C and one line, where there was a KeyboardInterrupt's traceback.
    import signal
    import threading

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # as at a terminal
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    try:
        timer.start()
        status = main(["run", "--maneuver", "jsbsim-737-turbulence", "--filter", "mpc", "--out", str(tmp_path)])
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert status == 130
    assert capsys.readouterr().err.startswith("cueing: interrupted")
    assert not (tmp_path / "trajectory.csv").exists()  # stopped before its files, not after


def test_head_reaches_the_filter_of_run_and_omct(tmp_path, capsys):
    # --head set only the point the pilot was scored at; the filter tilted about its default 1-m
    # head. With the tilt pivot at the head (1) and a pure surge, a head 1 m higher moves the
    # platform by exactly (r2 - R r2) - (r1 - R r1) = (sin pitch, 0, cos pitch - 1) m.
    import numpy as np

    from cueing import HeadMotion, io
    from cueing.cli import _washout, build_parser
    from platforms import load_platform

    t = np.arange(0.0, 20.0, 0.01)
    f = np.zeros((t.size, 3))
    f[:, 2] = -9.80665
    f[:, 0] = 1.5 * np.clip((t - 1.0) / 2.0, 0.0, 1.0)
    io.write_motion(tmp_path / "surge.csv", HeadMotion(t, f, np.zeros((t.size, 3))))
    (tmp_path / "p.toml").write_text("[tilt]\npivot = 1.0\n")
    pose = {}
    for height in (1, 2):
        out = tmp_path / f"h{height}"
        assert main(["run", "--maneuver", str(tmp_path / "surge.csv"), "--params", str(tmp_path / "p.toml"),
                     "--head", f"0,0,-{height}", "--out", str(out)]) == 0
        pose[height] = np.loadtxt(out / "trajectory.csv", delimiter=",", comments="#", skiprows=2)[:, 1:]
    pitch = pose[1][:, 4]
    assert pitch.max() > 0.05 and np.array_equal(pose[2][:, 3:], pose[1][:, 3:])
    expected = np.stack([np.sin(pitch), 0 * pitch, np.cos(pitch) - 1.0], axis=1)
    np.testing.assert_allclose(pose[2][:, :3] - pose[1][:, :3], expected, atol=1e-12)
    platform = load_platform("hexapod-1.2m")
    for argv in (["run", "--maneuver", "x", "--filter", "mpc"], ["omct", "--filter", "mpc"], ["omct"]):
        args = build_parser().parse_args([*argv, "--head", "0.1,0,-2"])
        assert _washout(args, platform).head_position.tolist() == [0.1, 0.0, -2.0]


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])
def test_a_stop_signal_ends_an_external_filter_too(tmp_path, signame):
    # SIGTERM (timeout, a cancelled CI job) and SIGHUP (a closed terminal) killed cueing at once and
    # left the external filter, in a session of its own, running with no parent.
    import signal
    import time

    pid_file = tmp_path / "filter.pid"
    program = tmp_path / "filter.py"
    program.write_text(f"import os, time\nopen({str(pid_file)!r}, 'w').write(str(os.getpid()))\ntime.sleep(300)\n")
    proc = subprocess.Popen([sys.executable, "-m", "cueing.cli", "run", "--maneuver", "seed-otolith-impulse",
                             "--filter", f"external:{sys.executable} {program}", "--out", str(tmp_path / "run")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (pid_file.exists() and pid_file.read_text()) and time.monotonic() < deadline:
        time.sleep(0.05)
    child = int(pid_file.read_text())
    proc.send_signal(getattr(signal, signame))
    err = proc.communicate(timeout=30)[1]
    outlived = True
    for _ in range(100):  # the filter's group is killed on the way out
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            outlived = False
            break
        time.sleep(0.05)
    if outlived:
        os.kill(child, signal.SIGKILL)  # not left behind by a failing test either
    assert not outlived, f"the external filter (pid {child}) outlived cueing"
    assert proc.returncode == 128 + getattr(signal, signame), err
    assert "Traceback" not in err and signame in err


def test_run_steps_the_filter_at_the_maneuvers_own_sample_time(tmp_path):
    # The filters were built for 100 Hz whatever the maneuver: a 50-Hz log ended in "motion:
    # expected dt = 0.01 s (the filter's), got 0.02 s; resample explicitly", with no way to.
    import numpy as np

    from cueing import HeadMotion, io

    t = np.arange(0.0, 10.0, 0.02)
    f = np.zeros((t.size, 3))
    f[:, 2] = -9.80665
    f[:, 1] = np.where(t > 1.0, 1.0, 0.0)
    io.write_motion(tmp_path / "m50.csv", HeadMotion(t, f, np.zeros((t.size, 3))))
    for name in ("classical", "mpc"):
        out = tmp_path / name
        assert main(["run", "--maneuver", str(tmp_path / "m50.csv"), "--filter", name, "--out", str(out)]) == 0
        pose = np.loadtxt(out / "trajectory.csv", delimiter=",", comments="#", skiprows=2)
        assert np.allclose(np.diff(pose[:, 0]), 0.02) and np.abs(pose[:, 2]).max() > 1e-3  # it swayed


def test_a_maneuver_sampled_slower_than_10_hz_is_refused_by_name(tmp_path, capsys):
    # A filter steps at its maneuver's sample time, and no filter or limiter takes one over 0.1 s
    # (a dt of 10 meant as 10 ms): the message named dt, which the user never typed.
    import numpy as np

    from cueing import HeadMotion, io

    t = np.arange(0.0, 20.0, 0.2)
    f = np.zeros((t.size, 3))
    f[:, 2] = -9.80665
    io.write_motion(tmp_path / "slow.csv", HeadMotion(t, f, np.zeros((t.size, 3))))
    slow = str(tmp_path / "slow.csv")
    for argv, prefix in ((["run", "--maneuver", slow], "--maneuver"),
                         (["tune", "--maneuvers", slow, "seed-canal-impulse", "--budget", "50"], f"--maneuvers: {slow}")):
        assert main(argv + ["--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert f"error: {prefix}: expected a sample time of at most 0.1 s" in err and "got 0.2 s" in err, err
    assert not (tmp_path / "out").exists()


def test_score_of_a_runs_own_logs_with_its_seat_is_the_runs_cost(tmp_path):
    # cueing run drives the seat, but wrote no seat log, so cueing score of the run's own logs
    # scored the seat as idle: 152.3 against the run's 139.5 on a Dutch roll (seat_left 2.84 vs 1.30).
    import json

    from cueing import maneuvers
    from cueing.evaluation import evaluate
    from cueing.washout import ClassicalWashout

    name = "jsbsim-c172x-dutch-roll"
    assert main(["maneuvers", "export", name, str(tmp_path / "vehicle.csv")]) == 0
    assert main(["run", "--maneuver", str(tmp_path / "vehicle.csv"), "--out", str(tmp_path / "run")]) == 0
    expected = evaluate(ClassicalWashout(), maneuvers.load(name)).cost.total
    totals = {}
    for label, extra in (("with", ["--seat", str(tmp_path / "run" / "seat.csv")]), ("without", [])):
        assert main(["score", "--vehicle", str(tmp_path / "vehicle.csv"), "--simulator",
                     str(tmp_path / "run" / "trajectory.csv"), "--platform-at-rest", *extra,
                     "--out", str(tmp_path / label), "--json", str(tmp_path / f"{label}.json")]) == 0
        totals[label] = json.loads((tmp_path / f"{label}.json").read_text())["total_cost"]
    assert totals["with"] == pytest.approx(expected, rel=1e-6)
    assert abs(totals["without"] - expected) > 0.01 * expected  # the seat counts here


def test_a_ctrl_c_that_an_import_turned_into_an_import_error_is_a_clean_stop(monkeypatch, capsys):
    # A Ctrl-C while an extension module initialises (matplotlib's Agg, in cueing tune's report)
    # comes out as "ImportError: initialization failed", caused by the KeyboardInterrupt: it was a
    # traceback with status 1. Any other error stays a traceback.
    import cueing.cli as cli

    def interrupted_import(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as stop:
            raise ImportError("initialization failed") from stop

    monkeypatch.setattr(cli, "_maneuvers_list", interrupted_import)
    assert main(["maneuvers", "list"]) == 130
    assert capsys.readouterr().err.startswith("cueing: interrupted")

    def broken_import(args):
        raise ImportError("initialization failed")

    monkeypatch.setattr(cli, "_maneuvers_list", broken_import)
    with pytest.raises(ImportError):
        main(["maneuvers", "list"])


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full here")
def test_a_full_disk_is_one_line_not_a_traceback(capsys):
    # The write fails where the file is flushed, so the OSError names no file: it was re-raised.
    assert main(["maneuvers", "export", "seed-common-lateral-force", "/dev/full"]) == 2
    assert capsys.readouterr().err == ("cueing: error: writing an output failed: No space left on device; what was "
                                       "written before it is kept\n")


def test_a_file_name_that_is_not_utf8_is_shown_escaped(tmp_path, capsys):
    # Its surrogate escapes (as sys.argv holds them) reached matplotlib's font code, a TypeError
    # after trajectory.csv was written, and report.md's encoder, a UnicodeEncodeError.
    name = os.fsdecode(os.path.join(os.fsencode(tmp_path), b"m_\xff.csv"))
    assert main(["maneuvers", "export", "seed-otolith-impulse", name]) == 0
    out = tmp_path / "run"
    assert main(["run", "--maneuver", name, "--out", str(out)]) == 0
    assert (out / "perception.png").stat().st_size > 10_000
    assert main(["score", "--vehicle", name, "--simulator", str(out / "trajectory.csv"), "--out",
                 str(tmp_path / "score")]) == 0
    assert "m_\\xff.csv" in (tmp_path / "score" / "report.md").read_text(encoding="utf-8")
    capsys.readouterr()


def test_a_run_whose_seat_command_no_log_holds_writes_nothing(tmp_path, capsys):
    # A 40-g lateral force (inside the reader's 50 g) asks the seat for 40.6 g: trajectory.csv and
    # legs.csv were written over an earlier run's, then the seat log refused it (naming lateral_g,
    # no option), and the earlier seat.csv and plots were left beside the new logs.
    import numpy as np

    from cueing import HeadMotion
    from cueing.io import write_motion

    t = np.arange(300) * 0.01
    f = np.zeros((300, 3))
    f[:, 2] = -9.80665
    f[100:110, 1] = 400.0
    write_motion(tmp_path / "kick.csv", HeadMotion(t, f, np.zeros((300, 3))))
    out = tmp_path / "run"
    assert main(["run", "--maneuver", "seed-otolith-impulse", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert main(["run", "--maneuver", str(tmp_path / "kick.csv"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--maneuver: expected motion whose seat command a seat log can hold (at most 9 g)" in err
    assert "lateral command reaches 40.6 g at t = 1 s" in err and "nothing was written" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_coarse_simulator_log_names_the_option_that_scores_it(tmp_path, capsys):
    # A 10-Hz log against a 100-Hz vehicle pointed the user of cueing score to max_step_ratio=, an
    # argument of the library the command did not have.
    import numpy as np

    from cueing import io
    from cueing.felt_motion import felt_motion
    from platforms import PoseTrajectory

    t = np.arange(0.0, 20.0, 0.01)
    pose = np.zeros((t.size, 6))
    pose[:, 0] = 0.05 * np.sin(0.5 * t)
    io.write_motion(tmp_path / "vehicle.csv", felt_motion(PoseTrajectory(t, pose), (0.0, 0.0, -1.0)))
    io.write_trajectory(tmp_path / "sim10.csv", t[::10], pose[::10])
    argv = ["score", "--vehicle", str(tmp_path / "vehicle.csv"), "--simulator", str(tmp_path / "sim10.csv"),
            "--out", str(tmp_path / "s")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "cueing score's --max-step-ratio" in err and "Traceback" not in err
    assert main([*argv, "--max-step-ratio", "10"]) == 0  # the option it names exists and scores the log
    assert "Resampled" in capsys.readouterr().out
    assert main([*argv, "--max-step-ratio", "-1"]) == 2
    assert capsys.readouterr().err.startswith("cueing: error: --max-step-ratio: expected a finite value > 0")


def test_a_hanging_external_filter_names_the_timeout_option(tmp_path, capsys):
    # "within timeout_s = 30 s" named a library argument; run and omct had no option to give a slow
    # program longer (or a hung one less).
    import time

    program = tmp_path / "hang.py"
    program.write_text("import sys, time\nsys.stdin.read()\ntime.sleep(60)\n")
    argv = ["run", "--maneuver", "seed-otolith-impulse", "--filter", f"external:{sys.executable} {program}",
            "--out", str(tmp_path / "o")]
    start = time.monotonic()
    assert main([*argv, "--timeout", "0.5"]) == 2
    assert time.monotonic() - start < 20  # killed after the given 0.5 s, not the default 30
    err = capsys.readouterr().err
    assert "within timeout_s = 0.5 s" in err and "cueing run's and omct's --timeout" in err
    assert main([*argv, "--timeout", "0"]) == 2
    assert capsys.readouterr().err.startswith("cueing: error: --timeout: expected a finite value > 0")
    for command in (["run", "--maneuver", "seed-otolith-impulse"], ["omct"]):
        assert main([*command, "--timeout", "5", "--out", str(tmp_path / "c")]) == 2
        assert capsys.readouterr().err.startswith("cueing: error: --timeout: expected only with --filter external:")


def test_omct_writes_what_it_measured_when_some_runs_fail(tmp_path, capsys, monkeypatch):
    # One run past the pose bound lost the whole OMCT: exit 2, nothing written, the message naming a
    # sample and not the test. Now that run's points are FAILED, the rest written, the status 1.
    import json

    import numpy as np

    import cueing.cli as cli
    from cueing.errors import InputError
    from cueing.washout import ClassicalWashout

    class FailsSlowSurge(ClassicalWashout):
        def run(self, motion):
            surge = np.ptp(motion.specific_force[:, 0]) > 0 and not motion.angular_velocity.any()
            if surge and len(motion) > 15_000:  # at 0.1 rad/s
                raise InputError("a filter: sample 6658 (t = 66.58 s): expected x at most 10 m, got 10.1 m")
            return super().run(motion)

    monkeypatch.setattr(cli, "_washout", lambda args, platform, dt=0.01: FailsSlowSurge(platform=platform, dt=dt))
    out = tmp_path / "o"
    assert main(["omct", "--out", str(out), "--json", str(tmp_path / "omct.json")]) == cli.OMCT_FAILED_STATUS != 0
    captured = capsys.readouterr()
    assert "the filter failed 1 of the OMCT's runs (2 of 120 points" in captured.err and "Traceback" not in captured.err
    assert "surge, surge->pitch at 0.1 rad/s: a filter: sample 6658" in captured.out
    table = (out / "omct.txt").read_text()
    surge = next(line for line in table.splitlines() if line.startswith("surge "))
    assert surge.split()[1:3] == ["gain", "FAILED"] and "FAILED" not in surge.split()[3:]
    assert (out / "omct.png").exists()
    data = json.loads((tmp_path / "omct.json").read_text())
    assert data["tests"]["surge"]["failed"][0].startswith("a filter: sample 6658")
    assert data["tests"]["surge"]["gain"][0] is None and data["tests"]["surge"]["gain"][1] is not None


def test_an_omct_run_that_fails_first_is_an_error_naming_the_test_and_the_option(tmp_path, capsys):
    assert main(["omct", "--filter", "external:/nonexistent/filter", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1].startswith("cueing: error: OMCT pitch, pitch->surge at 0.1 rad/s: --filter: expected a "
                                           "program that can be started"), err
    assert not (tmp_path / "o").exists()


def test_the_filter_help_and_a_failing_program_say_which_protocol(tmp_path, capsys):
    # A program written for the stream header failed in omct/run with only "exit status 1".
    from cueing.cli import build_parser

    for command in ("run", "omct"):
        sub = build_parser()._subparsers._group_actions[0].choices[command]
        text = " ".join(sub.format_help().split())
        assert "batch protocol" in text and "# cueing motion log" in text and "cueing.scoring.blackbox" in text
    program = tmp_path / "stream_only.py"
    program.write_text("import sys\nif not sys.stdin.readline().startswith('# cueing stream 1'):\n"
                       "    sys.exit('stream header expected')\n")
    assert main(["run", "--maneuver", "seed-otolith-impulse", "--filter", f"external:{sys.executable} {program}",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "expected exit status 0 (batch protocol: the whole motion CSV in, starting '# cueing motion log'" in err
    assert "got exit status 1" in err and "stream header expected" in err


@pytest.mark.parametrize("stop", [KeyboardInterrupt(), ImportError("initialization failed")])
def test_a_ctrl_c_while_the_commands_are_imported_is_one_line_and_status_130(monkeypatch, capsys, stop):
    # build_parser imports the serve and tune modules (seconds on a loaded machine): a Ctrl-C there
    # printed a traceback.
    import cueing.cli as cli

    def interrupted_import():
        if isinstance(stop, ImportError):
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt:
                raise stop
        raise stop

    monkeypatch.setattr(cli, "build_parser", interrupted_import)
    assert main(["omct"]) == 130
    err = capsys.readouterr().err
    assert err.startswith("cueing: interrupted;") and len(err.splitlines()) == 1


# -- cueing platform ----------------------------------------------------------------------------------

def _platform_file(tmp_path, name, edit):
    """hexapod-1.2m's file with ``edit(data)`` applied, saved as ``name``.toml."""
    import tomli_w

    from platforms import load_platform, platform_to_dict

    data = platform_to_dict(load_platform("hexapod-1.2m"))
    data["name"] = name
    edit(data)
    path = tmp_path / f"{name}.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def test_platform_list_and_check_of_the_built_in_platforms(capsys):
    assert main(["platform", "list"]) == 0
    listed = capsys.readouterr().out
    assert "hexapod-1.2m" in listed and "hexapod-24in" in listed
    # The limiter's box: the whole stroke on hexapod-1.2m, 10 mm in from each end on hexapod-24in,
    # whose whole stroke box reaches past a singular surface (conditioned_margin's docstring).
    assert main(["platform", "check", "hexapod-1.2m"]) == 0
    out = capsys.readouterr().out
    assert "legs: stroke 1.045 to 1.375 m (0.33 m), speed 0.5 m/s, acceleration 6.9 m/s^2" in out
    assert "legs kept 0 mm in from each stroke end (the whole stroke)" in out
    assert "warning" not in out and "usable by every filter" in out
    assert main(["platform", "check", "hexapod-24in"]) == 0
    assert "legs kept 10 mm in from each stroke end" in capsys.readouterr().out


def test_platform_check_refuses_a_stroke_the_limiter_cannot_take_and_says_what_to_change(tmp_path, capsys):
    # Each platform joint on the line of its base joint (0.6 of its radius): the legs point at the
    # centre and cannot resist a yaw. The file loads (the Jacobian at neutral is not singular to
    # 1e10), but every filter refused it later, naming neither a cause nor a remedy.
    # A user's file (the trial's, its coordinates to 0.1 mm: condition number 4.6e5 at neutral).
    path = tmp_path / "radial.toml"
    path.write_text(
        'name = "radial"\n[geometry]\n'
        "base_joints = [[0.8912, -0.1253, 0], [0.8912, 0.1253, 0], [-0.3371, 0.8345, 0], [-0.5541, 0.7092, 0], "
        "[-0.5541, -0.7092, 0], [-0.3371, -0.8345, 0]]\n"
        "platform_joints = [[0.5347, -0.0752, 0], [0.5347, 0.0752, 0], [-0.2023, 0.5007, 0], [-0.3325, 0.4255, 0], "
        "[-0.3325, -0.4255, 0], [-0.2023, -0.5007, 0]]\n"
        "neutral_position = [0, 0, -0.75]\n"
        "[limits]\nleg_min = 0.7119\nleg_max = 0.9519\nleg_speed_max = 0.35\nleg_accel_max = 5.0\n")
    assert main(["platform", "check", str(path)]) == 2
    captured = capsys.readouterr()
    assert "warning: the geometry is near singular at neutral" in captured.out
    assert "singular or unsolvable even" in captured.err and "spread its joints" in captured.err


def test_platform_check_warns_of_a_neutral_pose_at_a_stroke_end(tmp_path, capsys):
    # leg_min a tenth of a millimetre below the neutral legs: it loads, and the platform can hardly
    # move down (the limiter changed 699 of 801 samples of a run).
    from platforms import load_platform

    shortest = float(load_platform("hexapod-1.2m").neutral_legs.min())
    path = _platform_file(tmp_path, "bottom", lambda data: data["limits"].update(leg_min=shortest - 1e-4))
    assert main(["platform", "check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "nearest stroke end 0.1 mm" in out
    assert "warning: the neutral pose is within 10% of the stroke of a stroke end" in out
