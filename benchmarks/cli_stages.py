"""What a student waits for: `python -m walking` in a fresh process, by stage.

    python benchmarks/cli_stages.py [--repeats 3] [--presets seed-feasible,classroom]

Runs the CLI as a student does (a new process, `--out` a temporary folder) and reports, as
medians over the repeats: the whole process's wall time, each stage's (metrics.json's
`process_stages_s`: imports, feasibility check, setup, walk, metrics, CSVs, replay.html,
figures; Python's own start-up is the rest), the ratio of the process to its walk loop
(issue 14's bar: 1.5) and the fresh walk loop's real-time factor (its bar: 3). The warm
figure, a second walk in one process, is benchmarks/bench.py's. Writes
benchmarks/cli_stages_results.json with the machine.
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


def one_run(preset: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "walking", "--preset", preset, "--out", tmp],
                       check=False, capture_output=True, cwd=Path(__file__).resolve().parent.parent)
        total = time.perf_counter() - start
        metrics = json.loads((Path(tmp) / "metrics.json").read_text())
    stages = metrics["process_stages_s"]
    return {"total_s": total, "stages_s": stages,
            "python_start_s": total - sum(stages.values()),
            "process_over_walk": total / stages["walk"],
            "walk_real_time_factor": metrics["real_time_factor"]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--presets", default="seed-feasible,classroom")
    args = parser.parse_args()
    results = {"machine": machine(), "presets": {}}
    for preset in args.presets.split(","):
        runs = [one_run(preset) for _ in range(args.repeats)]
        med = {k: statistics.median(r[k] for r in runs)
               for k in ("total_s", "python_start_s", "process_over_walk",
                         "walk_real_time_factor")}
        med["stages_s"] = {k: statistics.median(r["stages_s"][k] for r in runs)
                           for k in runs[0]["stages_s"]}
        results["presets"][preset] = {"median": med, "runs": runs}
        stages = ", ".join(f"{k} {v:.2f}" for k, v in med["stages_s"].items())
        print(f"{preset:14s} process {med['total_s']:.2f} s = {med['process_over_walk']:.2f}x "
              f"its walk loop; walk loop {med['walk_real_time_factor']:.2f}x real time; "
              f"stages [s]: python start {med['python_start_s']:.2f}, {stages}", flush=True)
    out = Path(__file__).resolve().parent / "cli_stages_results.json"
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
