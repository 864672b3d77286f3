"""Named parameter sets.

- `seed`: the method's results section exactly (T_DSP = T_SSP = 0.1 s, offset 0.05 m,
  CoM height 0.47 m, swing apex 0.1 m, distance 0.5 m, spread 0.06 m, step 0.08 m, its
  weights). Not physically possible for iCub: it runs, falls, and the feasibility report
  says why (walking.feasibility).
- `seed-feasible`: the method's geometry at short phase durations (0.25 s) with a lower
  swing apex (0.05 m): what of the method's gait iCub can walk within its joint limits.
- `classroom`: a calm gait that looks good at real time, whose plan passes the
  feasibility check: at T_DSP 0.7 s the method's rest-to-rest CoM shift (its
  acceleration 6 D / T_DSP^2 at each double support's start, 1.1 m/s^2) put the ZMP
  7 mm outside the feet for an instant; at 0.75 s it stays inside.
- `fast`: the zmp-preview CoM planner (walking.com_planners) at 0.13 m steps every 0.4 s
  (T_DSP 0.05 s, T_SSP 0.35 s), the fastest walk here whose plan passes the feasibility
  check (0.314 m/s over 10 m), with DCM step adjustment on (walking.balance): unpushed
  its DCM stays within a few mm of the plan, so the adjustment never engages and the walk
  is the same as with `off`; pushed, it moves the next footstep to catch the robot.
  seed, seed-feasible and classroom keep `off`: they are the method.
- `brisk`: `fast` at 0.15 m steps every 0.35 s (T_SSP 0.3 s), a 0.015 m apex, and the ZMP
  reference rolling 0.1 m heel to toe along each stance sole (`zmp_travel`): the fastest
  walk here that meets every bar. Over 10 m (`python -m walking --preset brisk --distance
  10`): 0.418 m/s, 68/68 steps, CoM RMS 1.0 mm and swing-foot RMS 0.4 mm against the
  plan, every joint inside its range (DART's state), at most 0.05 of its velocity limit
  and at its torque limit at times (never beyond); its plan passes the feasibility
  check, the stance knee at 1.00 of its limit (benchmarks/brisk.py).
"""

from __future__ import annotations

from walking.errors import ParameterError
from walking.params import WalkParams

# The method's geometry with weights that track well (feet stiff, CoM firm, posture
# light); the walking presets start from it. The method's own weights are the defaults.
_TRACKING = WalkParams(
    w_com_stand=10.0, w_com_dsp=10.0, w_com_ssp=10.0,
    w_foot_stand=100.0, w_foot_dsp=100.0, w_foot_swing=100.0, w_foot_stance=100.0,
)

PRESETS: dict[str, WalkParams] = {
    "seed": WalkParams(),
    # The method's geometry at T_DSP = T_SSP = 0.25 s, with the swing apex at 0.05 m. With
    # iCub's joint ranges held, its 0.1 m apex falls at every T from 0.25 to 0.6 s
    # (measured: the stance knee reaches its stop, the arms hit theirs); at 0.05 m the
    # walk also survives T_DSP or T_SSP 0.3 s, steps of 0.07 m and a 0.07 m spread. In
    # double support the CoM must win over the feet (w_com_dsp 100) so it is stopped
    # after each landing, and in single support it weighs 30 (CoM RMS 15.8 instead of
    # 17.5 mm at 10); a stiffer, heavier swing-foot task (kp_foot 300, w_foot_swing 300)
    # keeps the swing error below a millimetre.
    "seed-feasible": _TRACKING.replace(t_dsp=0.25, t_ssp=0.25, swing_height=0.05,
                                       w_com_dsp=100.0, w_com_ssp=30.0, w_pelvis=10.0,
                                       w_foot_swing=300.0, kp_foot=300.0),
    # seed-feasible's weights and gains on the pendulum-consistent planner, at the
    # fastest gait whose plan passes the feasibility check (walking.feasibility). The
    # ZMP reference sits on the ankle, 0.03 m behind the sole's centre: at the centre the
    # ankle pitch spends 8.5 of its 24 N m holding the robot up, and the lift-off of
    # each swing (the method's cubic starts at 1.5 D / (T_SSP / 2)^2 forward) needs the
    # rest. The CoM 0.01 m lower than the others' keeps 0.13 m steps within the legs'
    # reach; a 0.02 m swing apex keeps the knee below its limit.
    "fast": _TRACKING.replace(com_planner="zmp-preview", distance=3.0, step_length=0.13,
                              t_dsp=0.05, t_ssp=0.35, swing_height=0.02, com_height=0.46,
                              zmp_forward_offset=-0.03, w_com_dsp=100.0, w_com_ssp=30.0,
                              w_pelvis=10.0, w_foot_swing=300.0, kp_foot=300.0,
                              step_adjustment="dcm"),
    "classroom": _TRACKING.replace(t_dsp=0.75, t_ssp=0.6, step_length=0.05, swing_height=0.03,
                                   offset=0.02),
}

# fast's weights, gains and CoM height at 0.15 m steps (the longest the parameters allow)
# every T_DSP + T_SSP = 0.05 + 0.3 s. With the ZMP reference held on the ankle the swing
# leg's inertia pushes the whole-body ZMP past the toe at each lift-off (in the plan the
# stance ankle pitch needs 1.3 x its 24 N m at T_SSP 0.31 s) and its braking before
# touchdown loads the stance knee; rolling the reference 0.1 m from heel to toe over each
# single support, centred on the ankle, brings both within their limits. The last
# millimetres: T_SSP 0.3 s needs the 0.015 m apex (0.02 m: the ankle at 1.03). A smoother
# swing profile (a quintic, no jump in acceleration at lift-off) made it worse:
# docs/planners.md.
# brisk keeps the step adjustment off (fast's is dcm): its figures were measured so, and
# dcm on brisk has not been measured.
PRESETS["brisk"] = PRESETS["fast"].replace(step_length=0.15, t_ssp=0.3, swing_height=0.015,
                                           zmp_travel=0.1, step_adjustment="off")


def preset(name: str) -> WalkParams:
    try:
        return PRESETS[name]
    except KeyError:
        raise ParameterError(f"unknown preset {name!r}; available: {sorted(PRESETS)}") from None
