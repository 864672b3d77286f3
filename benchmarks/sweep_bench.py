"""Throughput of the stability map (python -m walking.sweep): points per minute with 1 and 2 worker
processes on a small grid of short walks; prints figures and writes
benchmarks/sweep_results.json.

    python benchmarks/sweep_bench.py            # REPEATS runs of each worker count
    python benchmarks/sweep_bench.py --quick    # one run each, fewer points

A run is the whole `python -m walking.sweep` work after its flags are parsed: starting
the worker processes (spawned, each importing the simulator), every point (feasibility
check, walker, walk, metrics), collecting the rows. Figures are medians over the repeats;
the load average is printed with them because the machine may be shared. No figure is
asserted: this is a measurement, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench import machine  # noqa: E402  (benchmarks/bench.py: CPU model, cores, Python)

from sweep.command import parse_command, run_sweep  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "sweep_results.json"
# Short walks: classroom over 0.05 m is 2 steps, about 4 s of simulated time.
BASE_FLAGS = ["--preset", "classroom", "--distance", "0.05"]
SWEPT = "step_length=0.03:0.06:{points}"
POINTS, QUICK_POINTS = 6, 2
REPEATS, QUICK_REPEATS = 3, 1
WORKER_COUNTS = (1, 2)
SECONDS_PER_MINUTE = 60.0


def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def grid_flags(points: int) -> list[str]:
    return [*BASE_FLAGS, "--param", SWEPT.format(points=points)]


def one_run(points: int, workers: int) -> dict:
    # run_sweep writes nothing; --out is only required by the command line
    setup = parse_command([*grid_flags(points), "--workers", str(workers), "--out",
                           os.devnull])
    start = time.perf_counter()
    table = run_sweep(setup)
    wall = time.perf_counter() - start
    walked = sum(r.walked for r in table.results)
    return {"wall_time_s": wall, "points": len(table.results), "walked": walked,
            "points_per_minute": len(table.results) / wall * SECONDS_PER_MINUTE,
            "point_wall_time_s_median": statistics.median(r.wall_time_s
                                                          for r in table.results)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one short run per worker count")
    args = parser.parse_args()
    points = QUICK_POINTS if args.quick else POINTS
    repeats = QUICK_REPEATS if args.quick else REPEATS
    results: dict = {"machine": machine(), "quick": args.quick,
                     "grid": " ".join(grid_flags(points)), "repeats": repeats,
                     "load_before": load(), "by_workers": {}}
    print(f"machine: {results['machine']['cpu_model']}, {results['machine']['cores']} cores; "
          f"load average {results['load_before']}")
    print(f"grid: {results['grid']} ({points} points), {repeats} run(s) per worker count")
    for workers in WORKER_COUNTS:
        runs = [one_run(points, workers) for _ in range(repeats)]
        rates = [r["points_per_minute"] for r in runs]
        results["by_workers"][str(workers)] = {
            "points_per_minute_median": statistics.median(rates),
            "points_per_minute": rates,
            "wall_time_s": [r["wall_time_s"] for r in runs],
            "point_wall_time_s_median": statistics.median(r["point_wall_time_s_median"]
                                                          for r in runs),
            "walked": [r["walked"] for r in runs],
        }
        b = results["by_workers"][str(workers)]
        print(f"{workers} worker(s): {b['points_per_minute_median']:.1f} points/min median "
              f"(runs: {', '.join(f'{x:.1f}' for x in rates)}); one point "
              f"{b['point_wall_time_s_median']:.2f} s median in its worker")
    one, two = (results["by_workers"][str(w)]["points_per_minute_median"]
                for w in WORKER_COUNTS)
    results["speedup_2_over_1"] = two / one
    results["load_after"] = load()
    print(f"2 workers / 1 worker: {two / one:.2f}x; load average after {results['load_after']}")
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"written {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
