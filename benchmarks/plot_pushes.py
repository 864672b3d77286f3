"""Polar plot of the largest push survived by direction, step adjustment off and dcm on
one figure per preset and moment, from benchmarks/pushes.py's results (no fall within its
window).

    python benchmarks/plot_pushes.py [RESULTS.json ...] [--out assets/dcm_pushes.png]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("results", type=Path, nargs="*",
                        default=[HERE / "dcm_push_results.json"])
    parser.add_argument("--out", type=Path, default=HERE.parent / "assets" / "dcm_pushes.png")
    args = parser.parse_args()
    rows = [r for path in args.results for r in json.loads(path.read_text())]
    panels = sorted({(r["preset"], r["moment"]) for r in rows})
    fig, axes = plt.subplots(1, len(panels), subplot_kw={"projection": "polar"},
                             figsize=(4.2 * len(panels), 4.4), squeeze=False)
    for ax, (preset, moment) in zip(axes[0], panels, strict=True):
        for setting, style in (("off", "o--"), ("dcm", "s-")):
            mine = sorted((r for r in rows if (r["preset"], r["moment"], r["step_adjustment"])
                           == (preset, moment, setting)), key=lambda r: r["direction_deg"])
            if not mine:
                continue
            angles = [math.radians(r["direction_deg"]) for r in mine]
            values = [r["largest_survived_ns"] for r in mine]
            ax.plot(angles + angles[:1], values + values[:1], style, label=setting)
        ax.set_title(f"{preset}, mid second {moment.upper()}\nlargest push survived [N s]",
                     fontsize=9)
        ax.set_theta_zero_location("E")
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
