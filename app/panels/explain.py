"""Short notes for a class: what each layer of the scene and each panel shows, the
formula in plain text (viser's markdown has no LaTeX), and what to watch for."""

from __future__ import annotations

import viser

from view.scene import FORCE_SCALE_M_PER_N, SLIP_COLORMAP

SLIP_COLOR_NAMES = ("cyan", "yellow", "red")  # SLIP_COLORMAP's colours, in words
_SCALE = ", ".join(f"{name} at {ratio:g}" for (ratio, _), name
                   in zip(SLIP_COLORMAP, SLIP_COLOR_NAMES, strict=True))

NOTES: tuple[tuple[str, str], ...] = (
    ("The robot", "iCub's real meshes, posed from DART's state every frame. A link turns "
     "**red** while its joint's torque is at the motor's limit, **orange** while the joint "
     "is at the end of its range. Watch the ankles: they saturate first on fast gaits."),
    ("Footprints", "Blue left, red right, yellow the next landing, faded once done. A step "
     "counts only when DART reports the swing foot on the ground."),
    ("Support polygon (green)", "The convex hull of the feet DART reports in contact: one "
     "foot in single support, both in double support. Balance needs the centre of pressure "
     "inside it."),
    ("CoM (black ball, disc on the ground)", "The whole-body centre of mass from DART and "
     "its ground projection; purple: where the plan wants it now, and the plan's path for "
     "this phase. With the method's offset the disc leaves the green polygon: the walk then "
     "relies on dynamics, not on static balance."),
    ("Plan's ZMP (dark orange pin)", "Where the ground force must act for the CoM to follow "
     "its plan, on the cart-table model: p = c - (c_z / g) c_ddot. A plan that accelerates "
     "the CoM hard pushes this point far outside the feet: then no controller can follow "
     "the plan exactly. Try a short T_DSP and watch it fly off."),
    ("Two CoM planners (Gait tab, CoM planner)", "hermite, the method's: each double "
     "support moves the CoM rest to rest over the next foot, ignoring that the robot is a "
     "pendulum. zmp-preview: the CoM comes out of a ZMP reference that steps from foot to "
     "foot (the dark orange line on the ground; the ZMP pin runs along it), through the "
     "linear inverted pendulum c_ddot = (g / z) (c - p), with the reference seen 1.6 s "
     "ahead; its predicted CoM is the light blue 'ghost' line. Its plan's ZMP stays on the "
     "feet, so the QP can follow it: load the preset fast, walk it, then switch the "
     "planner to hermite, Reset and walk again."),
    ("Centre of pressure (teal pin, its trail on the ground)", "Where DART's contact "
     "forces act on average: p = sum f_z,i p_i / sum f_z,i over the contact points. It "
     "can never leave the support polygon; when the plan's ZMP is outside, the controller "
     "deviates and the CoM error grows (Plots)."),
    ("Capture point (pink disc and trail; dark pink: the plan's)", "The divergent "
     "component of motion, DCM: xi = c + c_dot / omega, omega = sqrt(g / h), from DART's CoM "
     "and its velocity (the plan's from the CoM plan). It runs away from the centre of "
     "pressure p: xi_dot = omega (xi - p). While it is inside the support polygon (green: "
     "the 0-step capture region) the robot can stop over its feet; once it leaves, only a "
     "step can catch it. Watch it in Plots against the support's edges."),
    ("1-step capture region (pink outline, single support)", "Where the swing foot, "
     "landing within the rest of this swing and inside the leg's reach (no crossing, no "
     "touching the stance foot), still captures the robot: with the CoP anywhere on the "
     "stance sole until touchdown at T, the DCM is then at p + (xi - p) e^(omega T), and "
     "the new sole must contain it (Koolen et al. 2012). It shrinks and runs off as the "
     "DCM leaves the stance foot; when it is empty, one step is not enough."),
    ("Step adjustment (Balance folder)", "off: the footsteps are the plan's. dcm: in single "
     "support, once the measured DCM is 1 cm from the plan's, a small QP moves the next "
     "footstep (and the swing's end, within 0.5 to 1.2 T_SSP) so that the DCM lands where a "
     "steady walk has it, and the footsteps after it are re-planned from where it lands. "
     "The lesson: load fast, switch it off, push the robot sideways in single support "
     "(Push, left or right): it falls; Reset, switch it on, push again: the yellow "
     "footprint moves out to catch the DCM."),
    ("Friction pyramids", "The QP's linearized cones at the loaded corners (inner: mu / "
     "sqrt 2, outer: mu). Colour: |f_t| / (mu f_n) of the force DART measures there, with "
     f"the QP's mu: {_SCALE} and above. Near 1 the corner asks for all the friction the "
     "controller allows."),
    ("Contact forces (magenta arrows)", "DART's force at each contact point, "
     f"{FORCE_SCALE_M_PER_N * 100:g} m per 100 N."),
    ("Plots", "Dashed: planned or asked for; solid: what happened in DART. The vertical "
     "forces show the QP's plan against DART's measurement: they differ when the plan "
     "asks for what the contacts cannot give."),
    ("QP", "The quadratic program x = [dv, u, f] solved at every 1 ms tick: each task adds "
     "w ||J dv - a_des||^2; the dynamics are an equality; friction pyramids, torque limits "
     "and joint limits are inequalities. A constraint 'at a bound' binds: it decides the "
     "motion instead of the tasks."),
    ("Plan", "Before you press Walk: the inverse dynamics of the plan on the sliders, "
     "assuming perfect tracking. Each ✗ says what the controller will have to give up."),
    ("Exercises", "One per concept, in the order of these notes. Check judges your answer "
     "against the physics: a walk in DART and the feasibility check, run beside the walk "
     "on screen. Each page has its own answers; python -m walking.exercises does the "
     "same headless."),
)


class ExplainPanel:
    def __init__(self, gui: viser.GuiApi) -> None:
        for title, text in NOTES:
            gui.add_markdown(f"**{title}.** {text}")
