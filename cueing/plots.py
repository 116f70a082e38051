"""Plots of one pipeline run: perception per channel, legs against their stroke, seat pressure."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.text  # noqa: E402
import numpy as np  # noqa: E402

from cueing.perception import CHANNELS  # noqa: E402

_DISPLAY = {"rad/s": (np.degrees(1.0), "deg/s"), "rad": (np.degrees(1.0), "deg"), "Pa": (1e-3, "kPa"),
            "m/s^2": (1.0, "m/s^2")}


def perception_figure(evaluation, path, title: str = "") -> Path:
    """Vehicle against simulator perception, one panel per channel, thresholds shaded."""
    fig, axes = plt.subplots(3, 3, figsize=(13, 8), sharex=True)
    t = evaluation.vehicle.t
    for ax, name in zip(axes.ravel(), CHANNELS):
        scale, unit = _DISPLAY[evaluation.vehicle.units[name]]
        rest = evaluation.vehicle.rest[name]
        veh = (evaluation.vehicle[name] - rest) * scale
        sim = (evaluation.simulator[name] - rest) * scale
        upper, lower = evaluation.vehicle.thresholds[name]
        ax.axhspan(-lower * scale, upper * scale, color="grey", alpha=0.15, lw=0)
        ax.plot(t, veh, label="vehicle", lw=1.2)
        ax.plot(t, sim, label="simulator", lw=1.0)
        c = evaluation.cost.channels[name]
        ax.set_title(f"{name}: rms {c.rms:.2f} thr, false {100 * c.false_cue_fraction:.0f} %, "
                     f"missing {100 * c.missing_cue_fraction:.0f} %", fontsize=8)
        ax.set_ylabel(f"[{unit}]" + (" - 1 g" if rest else ""), fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title or f"Perception, vehicle vs simulator (total cost {evaluation.cost.total:.4g})")
    return _save(fig, path)


def legs_figure(evaluation, platform, path, title: str = "") -> Path:
    """Leg lengths against the stroke limits, and leg speed against its limit."""
    t = evaluation.trajectory.t
    legs = platform.leg_lengths(evaluation.trajectory.pose)
    speed = np.vstack([np.zeros((1, 6)), np.diff(legs, axis=0) / evaluation.trajectory.dt])
    fig, (ax_len, ax_speed) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for i in range(6):
        ax_len.plot(t, legs[:, i], lw=1, label=f"leg {i + 1}")
        ax_speed.plot(t, speed[:, i], lw=1)
    for value in (platform.leg_min, platform.leg_max):
        ax_len.axhline(value, color="red", lw=1, ls="--")
    for value in (-platform.leg_speed_max, platform.leg_speed_max):
        ax_speed.axhline(value, color="red", lw=1, ls="--")
    ax_len.set_ylabel("leg length [m]")
    ax_speed.set_ylabel("leg speed [m/s]")
    ax_speed.set_xlabel("time [s]")
    ax_len.legend(fontsize=7, ncol=6)
    verdict = "inside the envelope" if evaluation.envelope.ok else f"{len(evaluation.envelope.violations)} violations"
    ax_len.set_title(title or f"Legs of {platform.name}: {verdict}, peak stroke use "
                     f"{100 * np.max(evaluation.envelope.stroke_use):.0f} %")
    for ax in (ax_len, ax_speed):
        ax.grid(True, alpha=0.3)
    return _save(fig, path)


def seat_figure(evaluation, path) -> Path:
    """The seat channel: perceived pressure in vehicle and simulator, and the seat's own pressure."""
    t = evaluation.vehicle.t
    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for ax, side, k in zip(axes, ("seat_left", "seat_right"), (0, 1)):
        ax.plot(t, evaluation.vehicle[side] * 1e-3, label="perceived, vehicle")
        ax.plot(t, evaluation.simulator[side] * 1e-3, label="perceived, simulator")
        if evaluation.seat_pressure is not None:
            ax.plot(t, evaluation.seat_pressure[:, k] * 1e-3, label="seat block pressure change", ls="--")
        ax.set_ylabel(f"{side} [kPa]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("Seat pressure (tuberosities)")
    return _save(fig, path)


def printable(text: str) -> str:
    """``text`` with the bytes of a file name that are not UTF-8 (Python's surrogate escapes of
    them, as in ``sys.argv``) as ``\\xNN``: a title or a report can show them, and matplotlib's
    font code refused them with a TypeError."""
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def _save(fig, path) -> Path:
    path = Path(path)
    for text in fig.findobj(matplotlib.text.Text):
        text.set_text(printable(text.get_text()))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
