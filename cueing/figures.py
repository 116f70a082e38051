"""Redraw the seed report's Figures 25-40 (Gum 1973, Section III) from the models, as PNG files."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cueing import seed_report  # noqa: E402

_FREQUENCY_TITLES = {
    "canal_velocity": ("fig25_canal_velocity_frequency_response", "Semicircular canal, velocity input (Fig. 25)",
                       "perceived / actual angular velocity"),
    "canal": ("fig26_canal_frequency_response", "Semicircular canal, acceleration input (Fig. 26)",
              "perceived angular velocity / angular acceleration [s]"),
    "otolith": ("fig27_otolith_frequency_response", "Otolith (Fig. 27)",
                "perceived / actual specific force"),
    "neck_spindle": ("fig28_head_muscle_frequency_response", "Head/muscle spindle (Fig. 28)",
                     "spindle feedback / disturbance acceleration [s^2]"),
    "seat_pressure": ("fig29_body_pressure_frequency_response", "Body pressure (Fig. 29)",
                      "pressure / force [Pa/N]"),
}


def _save(fig, out: Path, stem: str) -> Path:
    path = out / f"{stem}.png"
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _frequency_figures(out: Path) -> list[Path]:
    paths = []
    for name, (w, gain, phase) in seed_report.frequency_responses().items():
        stem, title, ylabel = _FREQUENCY_TITLES[name]
        fig, (ax_gain, ax_phase) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        hz = w / (2 * np.pi)
        ax_gain.loglog(hz, gain)
        ax_gain.set_ylabel(f"gain, {ylabel}")
        ax_gain.set_title(title)
        ax_phase.semilogx(hz, phase)
        ax_phase.set_ylabel("phase [deg]")
        ax_phase.set_xlabel("frequency [Hz]")
        for ax in (ax_gain, ax_phase):
            ax.grid(True, which="both", alpha=0.3)
            ax.axvline(0.1, color="grey", lw=0.8, ls="--")
            ax.axvline(2.0, color="grey", lw=0.8, ls=":")
        paths.append(_save(fig, out, stem))
    return paths


def _time_figure(out: Path, stem: str, cases, rows, scale=None) -> Path:
    """One panel per row: each row lists (dict, key, label, unit scale, unit)."""
    cases = cases if isinstance(cases, list) else [cases]
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 2.3 * len(rows)), sharex=True, squeeze=False)
    for ax, (where, key, label, factor, unit) in zip(axes[:, 0], rows):
        for case in cases:
            series = getattr(case, where)[key]
            ax.plot(case.t, factor * series, label=case.title if len(cases) > 1 else None)
        text = f"{label} [{unit}]"
        ax.set_ylabel(text if len(text) <= 28 else f"{label}\n[{unit}]")  # a long one ran into the next panel's
        ax.grid(True, alpha=0.3)
        ax.axhline(0.0, color="black", lw=0.5)
    axes[0, 0].set_title(cases[0].title if len(cases) == 1 else cases[0].title.split(",")[0] + f" ({stem[:5]})")
    if len(cases) > 1:
        axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    return _save(fig, out, stem)


def draw_seed_figures(out_dir, progress=print) -> list[Path]:
    """Draw Figures 25-40 into ``out_dir`` (created if missing); returns the PNG paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    deg = float(np.degrees(1.0))
    paths = _frequency_figures(out)
    progress(f"  frequency responses: {len(paths)} figures")
    specs = [
        ("fig30_canal_impulse", seed_report.canal_impulse(),
         [("inputs", "angular_acceleration", "angular acceleration", deg, "deg/s^2"),
          ("outputs", "cupula", "cupula", deg, "deg/s equiv."),
          ("outputs", "perceived_angular_velocity", "perceived angular velocity", deg, "deg/s")]),
        ("fig31_canal_doublet", seed_report.canal_doublet(),
         [("inputs", "angular_acceleration", "angular acceleration", deg, "deg/s^2"),
          ("outputs", "cupula", "cupula", deg, "deg/s equiv."),
          ("outputs", "perceived_angular_velocity", "perceived angular velocity", deg, "deg/s")]),
        ("fig32_otolith_impulse", seed_report.otolith_impulse(),
         [("inputs", "specific_force", "specific force", 1.0, "m/s^2"),
          ("outputs", "displacement", "otolith displacement", 1.0, "m/s^2 equiv."),
          ("outputs", "perceived_specific_force", "perceived specific force", 1.0, "m/s^2")]),
        ("fig33_otolith_doublet", seed_report.otolith_doublet(),
         [("inputs", "specific_force", "specific force", 1.0, "m/s^2"),
          ("outputs", "displacement", "otolith displacement", 1.0, "m/s^2 equiv."),
          ("outputs", "perceived_specific_force", "perceived specific force", 1.0, "m/s^2")]),
        ("fig34_head_commands", seed_report.head_commands(),
         [("inputs", "head_angle_command", "command", deg, "deg"),
          ("outputs", "head_angle", "head angle", deg, "deg"),
          ("outputs", "spindle_feedback", "spindle feedback", deg, "deg equiv.")]),
        ("fig35_head_disturbances", seed_report.head_disturbances(),
         [("inputs", "disturbance_acceleration", "disturbance", 1.0, "rad/s^2"),
          ("outputs", "head_angle", "head angle", deg, "deg"),
          ("outputs", "spindle_feedback", "spindle feedback", deg, "deg equiv.")]),
        ("fig36_seat_impulses", seed_report.seat_impulses(),
         [("inputs", "force", "force", 1.0, "N"),
          ("outputs", "body_displacement", "body displacement", 1e3, "mm"),
          ("outputs", "seat_displacement", "seat displacement", 1e3, "mm"),
          ("outputs", "compression", "compression", 1e3, "mm")]),
        ("fig37_seat_doublet", seed_report.seat_doublet(),
         [("inputs", "force", "force", 1.0, "N"),
          ("outputs", "compression", "compression", 1e3, "mm"),
          ("outputs", "perceived_pressure", "perceived pressure", 1e-3, "kPa")]),
    ]
    lateral = seed_report.lateral_aircraft()
    specs += [
        ("fig38_lateral_aircraft", lateral,
         [("inputs", "rudder", "rudder step", 1.0, "-"),
          ("inputs", "sideslip", "sideslip", deg, "deg"),
          ("inputs", "sideslip_rate", "sideslip rate", deg, "deg/s"),
          ("inputs", "sideslip_acceleration", "sideslip acceleration", deg, "deg/s^2")]),
        ("fig39_lateral_responses", lateral,
         [("inputs", "lateral_specific_force", "lateral specific force", 1.0, "m/s^2"),
          ("outputs", "perceived_lateral_force", "otolith perceived", 1.0, "m/s^2"),
          ("inputs", "yaw_rate", "yaw rate", deg, "deg/s"),
          ("outputs", "perceived_yaw_rate", "canal perceived", deg, "deg/s")]),
        ("fig40_common_lateral_force", seed_report.common_lateral_force(),
         [("inputs", "lateral_specific_force", "lateral specific force", 1.0, "m/s^2"),
          ("outputs", "otolith", "otolith perceived", 1.0, "m/s^2"),
          ("outputs", "neck_spindle", "neck spindle", deg, "deg equiv."),
          ("outputs", "seat_pressure_left", "left tuberosity pressure", 1e-3, "kPa")]),
    ]
    for stem, cases, rows in specs:
        paths.append(_time_figure(out, stem, cases, rows))
        progress(f"  {stem}.png")
    return paths
