"""What DART's contacts did over a walk, from the log's contact readings
(walking.observe.CONTACT_READING_FIELDS per tick): flight ticks, lift-offs and bounces,
friction beyond the ground's Coulomb cone, friction at contacts without normal force.
metrics.json's "contacts" (walking.report)."""

from __future__ import annotations

from typing import Any

import numpy as np

from walking.observe import CONTACT_READING_FIELDS, NO_NORMAL_FORCE_N
from walking.params import TIME_STEP_S

# A foot's friction ratio |F_t| / F_n is taken where its normal force is above this [N]
# (FootContact.in_contact's threshold; below it the ratio of two roundings says nothing),
# and a foot is on the ground from when its normal force exceeds it until it has none.
FOOT_LOADED_N = 1.0
# Friction counts as beyond the cone of coefficient mu above mu (1 + this): the cone's
# edge itself, where a sliding contact sits, is within rounding of mu.
COULOMB_TOLERANCE = 1e-9
# A lift-off after which the foot is on the ground again within this long [s] is a short
# contact loss: a touchdown bounce, a loaded foot dropping out for a tick.
SHORT_LOSS_S = 0.02
_C = {name: i for i, name in enumerate(CONTACT_READING_FIELDS)}


def lift_offs(normal_n: np.ndarray) -> tuple[int, int]:
    """(lift-offs, short losses) of one foot from its normal force per tick (n,): a
    lift-off is a tick with no normal force (at most NO_NORMAL_FORCE_N) while the foot is
    on the ground, i.e. after its force last exceeded FOOT_LOADED_N (a foot whose force
    flickers about zero is not on the ground); a short loss is one after which the foot is
    on the ground again within SHORT_LOSS_S."""
    window = int(round(SHORT_LOSS_S / TIME_STEP_S))
    on_ground = False
    count = short = 0
    loaded = normal_n > FOOT_LOADED_N
    none = normal_n <= NO_NORMAL_FORCE_N
    for k in range(len(normal_n)):
        if loaded[k]:
            on_ground = True
        elif none[k] and on_ground:
            on_ground = False
            count += 1
            short += bool(loaded[k + 1:k + 1 + window].any())
    return count, short


def contact_metrics(contacts: np.ndarray, phases: np.ndarray, ground_friction: float
                    ) -> dict[str, Any]:
    """What DART's contacts did over a walk, from the log's contact readings (n,
    CONTACT_READING_FIELDS; row k: the contacts of the step before tick k) and phases:

    - flight_ticks: ticks with no normal force on either foot (after the first tick,
      which no step precedes);
    - lift_offs (lift_offs), over both feet; per swing started, and
      extra_lift_offs beyond the one each swing plans; short_contact_losses: those after
      which the foot was back on the ground within SHORT_LOSS_S (touchdown bounces, a
      loaded foot dropping out for a tick);
    - friction_beyond_coulomb_ticks: ticks where a foot's |F_t| / F_n (its summed
      friction over its summed normal force, F_n > FOOT_LOADED_N) exceeds the ground
      friction, and the worst such ratio; contact_worst_friction_ratio the same for single
      contacts carrying normal force;
    - friction_without_normal_*: contact-ticks with friction at a contact that carries no
      normal force, the largest such friction [N] and its impulse [N s].
    """
    c = np.asarray(contacts, float)
    if len(c) <= 1:
        return {"flight_ticks": 0, "lift_offs": 0, "swings": 0, "lift_offs_per_swing": None,
                "extra_lift_offs": 0, "short_contact_losses": 0,
                "friction_beyond_coulomb_ticks": 0,
                "friction_beyond_coulomb_worst_ratio": 0.0,
                "contact_worst_friction_ratio": 0.0,
                "friction_without_normal_contact_ticks": 0,
                "friction_without_normal_worst_n": 0.0,
                "friction_without_normal_impulse_ns": 0.0, "ground_friction": ground_friction}
    c = c[1:]
    normal = c[:, [_C["normal_left"], _C["normal_right"]]]
    per_foot = [lift_offs(normal[:, k]) for k in range(2)]
    n_lift = sum(n for n, _ in per_foot)
    swinging = np.char.startswith(np.asarray(phases).astype(str), "ssp")
    swings = int(np.count_nonzero(swinging[1:] & ~swinging[:-1]) + (1 if swinging[0] else 0))
    ratios = np.zeros_like(normal)
    for k, side in enumerate(("left", "right")):
        friction = np.hypot(c[:, _C[f"friction_{side}_x"]], c[:, _C[f"friction_{side}_y"]])
        enough = normal[:, k] > FOOT_LOADED_N
        ratios[enough, k] = friction[enough] / normal[enough, k]
    beyond = (ratios > ground_friction * (1.0 + COULOMB_TOLERANCE)).any(axis=1)
    return {
        "flight_ticks": int(np.count_nonzero((normal <= NO_NORMAL_FORCE_N).all(axis=1))),
        "lift_offs": n_lift,
        "swings": swings,
        "lift_offs_per_swing": n_lift / swings if swings else None,
        "extra_lift_offs": n_lift - swings,
        "short_contact_losses": sum(s for _, s in per_foot),
        "friction_beyond_coulomb_ticks": int(np.count_nonzero(beyond)),
        "friction_beyond_coulomb_worst_ratio": float(ratios.max()),
        "contact_worst_friction_ratio": float(c[:, _C["contact_ratio_max"]].max()),
        "friction_without_normal_contact_ticks": int(c[:, _C["unloaded_friction_contacts"]]
                                                     .sum()),
        "friction_without_normal_worst_n": float(c[:, _C["unloaded_friction_max"]].max()),
        "friction_without_normal_impulse_ns": float(c[:, _C["unloaded_friction_sum"]].sum()
                                                    * TIME_STEP_S),
        "ground_friction": ground_friction,
    }
