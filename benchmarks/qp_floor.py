"""What proxsuite's solve costs on the walk's own QPs, and what that cost is made of.

    python benchmarks/qp_floor.py                 # both walking presets, first 4 s of each
    python benchmarks/qp_floor.py --seconds 2

The QP data given to proxsuite is recorded at every tick of a walk, then solved again by
fresh solvers with the walker's settings, in the walk's order (each warm-started from
the previous tick's solution, as in the walk) but outside the loop, so caches are warm
and the times are a little lower than the loop's. Printed, by contact set:

- update + solve, with no inequality constraint active and with some active (a nonzero
  multiplier), and the size of the linear system proxsuite factorizes at every solve
  (unknowns + equalities + active inequalities: the problem changes at every tick, so
  each solve factorizes anew);
- the same replay with a 100x looser tolerance, and how far each tolerance stops from a
  reference solved to 1e-10.

These are the whole QPs, every contact point in; the walker leaves unloaded points out
(walking.qp), which the rows with active constraints show the room for.

Writes benchmarks/qp_floor_results.json. A measurement: nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench import pct  # noqa: E402  (benchmarks/, this script's folder)

from walking.presets import PRESETS  # noqa: E402
from walking.qp import QP_EPS_ABS, WholeBodyQP  # noqa: E402
from walking.walker import Walker  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "qp_floor_results.json"
WALK_PRESETS = ("seed-feasible", "classroom")
LOOSE_EPS_ABS = 100 * QP_EPS_ABS
REFERENCE_EPS_ABS = 1e-10

# One tick's QP: contact sides, then H, g, A, b, C, l, u as given to proxsuite.
Recorded = tuple[tuple[str, ...], np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                 np.ndarray, np.ndarray, np.ndarray]


def record(name: str, seconds: float) -> list[Recorded]:
    """The QP data of every tick of the first `seconds` of a walk."""
    w = Walker(PRESETS[name], log=False)
    recorded: list[Recorded] = []
    solve = w._solve

    def recording_solve(tasks):
        solution = solve(tasks)
        qp = w.qp_now  # its buffers hold this tick's data until the next solve
        recorded.append((qp.contact_sides, qp._H.copy(), qp._g.copy(), qp._A.copy(),
                         qp._b.copy(), qp._C.copy(), qp._l.copy(), qp._u.copy()))
        return solution

    w._solve = recording_solve  # type: ignore[method-assign]
    for _ in range(int(round(seconds * 1000))):
        w.tick()
        if w.fell or w.fault:
            break
    return recorded


def replay(w: Walker, recorded: list[Recorded], eps_abs: float) -> dict[str, np.ndarray]:
    """Solve the recorded QPs in order, one warm-started solver per contact set."""
    solvers = {}
    n = len(recorded)
    out = {"both_feet": np.zeros(n, bool), "us": np.zeros(n), "iterations": np.zeros(n),
           "active": np.zeros(n), "system": np.zeros(n), "x": []}
    for k, (sides, H, g, A, b, C, lower, upper) in enumerate(recorded):
        qp = solvers.get(sides)
        start = time.perf_counter()
        if qp is None:
            qp = solvers[sides] = WholeBodyQP(w.robot, sides)._new_solver()
            qp.settings.eps_abs = eps_abs
            qp.init(H, g, A, b, C, lower, upper)
        else:
            qp.update(H, g, A, b, C, lower, upper)
        qp.solve()
        out["us"][k] = (time.perf_counter() - start) * 1e6
        res = qp.results
        active = int(np.count_nonzero(res.z))
        out["both_feet"][k] = len(sides) == 2
        out["iterations"][k] = res.info.iter
        out["active"][k] = active
        out["system"][k] = H.shape[0] + A.shape[0] + active
        out["x"].append(res.x.copy())
    return out


def summary(run: dict[str, np.ndarray], reference: dict[str, np.ndarray]) -> dict:
    error = np.array([np.abs(x - r).max() for x, r in zip(run["x"], reference["x"], strict=True)])
    out = {"median_us": pct(run["us"], 50), "mean_us": float(run["us"].mean()),
           "distance_from_reference_median": pct(error, 50),
           "distance_from_reference_p99": pct(error, 99), "by_contact_set": {}}
    for label, on in (("both feet", run["both_feet"]), ("one foot", ~run["both_feet"])):
        none, some = on & (run["active"] == 0), on & (run["active"] > 0)
        out["by_contact_set"][label] = {
            "ticks": int(on.sum()),
            "share_with_active_constraints": float(some.sum() / max(1, on.sum())),
            "median_us_none_active": pct(run["us"][none], 50),
            "median_us_some_active": pct(run["us"][some], 50),
            "active_constraints_mean_when_some": float(run["active"][some].mean())
            if some.any() else 0.0,
            "factorized_system_median": pct(run["system"][on], 50),
            "iterations_mean": float(run["iterations"][on].mean()) if on.any() else 0.0,
        }
    return out


def us(value: float) -> str:
    return "   no ticks" if np.isnan(value) else f"{value:5.0f} us"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0,
                        help="simulated seconds recorded per walk (memory: ~60 MB per s)")
    args = parser.parse_args()
    if not 0.1 <= args.seconds <= 10.0:
        parser.error("--seconds must be in [0.1, 10]")
    results = {}
    for name in WALK_PRESETS:
        recorded = record(name, args.seconds)
        w = Walker(PRESETS[name], log=False)
        reference = replay(w, recorded, REFERENCE_EPS_ABS)
        walk = summary(replay(w, recorded, QP_EPS_ABS), reference)
        loose = summary(replay(w, recorded, LOOSE_EPS_ABS), reference)
        results[name] = {"ticks": len(recorded), "eps_abs": QP_EPS_ABS, "walk": walk,
                         "loose_eps_abs": LOOSE_EPS_ABS, "loose": loose}
        print(f"\n{name}: {len(recorded)} QPs replayed (caches warm); update + solve "
              f"median {walk['median_us']:.0f} us, mean {walk['mean_us']:.0f} us")
        for label, s in walk["by_contact_set"].items():
            print(f"  {label:9s} {s['ticks']:5d} ticks: {us(s['median_us_none_active'])} "
                  f"with no inequality active, {us(s['median_us_some_active'])} with "
                  f"some ({100 * s['share_with_active_constraints']:.0f}% of ticks, "
                  f"{s['active_constraints_mean_when_some']:.1f} active on average); "
                  f"system factorized {s['factorized_system_median']:.0f} unknowns; "
                  f"{s['iterations_mean']:.2f} iterations on average")
        print(f"  distance from the 1e-10 solution (max |x - x_ref| per tick): median "
              f"{walk['distance_from_reference_median']:.1e}, "
              f"p99 {walk['distance_from_reference_p99']:.1e}")
        print(f"  tolerance {LOOSE_EPS_ABS:g} instead of {QP_EPS_ABS:g}: median "
              f"{loose['median_us']:.0f} us, mean {loose['mean_us']:.0f} us; distance "
              f"median {loose['distance_from_reference_median']:.1e}, "
              f"p99 {loose['distance_from_reference_p99']:.1e}")
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"\nwritten {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
