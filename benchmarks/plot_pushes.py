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
    parser.add_argument("--target", type=Path, nargs="*", default=[],
                        help="benchmarks/dcm_target.py results: each push drawn as a "
                             "marker at its impulse, filled if it walked, a cross if not")
    args = parser.parse_args()
    targets = [r for path in args.target for r in json.loads(path.read_text())]
    rows = [r for path in args.results for r in json.loads(path.read_text())]
    panels = sorted({(r["preset"], r["moment"]) for r in rows})
    fig, axes = plt.subplots(1, len(panels), subplot_kw={"projection": "polar"},
                             figsize=(6.8 * len(panels), 4.4), squeeze=False)
    for ax, (preset, moment) in zip(axes[0], panels, strict=True):
        for setting, style in (("off", "o--"), ("dcm", "s-")):
            mine = sorted((r for r in rows if (r["preset"], r["moment"], r["step_adjustment"])
                           == (preset, moment, setting)), key=lambda r: r["direction_deg"])
            if not mine:
                continue
            angles = [math.radians(r["direction_deg"]) for r in mine]
            values = [r["largest_survived_ns"] for r in mine]
            closed = len(mine) == 8  # all the directions: the curve goes round
            ax.plot(angles + angles[:1] * closed, values + values[:1] * closed, style,
                    label=f"{setting}: largest survived")
        for setting, color in (("off", "C0"), ("dcm", "C1")):
            mine = [r for r in targets if r["setting"] == setting and moment in r["at"]
                    and preset in r["command"]]
            for walked, marker in ((True, "o"), (False, "x")):
                these = [r for r in mine if r["passed"] == walked]
                if these:
                    ax.scatter([math.radians(r["direction_deg"]) for r in these],
                               [float(r["command"].split("--push ")[1].split(":")[1])
                                for r in these], marker=marker, color=color, s=40, zorder=3,
                               label=f"{setting}: {'walked' if walked else 'fell'} "
                                     "(dcm_target)")
        ax.set_title(f"{preset}, mid second {moment.upper()}\nlargest push survived [N s]",
                     fontsize=9)
        ax.set_theta_zero_location("E")
        ax.legend(loc="upper left", bbox_to_anchor=(1.05, 1.0), fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
