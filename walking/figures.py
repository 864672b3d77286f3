"""The method's figures, as PNGs: one swing under both mid-point rules (from the
parameters alone) and the CoM and each foot, desired vs actual (from a walk's log).
matplotlib (the Agg backend, no display) is imported when a figure is drawn."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from walking.params import WalkParams

SWING_FIGURE_SAMPLES = 400  # points of each swing figure's curves
# The figures' margins, as fractions of the figure (matplotlib's subplots_adjust): fixed
# ones, which fit the labels, cost about 0.13 s less per figure than tight_layout.
SWING_FIGURE_MARGINS = dict(left=0.03, right=0.98, bottom=0.13, top=0.9, wspace=0.3)
TRACKING_FIGURE_MARGINS = dict(left=0.1, right=0.97, bottom=0.08, top=0.95, hspace=0.12)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_swing_plots(p: WalkParams, out_dir: Path) -> list[Path]:
    """The method's swing figures: the swing trajectory, its velocity and acceleration for
    both mid-point rules (a full step mid-walk: 2 x step_length forward); they need the
    parameters only, so the CLI draws them while the robot walks."""
    from walking.params import SWING_RULES
    from walking.swing import make_swing_planner, mid_walk_swing

    plt = _pyplot()
    written = []
    for rule in SWING_RULES:
        ts, pos, vel, acc = mid_walk_swing(p, make_swing_planner(rule), SWING_FIGURE_SAMPLES)
        fig = plt.figure(figsize=(13, 4))
        ax = fig.add_subplot(1, 3, 1, projection="3d")
        ax.plot(pos[:, 0], pos[:, 1], pos[:, 2])
        ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title=f"swing path ({rule})")
        for k, (data, label) in enumerate(((vel, "velocity [m/s]"),
                                           (acc, "acceleration [m/s^2]"))):
            ax2 = fig.add_subplot(1, 3, 2 + k)
            for i, a in enumerate("xyz"):
                ax2.plot(ts, data[:, i], label=a)
            ax2.axvline(p.t_ssp / 2, color="grey", lw=0.5)
            ax2.set(xlabel="t [s]", ylabel=label, title=label.split()[0])
            ax2.legend()
        fig.subplots_adjust(**SWING_FIGURE_MARGINS)
        path = out_dir / f"swing_{rule}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def write_tracking_plots(arr: Mapping[str, np.ndarray], out_dir: Path) -> list[Path]:
    """The CoM and each foot, desired vs actual (DART's), from a log's arrays
    (`Recorder.arrays`)."""
    plt = _pyplot()
    written = []
    for key, title in (("com", "CoM"), ("left", "left foot"), ("right", "right foot")):
        fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        for i, a in enumerate("xyz"):
            axes[i].plot(arr["t"], arr[f"{key}_des"][:, i], "--", label="desired")
            axes[i].plot(arr["t"], arr[key][:, i], label="actual (DART)")
            axes[i].set_ylabel(f"{a} [m]")
        axes[0].legend()
        axes[0].set_title(f"{title}: desired vs actual")
        axes[-1].set_xlabel("t [s]")
        fig.subplots_adjust(**TRACKING_FIGURE_MARGINS)
        path = out_dir / f"{key if key == 'com' else key + '_foot'}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written
