"""The walking state machine: STAND -> (DSP -> SSP)* -> DSP -> STAND, plus FALLEN.

A phase says which feet carry the robot (and so which of the three QP controllers
runs), which foot swings, and for how long. The schedule is built from the footsteps:
before each step a DSP of T_DSP shifts the CoM over the foot that will carry the robot,
then an SSP of T_SSP swings the other foot to its footstep; after the last step a final
DSP brings the CoM back between the feet and the robot stands.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from walking.footsteps import Footstep, other_side


class Phase(enum.Enum):
    STAND = "stand"
    DSP = "dsp"
    SSP_LEFT = "ssp_left"  # left foot swings, right foot carries
    SSP_RIGHT = "ssp_right"  # right foot swings, left foot carries
    FALLEN = "fallen"

    @property
    def swing_side(self) -> str | None:
        return {Phase.SSP_LEFT: "left", Phase.SSP_RIGHT: "right"}.get(self)

    @property
    def support_sides(self) -> tuple[str, ...]:
        """Feet in contact; selects the QP controller (both / left / right)."""
        if self is Phase.SSP_LEFT:
            return ("right",)
        if self is Phase.SSP_RIGHT:
            return ("left",)
        if self is Phase.FALLEN:
            return ()
        return ("left", "right")

    @staticmethod
    def swinging(side: str) -> Phase:
        return Phase.SSP_LEFT if side == "left" else Phase.SSP_RIGHT


# Standing still before the first DSP, so a run starts from a settled state.
INITIAL_STAND_S = 0.3


@dataclass(frozen=True)
class PhaseSpec:
    """One entry of the schedule."""

    phase: Phase
    duration_s: float  # inf for the final STAND
    footstep: Footstep | None  # DSP: the step that follows; SSP: where the swing lands
    support_side: str | None  # the side the CoM goes over (DSP and SSP); None when centred


def mid_second_single_support_s(t_dsp_s: float, t_ssp_s: float) -> float:
    """The nominal middle of a walk's second single support (the first swing of the foot
    that did not step first) [s]: where the push benchmarks and exercises push."""
    return INITIAL_STAND_S + 2 * t_dsp_s + 1.5 * t_ssp_s


def mid_second_double_support_s(t_dsp_s: float, t_ssp_s: float) -> float:
    """The nominal middle of a walk's second double support [s]."""
    return INITIAL_STAND_S + 1.5 * t_dsp_s + t_ssp_s


def build_schedule(footsteps: list[Footstep], t_dsp_s: float, t_ssp_s: float,
                   initial_stand_s: float = INITIAL_STAND_S) -> list[PhaseSpec]:
    """The phases of a walk over `footsteps`, in order."""
    schedule = [PhaseSpec(Phase.STAND, initial_stand_s, None, None)]
    for step in footsteps:
        support = other_side(step.side)
        schedule.append(PhaseSpec(Phase.DSP, t_dsp_s, step, support))
        schedule.append(PhaseSpec(Phase.swinging(step.side), t_ssp_s, step, support))
    if footsteps:
        schedule.append(PhaseSpec(Phase.DSP, t_dsp_s, None, None))
    schedule.append(PhaseSpec(Phase.STAND, float("inf"), None, None))
    return schedule
