"""Named parameter sets.

- `seed`: the method's results section exactly (T_DSP = T_SSP = 0.1 s, offset 0.05 m,
  CoM height 0.47 m, swing apex 0.1 m, distance 0.5 m, spread 0.06 m, step 0.08 m, its
  weights). Not physically possible for iCub: it runs, falls, and the feasibility report
  says why (walking.feasibility).
- `seed-feasible`: the method's geometry at the shortest phase durations that walk.
- `classroom`: a calm gait that looks good at real time.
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
    # The shortest T_DSP = T_SSP that walks with margin: T = 0.2 and 0.3 s and steps of
    # 0.07 and 0.09 m also walk (measured); 0.15 s does not. In double support the CoM
    # must win over the feet (w_com_dsp 100) so it is stopped after each landing.
    "seed-feasible": _TRACKING.replace(t_dsp=0.25, t_ssp=0.25, w_com_dsp=100.0,
                                       w_pelvis=10.0),
    "classroom": _TRACKING.replace(t_dsp=0.7, t_ssp=0.6, step_length=0.05, swing_height=0.03,
                                   offset=0.02),
}


def preset(name: str) -> WalkParams:
    try:
        return PRESETS[name]
    except KeyError:
        raise ParameterError(f"unknown preset {name!r}; available: {sorted(PRESETS)}") from None
