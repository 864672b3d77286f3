"""Soak: iCub walks back and forth headless for a long time; prints memory and threads.

    python benchmarks/soak.py --minutes 30
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking.presets import PRESETS  # noqa: E402
from walking.soak import soak  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--preset", default="classroom", choices=sorted(PRESETS))
    args = parser.parse_args()
    if not 0 < args.minutes <= 24 * 60:
        parser.error(f"--minutes {args.minutes} outside (0, 1440]")
    res = soak(PRESETS[args.preset], args.minutes * 60.0)
    print(f"soak {args.preset}: {res.walks_completed} walks of "
          f"{PRESETS[args.preset].distance} m back and forth, {res.sim_time_s:.0f} s simulated "
          f"in {res.wall_time_s:.0f} s wall; fell: {res.fell} {res.fall_reason}")
    print(f"  RSS after the first walk {res.rss_after_warmup_mb:.1f} MB, at the end "
          f"{res.rss_end_mb:.1f} MB (growth {res.rss_growth_mb:+.1f} MB), max "
          f"{res.rss_max_mb:.1f} MB")
    print(f"  threads: {res.threads_start} at start, {res.threads_end} at the end")
    out = Path(__file__).resolve().parent / "soak_results.json"
    out.write_text(json.dumps({**res.__dict__, "rss_growth_mb": res.rss_growth_mb,
                               "preset": args.preset}, indent=2) + "\n")
    print(f"  written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
