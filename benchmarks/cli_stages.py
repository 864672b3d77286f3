"""What a student waits for: `python -m walking` in a fresh process, by stage.

    python benchmarks/cli_stages.py [--repeats 3] [--presets seed-feasible,classroom]

For each preset, each repeat runs three fresh processes as a student does (`--out` a
temporary folder) and reports medians over the repeats:

- the whole CLI (feasibility check, walk, CSVs, figures, replay.html): the process's wall
  time; the CLI's own stages (metrics.json's `process_stages_s`: imports, setup, walk, and
  after the walk the time it waited for the feasibility report, metrics, CSVs, and the
  time it waited for the figures and the replay) and its helper processes' stages
  (`helper_stages_s`, cli.helpers: what each took beside the walk);
- the bare walk (`--no-feasibility --no-replay --no-plots`): its walk loop is the one
  the helpers do not compete with, so the whole CLI's process over *this* walk loop is
  issue 14's ratio (bar 1.5); its real-time factor is the first walk of a fresh process
  (bar 3);
- the warm walk: one process that walks the preset twice, the second walk's real-time
  factor (benchmarks/bench.py measures the warm loop in more detail).

Writes benchmarks/cli_stages_results.json with the machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench import machine  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
BARE = ("--no-feasibility", "--no-replay", "--no-plots")
TWO_WALKS = """
import json, sys, time
from walking.presets import preset
from walking.walker import Walker
factors = []
for _ in range(2):
    walker = Walker(preset(sys.argv[1]))
    start = time.perf_counter()
    walker.run()
    factors.append(walker.time_s / (time.perf_counter() - start))
print(json.dumps(factors))
"""


def cli_run(preset: str, *flags: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "walking", "--preset", preset, "--out", tmp,
                        *flags], check=False, capture_output=True, cwd=REPO)
        total = time.perf_counter() - start
        metrics = json.loads((Path(tmp) / "metrics.json").read_text())
    stages = metrics["process_stages_s"]
    return {"total_s": total, "stages_s": stages,
            "helper_stages_s": metrics.get("helper_stages_s", {}),
            "python_start_and_exit_s": total - sum(stages.values()),
            "walk_s": stages["walk"], "walk_real_time_factor": metrics["real_time_factor"]}


def warm_run(preset: str) -> dict:
    out = subprocess.run([sys.executable, "-c", TWO_WALKS, preset], check=True,
                         capture_output=True, text=True, cwd=REPO).stdout
    first, second = json.loads(out.strip().splitlines()[-1])
    return {"first_walk_real_time_factor": first, "warm_walk_real_time_factor": second}


def median_of(runs: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in runs)


def median_stages(runs: list[dict], key: str) -> dict[str, float]:
    names = dict.fromkeys(name for r in runs for name in r[key])
    return {name: statistics.median(r[key].get(name, 0.0) for r in runs) for name in names}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--presets", default="seed-feasible,classroom")
    args = parser.parse_args()
    results: dict = {"machine": machine(), "presets": {}}
    for preset in args.presets.split(","):
        full, bare, warm = [], [], []
        for _ in range(args.repeats):
            full.append(cli_run(preset))
            bare.append(cli_run(preset, *BARE))
            warm.append(warm_run(preset))
        walk_bare = median_of(bare, "walk_s")
        summary = {
            "process_s": median_of(full, "total_s"),
            "walk_in_the_process_s": median_of(full, "walk_s"),
            "bare_walk_s": walk_bare,
            "process_over_bare_walk": statistics.median(
                f["total_s"] / b["walk_s"] for f, b in zip(full, bare, strict=True)),
            "process_over_its_walk": statistics.median(f["total_s"] / f["walk_s"]
                                                       for f in full),
            "bare_process_s": median_of(bare, "total_s"),
            "first_walk_real_time_factor": median_of(bare, "walk_real_time_factor"),
            "walk_in_the_process_real_time_factor": median_of(full, "walk_real_time_factor"),
            "warm_walk_real_time_factor": median_of(warm, "warm_walk_real_time_factor"),
            "python_start_and_exit_s": median_of(full, "python_start_and_exit_s"),
            "stages_s": median_stages(full, "stages_s"),
            "helper_stages_s": median_stages(full, "helper_stages_s"),
        }
        results["presets"][preset] = {"median": summary,
                                      "runs": {"full": full, "bare": bare, "warm": warm}}
        stages = ", ".join(f"{k} {v:.2f}" for k, v in summary["stages_s"].items())
        helpers = ", ".join(f"{k} {v:.2f}" for k, v in summary["helper_stages_s"].items())
        print(f"{preset}: process {summary['process_s']:.2f} s = "
              f"{summary['process_over_bare_walk']:.2f}x the bare walk loop "
              f"({walk_bare:.2f} s; {summary['process_over_its_walk']:.2f}x its own walk "
              f"loop, {summary['walk_in_the_process_s']:.2f} s)\n"
              f"  real-time factor: first walk (fresh, bare) "
              f"{summary['first_walk_real_time_factor']:.2f}, beside the helpers "
              f"{summary['walk_in_the_process_real_time_factor']:.2f}, warm (second walk "
              f"in one process) {summary['warm_walk_real_time_factor']:.2f}\n"
              f"  the CLI's stages [s]: python start and exit "
              f"{summary['python_start_and_exit_s']:.2f}, {stages}\n"
              f"  its helpers' stages [s] (beside the walk): {helpers}", flush=True)
    out = Path(__file__).resolve().parent / "cli_stages_results.json"
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
