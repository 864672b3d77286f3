"""Every tunable number of a walk, declared once.

Each field carries its unit, valid range and help text in its metadata, so the CLI
(`cli.flags`), the app's sliders and `metrics.json` are all generated from these
dataclasses. Values are validated in `__post_init__`; a bad value raises
`ParameterError` naming the field, the value and the range.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

from walking.errors import ParameterError
from walking.footsteps import check_turn

TIME_STEP_S = 0.001  # control and physics period [s] (1 kHz)
GRAVITY_M_S2 = 9.81  # DART's gravity and the planners' pendulum [m/s^2]
PUSH_DURATION_S = 0.05  # a push's impulse is spread over this long [s]

SWING_RULES = ("finite-difference", "continuous-acceleration")
COM_PLANNERS = ("hermite", "zmp-preview")  # walking.com_planners
CONE_CHOICES = ("inner", "outer")
# How DART solves its contacts (walking.sim.CONTACT_SOLVERS says what each is).
CONTACT_SOLVERS = ("coulomb", "dantzig")
STEP_ADJUSTMENTS = ("off", "dcm")  # walking.balance, walking.step_adjustment


# When a change applies: at the next control tick, from the next step (the footsteps ahead
# are re-planned), or at the next reset (it changes the simulated world itself).
APPLIES = ("tick", "step", "reset")


def _meta(kind: str, help: str, group: str, applies: str, **extra: Any) -> dict[str, Any]:
    return dict(kind=kind, help=help, group=group, applies=applies, live=applies == "tick",
                **extra)


def _num(default: float, lo: float, hi: float, unit: str, help: str, group: str,
         live: bool = False, applies: str | None = None) -> Any:
    """A float parameter with its range; `live` is short for applies="tick"."""
    when = applies or ("tick" if live else "step")
    return field(default=default, metadata=_meta("float", help, group, when, lo=lo, hi=hi,
                                                 unit=unit))


def _choice(default: str, choices: tuple[str, ...], help: str, group: str,
            applies: str = "step") -> Any:
    return field(default=default, metadata=_meta("choice", help, group, applies,
                                                 choices=choices, unit=""))


def _flag(default: bool, help: str, group: str, applies: str = "step") -> Any:
    return field(default=default, metadata=_meta("bool", help, group, applies, unit=""))


@dataclass(frozen=True)
class WalkParams:
    """All parameters of one walk. Units are SI (m, s, N, N m); weights are unitless."""

    # --- gait (applies from the next step) ---
    distance: float = _num(0.5, 0.0, 20.0, "m", "distance to walk (along the path)", "gait")
    step_length: float = _num(0.08, 0.01, 0.15, "m", "forward travel of one footstep", "gait")
    spread: float = _num(0.06, 0.05, 0.10, "m",
                         "lateral distance of each foot from the walking line", "gait")
    offset: float = _num(0.05, 0.0, 0.07, "m",
                         "how far the single-support CoM target is moved from the support "
                         "foot centre toward the walking line", "gait")
    com_height: float = _num(0.47, 0.40, 0.475, "m", "CoM height above the ground", "gait")
    swing_height: float = _num(0.10, 0.005, 0.12, "m", "swing-foot apex height", "gait")
    t_dsp: float = _num(0.1, 0.05, 2.0, "s", "double-support duration", "gait")
    t_ssp: float = _num(0.1, 0.05, 2.0, "s", "single-support (swing) duration", "gait")
    swing_rule: str = _choice("continuous-acceleration", SWING_RULES,
                              "swing-foot mid-point velocity rule", "gait")
    turn_deg: float = _num(0.0, -175.0, 175.0, "deg",
                           "how far the path turns over the distance (positive: left); the "
                           "feet, pelvis and chest follow its heading", "gait")

    # --- CoM planner (applies from the next step) ---
    com_planner: str = _choice("hermite", COM_PLANNERS,
                               "hermite: the method's rest-to-rest cubic per phase; "
                               "zmp-preview: preview control of the ZMP on the linear "
                               "inverted pendulum (walking.com_planners)", "planner")
    preview_horizon: float = _num(1.6, 0.2, 3.0, "s",
                                  "how far ahead the zmp-preview planner sees the ZMP "
                                  "reference", "planner")
    zmp_forward_offset: float = _num(0.0, -0.05, 0.05, "m",
                                     "zmp-preview: where the ZMP reference sits on the stance "
                                     "sole, ahead of its centre (the ankle is 0.031 m behind "
                                     "it)", "planner")
    zmp_travel: float = _num(0.0, 0.0, 0.12, "m",
                             "zmp-preview: how far the ZMP reference moves forward along the "
                             "stance sole over a single support, heel to toe, centred on "
                             "zmp_forward_offset (0: it stays put)", "planner")
    preview_feedback: bool = _flag(False, "zmp-preview: re-plan at every phase start from "
                                   "DART's CoM position and velocity (otherwise from where "
                                   "the plan itself had got to)", "planner")

    # --- balance (applies from the next step) ---
    step_adjustment: str = _choice("off", STEP_ADJUSTMENTS,
                                   "off: the footsteps are the plan's; dcm: in single support "
                                   "the next footstep (and its timing) moves to catch the "
                                   "measured capture point (DCM), and the footsteps after it "
                                   "are re-planned from where it lands (walking.balance)",
                                   "balance")

    # --- contact model ---
    mu: float = _num(0.7, 0.1, 1.5, "", "friction coefficient the QP's cones assume: the "
                     "controller's model only, the ground's own is ground_friction (a "
                     "low-friction walk lowers both)", "contact", live=True)
    cone: str = _choice("inner", CONE_CHOICES,
                        "linearized cone: inner (mu/sqrt2) or outer (mu) pyramid", "contact")
    ground_friction: float = _num(1.0, 0.1, 2.0, "", "DART's ground/foot Coulomb friction: "
                                  "the simulated world's (the QP assumes mu)", "contact",
                                  applies="reset")
    contact_solver: str = _choice("dantzig", CONTACT_SOLVERS,
                                  "how DART solves the contacts: dantzig (DART's default "
                                  "boxed LCP: friction bounded per axis by normal forces that "
                                  "can vanish afterwards, so beyond Coulomb at times) or "
                                  "coulomb (each contact's force inside the Coulomb cone of "
                                  "ground_friction, DART's NSGS solver)", "contact",
                                  applies="reset")

    # --- task weights (apply at the next tick) ---
    # Reading of the method's "2, 5, 1, 1 for the CoM, 3, 5, 3, 1 for the right leg and
    # 3, 5, 1, 3 for the left leg": one weight per FSM phase, in the order
    # (stand, DSP, SSP swinging right, SSP swinging left). Per foot that is
    # stand 3, DSP 5, swing 3, stance 1, the same for both feet.
    w_com_stand: float = _num(2.0, 0.0, 1000.0, "", "CoM task weight while standing", "weights",
                              live=True)
    w_com_dsp: float = _num(5.0, 0.0, 1000.0, "", "CoM task weight in double support",
                            "weights", live=True)
    w_com_ssp: float = _num(1.0, 0.0, 1000.0, "", "CoM task weight in single support",
                            "weights", live=True)
    w_foot_stand: float = _num(3.0, 0.0, 1000.0, "", "foot task weight while standing",
                               "weights", live=True)
    w_foot_dsp: float = _num(5.0, 0.0, 1000.0, "", "foot task weight in double support",
                             "weights", live=True)
    w_foot_swing: float = _num(3.0, 0.0, 1000.0, "", "swing-foot task weight", "weights",
                               live=True)
    w_foot_stance: float = _num(1.0, 0.0, 1000.0, "", "stance-foot task weight in single "
                                "support", "weights", live=True)
    w_chest: float = _num(1.0, 0.0, 1000.0, "", "chest orientation task weight", "weights",
                          live=True)
    w_pelvis: float = _num(1.0, 0.0, 1000.0, "", "pelvis orientation task weight", "weights",
                           live=True)
    w_posture: float = _num(0.01, 0.0, 10.0, "", "joint posture task weight", "weights",
                            live=True)
    regularization: float = _num(1e-6, 1e-9, 1e-2, "", "QP regularization r on all variables",
                                 "weights", live=True)

    # --- gains (apply at the next tick); Kd is critically damped: 2 sqrt(Kp) ---
    kp_com: float = _num(100.0, 0.0, 2000.0, "1/s^2", "CoM task stiffness", "gains", live=True)
    kp_foot: float = _num(100.0, 0.0, 2000.0, "1/s^2", "foot task stiffness", "gains", live=True)
    kp_orientation: float = _num(100.0, 0.0, 2000.0, "1/s^2",
                                 "chest and pelvis orientation stiffness", "gains", live=True)
    kp_posture: float = _num(10.0, 0.0, 2000.0, "1/s^2", "posture task stiffness", "gains",
                             live=True)

    # --- simulation ---
    torque_limits: bool = _flag(True, "respect the URDF joint torque limits (QP bounds)", "sim",
                                applies="reset")
    joint_limits: bool = _flag(True, "keep the joints inside their URDF position ranges and "
                               "velocity limits (QP bounds; DART's end stops hold regardless)",
                               "sim", applies="reset")
    # The URDF gives every joint 1 N m s/rad (tests/test_model.py checks it).
    joint_damping: float = _num(1.0, 0.0, 2.0, "N m s/rad",
                                "viscous damping of every joint, applied by DART and modelled "
                                "by the QP (the URDF's value by default; 0 = frictionless)",
                                "sim", applies="reset")

    def __post_init__(self) -> None:
        for f in fields(self):
            validate_value(f, getattr(self, f.name))
        check_turn(self.distance, math.radians(self.turn_deg), self.spread)
        if self.step_length > 0 and self.distance > 0 and self.distance / self.step_length > 200:
            raise ParameterError(
                f"distance/step_length = {self.distance / self.step_length:.0f} steps; "
                "at most 200 steps per walk")

    @property
    def turn_rad(self) -> float:
        return math.radians(self.turn_deg)

    @property
    def cone_mu(self) -> float:
        """The friction coefficient of the linearized pyramid's faces."""
        return self.mu / math.sqrt(2.0) if self.cone == "inner" else self.mu

    def replace(self, **changes: Any) -> WalkParams:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def fields_applying(when: str) -> tuple[str, ...]:
    """Names of the fields whose changes apply at `when` ("tick", "step" or "reset")."""
    if when not in APPLIES:
        raise ParameterError(f"when = {when!r}: expected one of {list(APPLIES)}")
    return tuple(f.name for f in fields(WalkParams) if f.metadata["applies"] == when)


def live_fields() -> tuple[str, ...]:
    """Fields that apply at the next control tick (weights, gains, mu)."""
    return fields_applying("tick")


def step_fields() -> tuple[str, ...]:
    """Fields that apply from the next step (the footsteps ahead are re-planned)."""
    return fields_applying("step")


# Fields that change the simulated world itself: they apply when the walk is reset.
RESET_FIELDS = fields_applying("reset")


def param_fields() -> tuple[dataclasses.Field, ...]:
    return fields(WalkParams)


def param_field(name: str) -> dataclasses.Field:
    for f in fields(WalkParams):
        if f.name == name:
            return f
    known = [f.name for f in fields(WalkParams)]
    raise ParameterError(f"unknown parameter {name!r}; known: {known}")


def validate_value(f: dataclasses.Field, value: Any) -> None:
    """Raise ParameterError unless `value` is valid for field `f`."""
    meta = f.metadata
    kind = meta["kind"]
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{f.name} = {value!r}: expected a number in "
                                 f"[{meta['lo']}, {meta['hi']}]")
        if not math.isfinite(value) or not meta["lo"] <= value <= meta["hi"]:
            raise ParameterError(f"{f.name} = {value!r} is outside [{meta['lo']}, {meta['hi']}]"
                                 f"{' ' + meta['unit'] if meta['unit'] else ''}")
    elif kind == "choice":
        if value not in meta["choices"]:
            raise ParameterError(f"{f.name} = {value!r}: expected one of {list(meta['choices'])}")
    elif kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(f"{f.name} = {value!r}: expected true or false")


def clamp_value(name: str, value: Any) -> tuple[Any, str | None]:
    """Coerce a value from an untrusted client into the field's range.

    Returns (value, notice). A finite number outside the range is clamped (notice says
    so); anything else that cannot be used raises ParameterError.
    """
    f = param_field(name)
    meta = f.metadata
    if meta["kind"] == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{name}: {value!r} is not a number")
        value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f"{name}: {value!r} is not finite")
        clamped = min(max(value, meta["lo"]), meta["hi"])
        if clamped != value:
            return clamped, (f"{name}: {value:g} clamped to {clamped:g} "
                             f"(range [{meta['lo']:g}, {meta['hi']:g}])")
        return value, None
    validate_value(f, value)
    return value, None
