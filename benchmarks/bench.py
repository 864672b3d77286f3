"""Speed benchmark of the walking loop: prints figures and writes benchmarks/results.json.

    python benchmarks/bench.py            # full: every walking preset, whole walks
    python benchmarks/bench.py --quick    # CI smoke check: shorter runs

Figures are medians (and p99) of per-tick wall times on this machine, measured inside one
process at 1 kHz control and 1 kHz simulation. No figure is asserted: this is a
measurement, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking import model as M  # noqa: E402
from walking.contacts import pyramid_mu  # noqa: E402
from walking.fsm import Phase  # noqa: E402
from walking.presets import PRESETS  # noqa: E402
from walking.qp import WholeBodyQP  # noqa: E402
from walking.walker import Walker  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results.json"
WALK_PRESETS = ("seed-feasible", "classroom")


def pct(values, q):
    return float(np.percentile(values, q)) if len(values) else float("nan")


def machine() -> dict:
    return {
        "cpu": platform.processor() or platform.machine(),
        "cpu_model": _cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
    }


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


# Every this many ticks the walk's DART state and torques are kept for the step-alone
# baseline (replayed after the walk: world.step() alone, same robot, same contacts); a
# few hundred samples per walk, at a cost to the timed loop of a fraction of a
# microsecond per tick.
STEP_ALONE_EVERY_TICKS = 20


def bench_walk(name: str, max_time_s: float | None) -> dict:
    w = Walker(PRESETS[name])
    kept: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    step = w.sim.step
    skel = w.sim.skel

    countdown = [0]

    def keeping_step(tau: np.ndarray) -> None:
        if countdown[0] == 0:
            countdown[0] = STEP_ALONE_EVERY_TICKS
            kept.append((skel.getPositions(), skel.getVelocities(), tau.copy()))
        countdown[0] -= 1
        step(tau)

    w.sim.step = keeping_step  # type: ignore[method-assign,assignment]
    start = time.perf_counter()
    w.run(max_time_s)
    wall = time.perf_counter() - start
    w.sim.step = step  # type: ignore[method-assign]
    sim_time_s = w.time_s  # before the replay below steps the world further
    step_alone = step_alone_us(w, kept)
    reads = library_reads_us(w, kept)
    st = w.stats
    stages = {k: {"median_us": pct(v.values(), 50), "p99_us": pct(v.values(), 99)}
              for k, v in st.stage_us.items()}
    step_us = st.stage_us["sim_step"].values()  # world.step() inside the loop
    tick = st.tick_us.values()
    solve = st.qp_solve_us.values()
    update = st.qp_update_us.values()
    iterations = st.qp_iterations.values()
    not_step = tick - step_us
    floor = pct(solve, 50) + pct(reads, 50)
    return {
        "preset": name,
        "fell": w.fell,
        "sim_time_s": sim_time_s,
        "wall_time_s": wall,
        "real_time_factor": sim_time_s / wall,
        "tick_median_us": pct(tick, 50),
        "tick_p99_us": pct(tick, 99),
        "all_but_step_median_us": pct(not_step, 50),
        "all_but_step_p99_us": pct(not_step, 99),
        "sim_step_median_us": pct(step_us, 50),
        "sim_step_alone_median_us": pct(step_alone, 50),
        "sim_step_alone_p99_us": pct(step_alone, 99),
        "sim_step_alone_rtf": 1000.0 / pct(step_alone, 50),
        "loop_over_step_alone_ratio": float(np.median(tick) / np.median(step_alone)),
        "qp_solve_median_us": pct(solve, 50),
        "qp_solve_p99_us": pct(solve, 99),
        "qp_update_median_us": pct(update, 50),
        "qp_solve_only_median_us": pct(solve - update, 50),
        "qp_iterations_median": pct(iterations, 50),
        "qp_iterations_max": int(iterations.max()) if len(iterations) else 0,
        "qp_by_iterations": qp_by_iterations(w),
        "library_reads_median_us": pct(reads, 50),
        "all_but_step_floor_us": floor,
        "qp_unsolved_ticks": st.qp_failures,
        "qp_cold_restarts": st.qp_cold_restarts,
        "stages": stages,
    }


def step_alone_us(w: Walker, kept: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
                  ) -> np.ndarray:
    """world.step() alone [us] from the walk's own states and torques, one after another
    (no controller in between: the physics' own cost, caches warm)."""
    skel, times = w.sim.skel, []
    for q, v, tau in kept:
        skel.setPositions(q)
        skel.setVelocities(v)
        t0 = time.perf_counter()
        w.sim.step(tau)
        times.append((time.perf_counter() - t0) * 1e6)
    return np.array(times)


def library_reads_us(w: Walker, kept: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
                     ) -> np.ndarray:
    """What every tick asks of DART and Pinocchio besides the QP [us]: the state read and
    converted, Pinocchio's kinematics and dynamics with the walking frames
    (Kinematics.update, which includes our frame kernel of about 3 us), the contact forces
    read. At the walk's own states, each right after a physics step as in the loop."""
    sim, kin, times = w.sim, w.kin, []
    placements = kin.frame_placements
    for q, v, tau in kept:
        sim.skel.setPositions(q)
        sim.skel.setVelocities(v)
        sim.step(tau)
        t0 = time.perf_counter()
        kin.update(*sim.state())
        sim.vertical_forces_n(placements[0, 0, 3], placements[0, 1, 3], placements[1, 0, 3],
                              placements[1, 1, 3])
        times.append((time.perf_counter() - t0) * 1e6)
    return np.array(times)


def qp_by_iterations(w: Walker) -> dict:
    """QP update + solve time [us] by contact set and by the iterations the solve took
    (from the walk's log): even a solve that ends after one iteration has refactorized the
    changed problem, so these medians are proxsuite's cost at this size on this machine."""
    log = w.log.arrays()
    solved = log["qp_status"] == "SOLVED"
    both_feet = np.isin(log["phase"], (Phase.DSP.value, Phase.STAND.value))
    iterations, solve_us = log["qp_iterations"], log["qp_solve_us"]
    out = {}
    for support, on in (("both feet", both_feet), ("one foot", ~both_feet)):
        rows = {}
        for label, taken in (("1", iterations == 1), ("2", iterations == 2),
                             ("3", iterations == 3), ("4+", iterations >= 4)):
            mask = solved & on & taken
            rows[label] = {"share": float(mask.sum() / max(1, (solved & on).sum())),
                           "median_us": pct(solve_us[mask], 50)}
        out[support] = rows
    return out


def contact_point_sets() -> dict[str, np.ndarray]:
    corners = M.foot_corners_in_centre_frame()
    mids = (corners + np.roll(corners, -1, axis=0)) / 2
    return {"1 (centre)": np.zeros((1, 3)), "4 (corners, the method)": corners,
            "8 (corners + edge midpoints)": np.vstack([corners, mids])}


def bench_contact_points(ticks: int) -> dict:
    """QP cost against the number of contact points per foot, on the states of a standing
    robot (same state sequence for every point set). The whole QP: every point in (the
    walker leaves unloaded points out, which would hide how the formulation grows)."""
    w = Walker(PRESETS["classroom"].replace(distance=0.0), log=False)
    states = []
    for _ in range(ticks):
        w.tick()
        states.append(w.sim.state())
    com_ref, foot_refs = w.references_now()
    out = {}
    mu = pyramid_mu(w.params.mu, w.params.cone)
    for label, pts in contact_point_sets().items():
        for sides in (("left", "right"), ("left",)):
            qp = WholeBodyQP(w.robot, sides, points_local_m=pts, drop_unloaded_points=False)
            times, iters = [], []
            for q, v in states:
                w.kin.update(q, v)
                terms = w.task_stack(com_ref, foot_refs)
                t0 = time.perf_counter()
                sol = qp.solve(w.kin, terms, mu, w.params.regularization, True)
                times.append((time.perf_counter() - t0) * 1e6)
                iters.append(sol.iterations)
            key = f"{label}, {'both feet' if len(sides) == 2 else 'one foot'}"
            out[key] = {"variables": qp.n, "inequalities": qp.n_in,
                        "build_and_solve_median_us": pct(times, 50),
                        "build_and_solve_p99_us": pct(times, 99),
                        "iterations_median": pct(iters, 50)}
    return out


# Ticks of an untimed walk before the measurements: the first calls compile the kernels
# (numba, once per machine) or load them from the cache; none of that is the loop's cost.
WARM_UP_TICKS = 1500


def warm_up() -> None:
    w = Walker(PRESETS["classroom"])
    for _ in range(WARM_UP_TICKS):
        w.tick()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short runs (CI smoke check)")
    args = parser.parse_args()
    max_time = 3.0 if args.quick else None
    results = {"machine": machine(), "quick": args.quick, "walks": [], "contact_points": {}}
    print(f"machine: {results['machine']['cpu_model']}, {results['machine']['cores']} cores")
    warm_up()
    for name in WALK_PRESETS:
        r = bench_walk(name, max_time)
        results["walks"].append(r)
        print(f"\n{name}: {'FELL' if r['fell'] else 'walked'} {r['sim_time_s']:.2f} s sim in "
              f"{r['wall_time_s']:.2f} s wall -> real-time factor {r['real_time_factor']:.2f}")
        print(f"  tick median {r['tick_median_us']:.0f} us (p99 {r['tick_p99_us']:.0f}); "
              f"all but world.step {r['all_but_step_median_us']:.0f} us "
              f"(p99 {r['all_but_step_p99_us']:.0f})")
        print(f"  world.step in the loop {r['sim_step_median_us']:.0f} us; alone (the walk's "
              f"states replayed) {r['sim_step_alone_median_us']:.0f} us "
              f"(= {r['sim_step_alone_rtf']:.1f}x real time); "
              f"full loop / step alone = {r['loop_over_step_alone_ratio']:.2f}")
        print(f"  QP solve median {r['qp_solve_median_us']:.0f} us "
              f"(p99 {r['qp_solve_p99_us']:.0f}; update {r['qp_update_median_us']:.0f} + "
              f"solve() {r['qp_solve_only_median_us']:.0f}), iterations median "
              f"{r['qp_iterations_median']:.0f} max {r['qp_iterations_max']}, "
              f"unsolved ticks {r['qp_unsolved_ticks']}, cold restarts {r['qp_cold_restarts']}")
        for support, rows in r["qp_by_iterations"].items():
            by_it = ", ".join(f"{k}: {v['median_us']:.0f} us ({100 * v['share']:.0f}%)"
                              for k, v in rows.items())
            print(f"  QP solve, {support}, by iterations taken: {by_it}")
        print(f"  the libraries' share besides world.step: QP {r['qp_solve_median_us']:.0f} us"
              f" + DART reads and Pinocchio {r['library_reads_median_us']:.0f} us = "
              f"{r['all_but_step_floor_us']:.0f} us")
        for k, v in r["stages"].items():
            print(f"    {k:22s} {v['median_us']:7.1f} us median {v['p99_us']:8.1f} us p99")
    results["contact_points"] = bench_contact_points(200 if args.quick else 1000)
    print("\nQP build + solve vs contact points per foot (standing states, the whole QP):")
    for k, v in results["contact_points"].items():
        print(f"  {k:45s} n={v['variables']:3d} ineq={v['inequalities']:3d} "
              f"{v['build_and_solve_median_us']:6.0f} us median "
              f"{v['build_and_solve_p99_us']:6.0f} us p99")
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"\nwritten {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
