"""What a checkpoint costs: the time to take one and to restore one, its size pickled and
the memory a run of them holds (walking.checkpoint; RESEARCH.md).

Walks classroom with a turn and fast with a push, taking a checkpoint every
CHECKPOINT_EVERY_TICKS ticks (0.1 s of sim time, as the app would), and times each take
and its parts; then restores some of them. Writes benchmarks/checkpoint_bench_results.json.

    python benchmarks/checkpoint_bench.py
"""

from __future__ import annotations

import json
import pickle
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from walking._proxsuite import build
from walking.checkpoint import CheckpointRing
from walking.presets import PRESETS
from walking.walker import Walker

CHECKPOINT_EVERY_TICKS = 100  # 0.1 s of sim time
OUT = Path(__file__).with_name("checkpoint_bench_results.json")
APP_WINDOW_S = 65.0  # the app's log covers the last 50 to 65 s (app.export)


def stats(values: list[float]) -> dict[str, float]:
    a = np.asarray(values, float)
    return {"median": float(np.median(a)), "p90": float(np.percentile(a, 90)),
            "max": float(a.max()), "n": len(a)}


def bench(name: str, w: Walker, push_at_tick: int | None = None) -> dict:
    clock = time.perf_counter
    take, json_solvers, cks = [], [], []
    parts: dict[str, list[float]] = {}
    ring = CheckpointRing(APP_WINDOW_S, CHECKPOINT_EVERY_TICKS * 1e-3)
    ring_us: list[float] = []
    tick_us = []
    k = 0
    while not w.finished and k < 12_000:
        if push_at_tick is not None and k == push_at_tick:
            w.push(np.array([2.0, 0.0, 0.0]))
        t0 = clock()
        w.tick()
        tick_us.append((clock() - t0) * 1e6)
        k += 1
        if k % CHECKPOINT_EVERY_TICKS:
            continue
        # Solvers whose Results will be taken as proxsuite's JSON (mu or rho changed).
        n_json = 0
        for qp in w.controllers.values():
            for s in qp._solvers.values():
                if s.initialized and (s.captured is None or s.captured[0] != s.solves):
                    info = s.qp.results.info
                    if s.json is None or s.json[1] != (info.mu_eq, info.mu_in, info.rho):
                        n_json += 1
        t0 = clock()
        ck = w.checkpoint()
        take.append((clock() - t0) * 1e6)
        json_solvers.append(n_json)
        cks.append(ck)
        t0 = clock()
        ring.add(ck)  # and its memory counted (CheckpointRing.nbytes)
        ring_us.append((clock() - t0) * 1e6)
        # The parts, timed again right after (all solvers' Results now cached).
        for part_name, part in w.checkpoint_parts().items():
            t0 = clock()
            part.checkpoint_state()
            parts.setdefault(part_name, []).append((clock() - t0) * 1e6)
    sizes = [len(ck.dumps()) for ck in cks]
    # Memory of a run of checkpoints: what they share (plans, init data, JSON) pickles once.
    together = len(pickle.dumps(cks, protocol=pickle.HIGHEST_PROTOCOL))
    first = len(pickle.dumps(cks[:1], protocol=pickle.HIGHEST_PROTOCOL))
    per_extra = (together - first) / max(1, len(cks) - 1)
    restore = []
    ring_bytes, kept_in_ring = ring.nbytes, len(ring)
    for ck in cks[:: max(1, len(cks) // 8)]:
        t0 = clock()
        w.restore(ck)
        restore.append((clock() - t0) * 1e3)
    kept = APP_WINDOW_S / (CHECKPOINT_EVERY_TICKS * 1e-3)
    out = {
        "walk": name, "ticks": k, "checkpoints": len(cks),
        "take_us": stats(take),
        "take_with_json_us": stats([t for t, n in zip(take, json_solvers, strict=True) if n])
        if any(json_solvers) else None,
        "take_without_json_us": stats([t for t, n in zip(take, json_solvers, strict=True)
                                       if not n]) if not all(json_solvers) else None,
        "solvers_taken_as_json": stats(json_solvers),
        "parts_us": {p: stats(v) for p, v in parts.items()},
        "tick_us": stats(tick_us),
        "take_over_100_ticks_percent": 100 * float(np.median(take))
        / (CHECKPOINT_EVERY_TICKS * float(np.median(tick_us))),
        "pickled_bytes": stats(sizes),
        "in_memory_bytes_per_extra_checkpoint": per_extra,
        "first_checkpoint_bytes": first,
        "app_window_checkpoints": kept,
        "app_window_bytes_estimate": first + per_extra * (kept - 1),
        "restore_ms": stats(restore),
        "ring_add_us": stats(ring_us),
        "ring_bytes_all_kept": ring_bytes,
        "ring_bytes_per_checkpoint": ring_bytes / max(1, kept_in_ring),
    }
    print(json.dumps(out, indent=1), flush=True)
    return out


def side_effect() -> dict:
    """How much taking checkpoints changes a walk: each take starts a new collision
    broadphase (walking.sim.DartSim.reset_broadphase). The classroom turn walked with a
    checkpoint every 0.1 s against one walked without."""
    from walking.checkpoint import log_differences

    logs = []
    for every in (None, CHECKPOINT_EVERY_TICKS):
        w = Walker(PRESETS["classroom"].replace(turn_deg=45.0, distance=0.3))
        k = 0
        while not w.finished:
            w.tick()
            k += 1
            if every and k % every == 0:
                w.checkpoint()
        logs.append(w.log.arrays())
    if len(logs[0]["t"]) != len(logs[1]["t"]):
        return {"same_length": False}
    d = log_differences(logs[0], logs[1])
    return {"same_length": True, "max_by_column": d}


def main() -> None:
    results = {"proxsuite_build": build(), "checkpoint_every_ticks": CHECKPOINT_EVERY_TICKS}
    results["classroom turn"] = bench(
        "classroom, turn_deg 45, distance 0.3",
        Walker(PRESETS["classroom"].replace(turn_deg=45.0, distance=0.3)))
    results["fast push"] = bench("fast, 2 N s push at 1.2 s", Walker(PRESETS["fast"]),
                                 push_at_tick=1200)
    results["side effect of taking checkpoints"] = side_effect()
    print(json.dumps(results["side effect of taking checkpoints"], indent=1))
    OUT.write_text(json.dumps(results, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
