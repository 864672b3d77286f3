"""An audit of DART's contacts over a walk, read raw from DART after every physics step
(independent of walking.sim's reading): friction at contacts that carry no normal force,
feet beyond Coulomb, flight instants and lift-offs per swing.

    python benchmarks/contact_audit.py --preset fast
    python benchmarks/contact_audit.py --preset classroom --json out.json
    python benchmarks/contact_audit.py --preset fast --solver pgs      # DART experiments

Each contact's force acts on collisionObject1 (DART's ContactConstraint::applyImpulse:
force = normal lambda_n / dt + D lambda_t / dt); it is turned to act on the robot (negated
when the robot is object 2), and split along the normal turned the same way: the normal
component is lambda_n / dt >= 0, the rest is friction. No figure is asserted.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking import model as M  # noqa: E402
from walking.params import TIME_STEP_S  # noqa: E402
from walking.presets import PRESETS  # noqa: E402
from walking.walker import Walker  # noqa: E402

ZERO_NORMAL_N = 1e-9  # a contact whose normal force is at most this carries none [N]
FRICTION_N = 1e-6  # friction above this counts as friction [N]


def raw_contacts(w: Walker) -> list[dict]:
    """Every contact of the last step: foot side, point, normal and force turned to act on
    the robot, penetration depth."""
    skel = w.sim.skel
    out = []
    centres = {s: w.sim.foot_centre_world_m(s) for s in M.SIDES}
    for c in w.sim.world.getLastCollisionResult().getContacts():
        body1 = c.collisionObject1.getShapeFrame().asShapeNode().getBodyNodePtr()
        robot_is_1 = body1.getSkeleton().getName() == skel.getName()
        sign = 1.0 if robot_is_1 else -1.0
        f = sign * np.array(c.force)
        n = sign * np.array(c.normal)
        p = np.array(c.point)
        side = min(M.SIDES, key=lambda s: np.sum((p[:2] - centres[s][:2]) ** 2))
        fn = float(f @ n)
        ft = f - fn * n
        out.append(dict(side=side, point=p, normal=n, force=f, fn=fn, ft=ft,
                        depth=float(c.penetrationDepth), robot_is_1=robot_is_1,
                        raw_force=np.array(c.force)))
    return out


def audit(preset: str, distance: float | None, solver: str, mu_ground: float | None,
          verbose: bool) -> dict:
    p = PRESETS[preset]
    if distance is not None:
        p = p.replace(distance=distance)
    if mu_ground is not None:
        p = p.replace(ground_friction=mu_ground)
    w = Walker(p)
    configure_solver(w, solver)
    mu = p.ground_friction
    ticks = 0
    zero_normal_friction_contacts = 0  # contact-ticks with friction at zero normal force
    zero_normal_ticks = 0
    worst_zero_normal_n = 0.0
    impulse_ns = 0.0
    sign_disagree_ticks = 0
    worst_sum_error_n = 0.0
    beyond_coulomb_ticks = 0
    worst_ratio = 0.0
    per_contact_beyond = 0
    flight_ticks = 0
    flight_times = []
    events = []
    in_contact_prev = {s: True for s in M.SIDES}
    lift_offs = {s: [] for s in M.SIDES}
    touchdowns = {s: [] for s in M.SIDES}
    normal_non_vertical = 0.0
    depth_max = 0.0
    phases = []
    while not w.finished:
        w.tick()
        if w.fell or w.fault:
            break
        ticks += 1
        t = w.sim.time_s
        contacts = raw_contacts(w)
        phases.append((t, w.spec.phase.value))
        fn_foot = {s: 0.0 for s in M.SIDES}
        f_foot = {s: np.zeros(3) for s in M.SIDES}
        f_old = {s: np.zeros(3) for s in M.SIDES}
        tick_zero = False
        for c in contacts:
            s = c["side"]
            fn_foot[s] += c["fn"]
            f_foot[s] += c["force"]
            old = c["raw_force"] if c["raw_force"][2] >= 0 else -c["raw_force"]
            f_old[s] += old
            normal_non_vertical = max(normal_non_vertical,
                                      float(np.linalg.norm(c["normal"][:2])))
            depth_max = max(depth_max, c["depth"])
            ftn = float(np.linalg.norm(c["ft"]))
            if c["fn"] <= ZERO_NORMAL_N and ftn > FRICTION_N:
                zero_normal_friction_contacts += 1
                tick_zero = True
                worst_zero_normal_n = max(worst_zero_normal_n, ftn)
                impulse_ns += ftn * TIME_STEP_S
                if verbose and ftn > 5:
                    events.append((round(t, 3), w.spec.phase.value, s, round(ftn, 1),
                                   round(c["depth"] * 1e3, 3)))
            elif c["fn"] > ZERO_NORMAL_N and ftn > mu * c["fn"] * (1 + 1e-9) + FRICTION_N:
                per_contact_beyond += 1
        zero_normal_ticks += tick_zero
        disagree = False
        for s in M.SIDES:
            err = float(np.linalg.norm(f_foot[s] - f_old[s]))
            worst_sum_error_n = max(worst_sum_error_n, err)
            disagree |= err > 1e-9
        sign_disagree_ticks += disagree
        beyond = False
        for s in M.SIDES:
            ft = float(np.linalg.norm(f_foot[s][:2]))
            if fn_foot[s] > 1.0:
                ratio = ft / fn_foot[s]
                worst_ratio = max(worst_ratio, ratio)
                beyond |= ratio > mu
        beyond_coulomb_ticks += beyond
        loaded = {s: fn_foot[s] > 0.0 for s in M.SIDES}
        if not any(loaded.values()):
            flight_ticks += 1
            flight_times.append(round(t, 3))
        for s in M.SIDES:
            if in_contact_prev[s] and not loaded[s]:
                lift_offs[s].append(round(t, 3))
            if not in_contact_prev[s] and loaded[s]:
                touchdowns[s].append(round(t, 3))
            in_contact_prev[s] = loaded[s]
    swings = sum(1 for s in w.schedule[: w.phase_index] if s.phase.swing_side)
    n_lift = sum(len(v) for v in lift_offs.values())
    return {
        "preset": preset, "distance_m": p.distance, "solver": solver, "outcome": w.outcome,
        "ground_friction": mu, "ticks": ticks,
        "zero_normal_friction_contact_ticks": zero_normal_friction_contacts,
        "zero_normal_friction_ticks": zero_normal_ticks,
        "zero_normal_friction_worst_n": worst_zero_normal_n,
        "zero_normal_friction_impulse_ns": impulse_ns,
        "old_sign_disagree_ticks": sign_disagree_ticks,
        "old_sign_worst_sum_error_n": worst_sum_error_n,
        "foot_beyond_coulomb_ticks": beyond_coulomb_ticks,
        "foot_worst_ratio": worst_ratio,
        "contact_beyond_coulomb_ticks": per_contact_beyond,
        "flight_ticks": flight_ticks,
        "flight_times_s": flight_times if verbose else flight_times[:60],
        "swings": swings, "lift_offs": n_lift,
        "lift_offs_per_swing": n_lift / swings if swings else float("nan"),
        "lift_off_times_s": lift_offs if verbose else {},
        "touchdown_times_s": touchdowns if verbose else {},
        "normal_max_horizontal": normal_non_vertical,
        "penetration_max_m": depth_max,
        "events": events[:80],
    }


def configure_solver(w: Walker, solver: str) -> None:
    """DART's LCP solver, for experiments, on top of the walker's world (its
    `contact_solver`): "default" leaves it; "dantzig-only" drops the PGS fallback; "pgs"
    makes DART's PGS (30 sweeps) the only solver; "nsgs" / "nsgs-box" DART's
    NsgsFrictionSolver with the Coulomb / box law; "fbf" its FbfFrictionSolver; "split"
    turns DART's split impulse on (penetration corrected apart from the velocities)."""
    import dartpy as dart

    cs = w.sim.world.getConstraintSolver()
    if solver == "default":
        return
    if solver == "dantzig-only":
        cs.setSecondaryBoxedLcpSolver(None)
    elif solver == "pgs":
        pgs = cs.getSecondaryBoxedLcpSolver()  # dartpy gives PGS no constructor
        cs.setSecondaryBoxedLcpSolver(None)
        cs.setBoxedLcpSolver(pgs)
    elif solver in ("nsgs", "nsgs-box"):
        nsgs = dart.constraint.NsgsFrictionSolver()
        if solver == "nsgs-box":
            o = nsgs.getOptions()
            o.law = dart.constraint.NsgsFrictionSolver.Law.Box
            nsgs.setOptions(o)
        cs.setBoxedLcpSolver(nsgs)
    elif solver == "split":
        cs.setSplitImpulseEnabled(True)
    elif solver == "fbf":
        cs.setBoxedLcpSolver(dart.constraint.FbfFrictionSolver())
    else:
        raise SystemExit(f"unknown solver {solver!r}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="fast", choices=sorted(PRESETS))
    ap.add_argument("--distance", type=float, default=None)
    ap.add_argument("--solver", default="default")
    ap.add_argument("--ground-friction", type=float, default=None)
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    out = audit(a.preset, a.distance, a.solver, a.ground_friction, a.verbose)
    text = json.dumps(out, indent=1, default=float)
    print(text)
    if a.json:
        a.json.write_text(text + "\n")


if __name__ == "__main__":
    main()
