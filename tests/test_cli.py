import subprocess
import sys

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
