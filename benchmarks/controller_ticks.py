"""The controller's cost per tick on recorded states, without the physics step, by stage
and by contact set: the figure to put beside TSID's (issue 26).

    python benchmarks/controller_ticks.py                        # classroom and fast
    python benchmarks/controller_ticks.py --presets fast --states 3000 --runs 3 --cpu 0
    python benchmarks/controller_ticks.py --joint-damping 0      # only this damping

A walk of each preset records, for `--states` consecutive ticks from the first after
the initial stand, what the controller used in that tick: DART's state as Pinocchio's
q, v, the contact set, the references (rows, desired rotations, angular rows), the
posture, the gains and the weights (the step adjustment's included). Each timing run is a
fresh process (pinned to `--cpu` with `taskset` when given) that replays those states
through new objects exactly as `Walker.tick` calls them: `Kinematics.update(q, v)`,
`WalkingTasks.update_rows(...)`, then `WholeBodyQP.solve(...)` of the tick's contact set
(with the walker's one cold restart). One untimed pass first (JIT, allocations), then one
timed pass in order (each QP warm-started from the previous tick, as in the walk).
Stages: kinematics, task rows, the QP's data (our damped dynamics and kernels), proxsuite's
update (its scaling), proxsuite's solve.

Each run times the walk's QP (the preset's joint damping) and, interleaved, the same QP
without the damping model (TSID has none: the like-for-like problem beside it), unless
`--joint-damping` names one value. Prints median and p99 per tick [us] per contact set
and per stage, then the table to put beside TSID's (`../shared/tools/tsid_compare.py`
times TSID on the same kind of states), and writes
benchmarks/controller_ticks_results.json. A measurement: nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench import machine  # noqa: E402  (benchmarks/, this script's folder)

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "controller_ticks_results.json"
SIDESETS = (("left", "right"), ("left",), ("right",))
SET_NAMES = ("double support", "left foot", "right foot")
STAGES = ("kinematics", "task rows", "QP data", "proxsuite update", "proxsuite solve")
DEFAULT_PRESETS = "classroom:0.3,fast:1.0"  # preset:distance [m], enough for 3000 ticks
DEFAULT_STATES = 3000
VARIANT_ON = "ours (damping and joint rows on)"
VARIANT_OFF = "ours, damping off"


def record(preset: str, distance_m: float, n_states: int, out: Path) -> None:
    """Walk `preset` and save what the controller used in each tick (module docstring)."""
    from walking.presets import PRESETS
    from walking.recorder import STATUS_CODE
    from walking.walker import Walker

    w = Walker(PRESETS[preset].replace(distance=distance_m))
    rows: dict[str, list] = {k: [] for k in ("q", "v", "contact", "refs", "rot", "ang",
                                             "gains", "weights", "tau")}
    seen: dict[str, object] = {}
    update_rows = w.tasks.update_rows

    def recording(references, rotations, q_reference, gains, weights, angular):
        seen.update(refs=references.copy(), rot=rotations.copy(), gains=tuple(gains),
                    weights=tuple(weights), ang=angular.copy(), q0=q_reference.copy())
        return update_rows(references, rotations, q_reference, gains, weights, angular)

    w.tasks.update_rows = recording  # the walk is the same; this process only listens
    while not w.finished and len(rows["q"]) < n_states:
        w.tick()
        if w.spec.phase.value == "stand" and not rows["q"]:
            continue
        if w.qp_tick[0] != STATUS_CODE["SOLVED"] or w.last_solution is None or "refs" not in seen:
            raise SystemExit(f"{preset}: the walker's QP did not solve at t = {w.time_s}")
        rows["q"].append(w.kin.q.copy())
        rows["v"].append(w.kin.v.copy())
        rows["contact"].append(SIDESETS.index(tuple(w.qp_now.contact_sides)))
        rows["tau"].append(w.last_solution.tau_nm.copy())
        for key in ("refs", "rot", "ang", "gains", "weights"):
            rows[key].append(seen[key])
    np.savez(out, **{k: np.array(v) for k, v in rows.items()}, q0=seen["q0"],
             preset=preset, distance_m=distance_m)
    print(f"{preset}: {len(rows['q'])} states recorded ({w.outcome or 'walking'} at "
          f"t = {w.time_s:.2f} s)", flush=True)


def replay(states: Path, joint_damping: float | None, out: Path) -> None:
    """Time the controller on the recorded states, in this process (module docstring)."""
    from walking._proxsuite import build
    from walking.contacts import pyramid_mu
    from walking.errors import QPError
    from walking.kinematics import Kinematics
    from walking.model import load_robot_model
    from walking.presets import PRESETS
    from walking.qp import WholeBodyQP
    from walking.tasks import WalkingTasks

    with np.load(states) as z:
        s = {k: z[k] for k in z.files}
    p = PRESETS[str(s["preset"])].replace(distance=float(s["distance_m"]))
    robot = load_robot_model()
    kin = Kinematics(robot)
    tasks = WalkingTasks(kin)
    controllers = {sides: WholeBodyQP(robot, sides, True) for sides in SIDESETS}
    damping = p.joint_damping if joint_damping is None else joint_damping
    args = (pyramid_mu(p.mu, p.cone), p.regularization, p.torque_limits, p.joint_limits,
            damping)
    n = len(s["q"])
    Q, V = [np.array(x) for x in s["q"]], [np.array(x) for x in s["v"]]
    gains = [tuple(float(x) for x in g) for g in s["gains"]]
    weights = [tuple(float(x) for x in g) for g in s["weights"]]
    refs, rot, ang, q0, contact = s["refs"], s["rot"], s["ang"], s["q0"], s["contact"]
    times = np.zeros((n, len(STAGES)))
    tau = np.zeros((n, robot.na))
    iterations = np.zeros(n, np.int64)
    restarts = [0]
    clock = time.perf_counter

    def one_pass(timed: bool) -> None:
        current = None
        for i in range(n):
            qp = controllers[SIDESETS[contact[i]]]
            if qp is not current:  # the walker's phase start on a new contact set
                qp.expect_all_points_loaded()
                current = qp
            t0 = clock()
            kin.update(Q[i], V[i])
            t1 = clock()
            stack = tasks.update_rows(refs[i], rot[i], q0, gains[i], weights[i], ang[i])
            t2 = clock()
            try:
                sol = qp.solve(kin, stack, *args)
            except QPError:  # the walker's one cold restart
                restarts[0] += timed
                qp.reset_warm_start()
                sol = qp.solve(kin, stack, *args)
            t3 = clock()
            if timed:
                whole_qp_us = (t3 - t2) * 1e6
                times[i] = ((t1 - t0) * 1e6, (t2 - t1) * 1e6,
                            whole_qp_us - sol.solve_time_us, sol.update_time_us,
                            sol.solve_time_us - sol.update_time_us)
                tau[i], iterations[i] = sol.tau_nm, sol.iterations

    one_pass(False)
    load = os.getloadavg()[0]
    one_pass(True)
    np.savez(out, times=times, tau=tau, contact=contact, load=load, iterations=iterations,
             cold_restarts=restarts[0], tau_walker=s["tau"], damping=damping,
             proxsuite_build=build())


def summary(times: np.ndarray, contact: np.ndarray, iterations: np.ndarray) -> dict:
    per_tick = times.sum(axis=1)
    out = {}
    for k, name in enumerate(SET_NAMES):
        rows = contact == k
        if not rows.any():
            continue
        out[name] = {"n": int(rows.sum()),
                     "tick_median_us": float(np.median(per_tick[rows])),
                     "tick_p99_us": float(np.percentile(per_tick[rows], 99)),
                     "qp_iterations_median": float(np.median(iterations[rows])),
                     **{f"{stage} median us": float(np.median(times[rows, j]))
                        for j, stage in enumerate(STAGES)}}
    out["all"] = {"n": int(len(per_tick)), "tick_median_us": float(np.median(per_tick)),
                  "tick_p99_us": float(np.percentile(per_tick, 99))}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--presets", default=DEFAULT_PRESETS, help="preset:distance_m,...")
    ap.add_argument("--states", type=int, default=DEFAULT_STATES)
    ap.add_argument("--runs", type=int, default=3, help="timing processes per preset")
    ap.add_argument("--cpu", type=int, default=None, help="pin each run to this core")
    ap.add_argument("--joint-damping", type=float, default=None,
                    help="time only this damping model [N m s/rad] (default: the "
                    "preset's and none, interleaved)")
    ap.add_argument("--record", nargs=3, metavar=("PRESET", "DISTANCE", "OUT"),
                    help=argparse.SUPPRESS)
    ap.add_argument("--replay", nargs=2, metavar=("STATES", "OUT"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.states < 1 or a.runs < 1:
        ap.error("--states and --runs must be at least 1")
    if a.record:
        return record(a.record[0], float(a.record[1]), a.states, Path(a.record[2]))
    if a.replay:
        return replay(Path(a.replay[0]), a.joint_damping, Path(a.replay[1]))
    pin = ([shutil.which("taskset") or "taskset", "-c", str(a.cpu)]
           if a.cpu is not None else [])
    me = [sys.executable, __file__, "--states", str(a.states)]
    # The columns: the walk's QP (the preset's joint damping), and the same without
    # the damping model (the like-for-like problem beside TSID, which has none); each run
    # times both, interleaved, in fresh processes.
    variants = ({VARIANT_ON: None, VARIANT_OFF: 0.0} if a.joint_damping is None
                else {f"ours, damping {a.joint_damping:g} N m s/rad": a.joint_damping})
    results = {"machine": machine(), "cpu_pinned": a.cpu, "presets": {}}
    table = []
    with tempfile.TemporaryDirectory() as tmp:
        for item in a.presets.split(","):
            preset, _, distance = item.partition(":")
            states = Path(tmp) / f"states-{preset}.npz"
            subprocess.run(me + ["--record", preset, distance or "1.0", str(states)],
                           check=True)
            runs: dict[str, list] = {v: [] for v in variants}
            for r in range(a.runs):
                for k, (variant, damping) in enumerate(variants.items()):
                    out = Path(tmp) / f"times-{preset}-{r}-{k}.npz"
                    extra = [] if damping is None else ["--joint-damping", str(damping)]
                    subprocess.run(pin + me + extra + ["--replay", str(states), str(out)],
                                   check=True)
                    run = _run_summary(out)
                    runs[variant].append(run)
                    print(f"{preset} run {r + 1}, {variant}: " + ", ".join(
                        f"{name} {v['tick_median_us']:.0f} / {v['tick_p99_us']:.0f} us"
                        for name, v in run.items() if isinstance(v, dict))
                        + f" (median / p99; proxsuite {run['proxsuite_build']}; load "
                        f"{run['load_1min']:.2f}; torques from the walk's "
                        f"{run['tau_vs_walk_median_nm']:.0e} / "
                        f"{run['tau_vs_walk_p99_nm']:.0e} N m; cold restarts "
                        f"{run['cold_restarts']})", flush=True)
            results["presets"][preset] = runs
            first = runs[next(iter(variants))]
            for name in SET_NAMES:
                if name in first[0]:
                    stages = ", ".join(
                        f"{stage} {np.median([r[name][f'{stage} median us'] for r in first]):.0f}"
                        for stage in STAGES)
                    iters = np.median([r[name]["qp_iterations_median"] for r in first])
                    print(f"  {preset} {name} (n={first[0][name]['n']}), stage medians [us]: "
                          f"{stages}; QP iterations median {iters:g}")
            n_double = first[0].get("double support", {}).get("n", 0)
            table.append(f"| `{preset}` ({n_double:,} of {first[0]['all']['n']:,} in double "
                         "support) | " + " | ".join(_span(rs) for rs in runs.values()) + " |")
    print(f"\nper tick, median / p99 [us], {a.runs} runs each (the lowest to the highest):")
    print("| per tick, median / p99 [us] | " + " | ".join(variants) + " |")
    print("| --- |" + " --- |" * len(variants))
    print("\n".join(table))
    RESULTS.write_text(json.dumps(results, indent=1) + "\n")
    print(f"wrote {RESULTS.relative_to(HERE.parent)}")


def _run_summary(out: Path) -> dict:
    with np.load(out) as z:
        run = summary(z["times"], z["contact"], z["iterations"])
        run["cold_restarts"] = int(z["cold_restarts"])
        run["load_1min"] = float(z["load"])
        run["proxsuite_build"] = str(z["proxsuite_build"])
        run["joint_damping_nms_rad"] = float(z["damping"])
        # Per tick, the largest torque difference to the walk's own QP [N m]: the first
        # ticks differ (warm-started from the untimed pass's end); without damping, all do.
        gap = np.abs(z["tau"] - z["tau_walker"]).max(axis=1)
        run["tau_vs_walk_median_nm"] = float(np.median(gap))
        run["tau_vs_walk_p99_nm"] = float(np.percentile(gap, 99))
    return run


def _span(runs: list[dict]) -> str:
    """'lowest-highest / lowest-highest' of the runs' medians and p99s over all ticks."""
    med = sorted(r["all"]["tick_median_us"] for r in runs)
    p99 = sorted(r["all"]["tick_p99_us"] for r in runs)
    return f"{med[0]:.0f}-{med[-1]:.0f} / {p99[0]:.0f}-{p99[-1]:.0f}"


if __name__ == "__main__":
    main()
