"""Balance that reacts: the capture point (DCM), measured and planned, and DCM step
adjustment in single support. The walker calls `Balance` at every tick (walking.walker).

The capture point. The divergent component of motion (DCM, the instantaneous capture
point) of the linear inverted pendulum of height h is

    xi = c + c' / omega,        omega = sqrt(g / h)        (h = WalkParams.com_height)

with c the CoM's horizontal position: measured from DART's state (through Pinocchio's
CoM and its velocity) and planned from the CoM plan's position and velocity at the tick.
It runs away from the centre of pressure p, xi' = omega (xi - p): a robot whose DCM is
inside its support polygon can stop over its feet (the 0-step capture region), and one
whose DCM has left it must step.

Step adjustment (`params.step_adjustment == "dcm"`, walking.step_adjustment for the QP):

- It engages in a swing once the measured DCM is DCM_DEADBAND_M from the plan's (unpushed,
  `fast` stays within 3.4 mm of its plan, so an unpushed walk never engages and is the
  same with and without it). The QP then takes the measured DCM less the dead band (a
  soft dead band: nothing jumps at engagement).
- Once engaged, the CoM is no longer pulled back to its plan (the plan is where a robot
  that was not pushed would be; the CoM task would ask for accelerations that no centre
  of pressure inside a 6 cm wide sole can give). Its horizontal rows follow the pendulum
  about the CoP of a DCM feedback instead:

      p_cmd = clip_sole( p_plan + (1 + k / omega) (xi - xi_plan) ),   k = omega,
      c''_ref = omega^2 (c - p_cmd),   c_ref = c,   c'_ref = c'

  with p_plan = c_plan - c''_plan / omega^2 and clip_sole the stance sole less
  COP_MARGIN_M: unsaturated the DCM error decays at rate k; saturated (a real push) it
  is the ankle strategy, the CoP at the sole's edge nearest the DCM. The QP's p_s is p_cmd.
- The QP is solved every ADJUST_EVERY_TICKS ticks until ADJUST_FREEZE_S before the
  swing's end (then the foot lands where it is headed), with the plan's footstep as u_nom,
  the steady walk's DCM offset (step_adjustment.steady_dcm_offset) as b_nom, and the
  swing lasting between SWING_TIME_MIN_FRACTION and SWING_TIME_MAX_FRACTION of T_SSP.
  The rest of the swing is re-planned to each answer (walking.swing_retarget: continuous
  up to the acceleration), and the phase ends at the new time.
- A step that lands more than ADJUSTED_STEP_M or ADJUSTED_TIMING_S from its plan counts
  (metrics' `adjusted_steps`); at the double support that follows, the walk is re-planned
  from the landed feet to the same goal (the other foot steps next, the feet's mid-point
  comes back to the walking line by at most LATERAL_RETURN_M a step) and that phase's CoM
  plan starts from DART's CoM position and velocity.

The capture regions drawn in the app (`capture_regions`): the 0-step region is the support
polygon; the 1-step region (Koolen et al., "Capturability-based analysis and control of
legged locomotion", 2012) is where the swing foot, landing within the rest of this swing
and inside its reach (the QP's box), still captures the robot: with the CoP anywhere in
the stance sole until touchdown at T, the DCM is then at r + (xi - r) e^(omega T) (r the
CoP), and it is captured if it lies inside the new foot's sole.
"""

from __future__ import annotations

import copy
import math
import time
from typing import Any

import numpy as np

from walking import model as M
from walking.feasibility import convex_hull
from walking.footsteps import Footstep, other_side
from walking.fsm import PhaseSpec
from walking.params import GRAVITY_M_S2, WalkParams
from walking.recorder import WalkStats
from walking.references import FOOT_ROW, TOUCHDOWN_DESCENT_M_S
from walking.step_adjustment import (
    StepAdjuster,
    StepAdjustmentError,
    StepLimits,
    clip_to_foot,
    dcm_into,
    steady_dcm_offset,
)
from walking.swing_retarget import RetargetedSwing
from walking.tasks import PhaseWeights

# The adjustment engages once the measured DCM is this far from the plan's [m] (3x the
# largest unpushed error of `fast`, 3.4 mm).
DCM_DEADBAND_M = 0.01
# Once engaged, the QP is solved every this many ticks (5 ms: the DCM moves a few mm in
# that time; a solve costs about 0.1 ms, a tick 1-2 ms).
ADJUST_EVERY_TICKS = 5
# In the last this long of a swing the footstep and the swing's end no longer move [s] (a
# quintic re-planned in less time asks for large accelerations).
ADJUST_FREEZE_S = 0.05
# The shortest and longest swing the adjustment may make, as fractions of T_SSP.
SWING_TIME_MIN_FRACTION = 0.5
SWING_TIME_MAX_FRACTION = 1.2
# Once engaged, the CoM task's weight is this many times the swing foot's, and the chest's
# and pelvis' orientation weights are scaled by ENGAGED_UPPER_BODY_SCALE. With the plan's
# weights (fast: CoM 30, swing foot 300) the QP gives up the CoM first: a swing retargeted
# 0.2-0.3 m sideways within 0.2 s throws the CoM outward (the leg's angular momentum) and
# the DCM ran up to 2.3 times faster than the pendulum about the commanded CoP predicts.
# Weighted so, the QP keeps the CoM's pendulum and leans the upper body against the leg
# (the hip strategy). fast, 10 N s toward the stance side mid swing (270 deg): walks
# with the CoM's weight 2 and 3 times the swing foot's, falls at 1 (the plan's ratio 0.1
# falls too), 5 and 10; with the upper body's scale at 0.1 and 0.3, falls at 1 (in-process
# walks of 1 m). Its cost: 10 N s forward in the middle of the second double support now
# falls (the CoM held back while the foot reaches forward), where the plan's weights
# walked; 33 of 40 pushes survived against 27 (README, "Balance that reacts").
ENGAGED_COM_OVER_SWING = 2.5
ENGAGED_UPPER_BODY_SCALE = 0.1
# The DCM feedback's gain k, as k / omega, and the CoP's margin inside the sole [m].
DCM_FEEDBACK_GAIN = 1.0
COP_MARGIN_M = 0.01
FOOT_HALF_LENGTH_M = M.FOOT_HALF_LENGTH_M
FOOT_HALF_WIDTH_M = M.FOOT_HALF_WIDTH_M
# After a step that moved, the walk comes back to its line by at most this much a step
# [m] (in one step, after a 0.4 m side walk, the return was itself a push the other way).
LATERAL_RETURN_M = 0.03
# The double support after a step that moved lasts at least this long [s]: long enough for
# the CoP, held at the edge of the foot that caught the DCM, to bring the DCM back over
# the feet before the next foot lifts.
RECOVERY_DSP_S = 0.3
# ... when the DCM is this far inside the feet's hull at its start [m] (outside, the DCM
# runs away from any CoP the feet can give: the next foot must lift at once).
RECOVERY_DCM_INSIDE_M = 0.0
# A step counts as adjusted when it lands this far from its planned footstep [m] or this
# much sooner or later than planned [s].
ADJUSTED_STEP_M = 0.005
ADJUSTED_TIMING_S = 0.005
# Step times sampled to draw the 1-step capture region.
REGION_TIME_SAMPLES = 6


def omega_of(params: WalkParams) -> float:
    """The pendulum's omega = sqrt(g / h) [1/s]."""
    return math.sqrt(GRAVITY_M_S2 / params.com_height)


class Balance:
    """The DCM of each tick and the step adjustment (module docstring)."""

    def __init__(self) -> None:
        self.adjuster = StepAdjuster()
        self.limits = StepLimits()  # the reach box (the timing bounds are set per solve)
        self.reset()

    def reset(self) -> None:
        self.omega = math.nan
        self._height = math.nan  # the com_height omega was computed for
        self.dcm = np.zeros(2)  # measured, this tick (x, y) [m]
        self.dcm_des = np.zeros(2)  # the plan's
        self.message = ""  # the last QP failure
        # At the next double support: re-plan from the landed feet (a step moved), and
        # plan its CoM from DART's state.
        self.replan_pending = False
        self.plan_from_measured = False
        self._com_des = np.zeros(3)
        self.start_phase(None)

    def checkpoint_state(self) -> dict[str, Any]:
        """Its state now (walking.checkpoint): every field but the QP (which carries
        nothing from one solve to the next: walking.step_adjustment) and the reach box."""
        return copy.deepcopy({k: v for k, v in vars(self).items()
                              if k not in ("adjuster", "limits")})

    def restore_state(self, state: dict[str, Any]) -> None:
        vars(self).update(copy.deepcopy(state))

    def start_phase(self, spec: PhaseSpec | None) -> None:
        """A phase starts: the swing as planned, ending at the schedule's time."""
        self.retargeted: RetargetedSwing | None = None  # set once the adjustment engages
        swinging = spec is not None and spec.phase.swing_side and spec.footstep is not None
        self.step_target = (spec.footstep.position_world_m[:2].copy()
                            if swinging and spec is not None and spec.footstep is not None
                            else None)  # where the swing foot is headed now (x, y)
        self.phase_end_s = spec.duration_s if spec is not None else math.inf
        self._ticks_to_adjust = 0

    @property
    def engaged(self) -> bool:
        """The footstep of this swing is being adjusted."""
        return self.retargeted is not None

    def tick(self, params: WalkParams, spec: PhaseSpec, phase_time_s: float,
             refs: np.ndarray, feet_yaw_rad: dict[str, float], com_m: np.ndarray,
             com_velocity_m_s: np.ndarray, stats: WalkStats) -> np.ndarray:
        """The tick's DCM, and in single support with "dcm" the step adjustment: the swing
        rows of `refs` (walking.references.TickReferences.rows, refilled this tick) follow
        the re-planned swing and, once engaged, the CoM rows the DCM feedback (module
        docstring). Returns the CoM plan's position at the tick (what the log calls
        desired)."""
        if params.com_height != self._height:
            self._height = params.com_height
            self.omega = omega_of(params)
        omega = self.omega
        dcm_into(com_m, com_velocity_m_s, omega, self.dcm)
        dcm_into(refs[0], refs[1], omega, self.dcm_des)
        side = spec.phase.swing_side
        if self.step_target is None or side is None or params.step_adjustment != "dcm":
            return refs[0]
        start = time.perf_counter()
        row = FOOT_ROW[side]
        if self.retargeted is not None:
            self.retargeted.evaluate(phase_time_s, TOUCHDOWN_DESCENT_M_S, refs[row:row + 3])
        self._adjust(params, spec, phase_time_s, refs, feet_yaw_rad, omega, stats)
        com_des = refs[0]
        if self.retargeted is not None:
            # Engaged: the CoM as the pendulum about the DCM feedback's CoP, from where it is.
            cop = self.cop_command(refs, feet_yaw_rad, side, omega)
            self._com_des[:] = refs[0]
            com_des = self._com_des
            refs[0, :2] = com_m[:2]
            refs[1, :2] = com_velocity_m_s[:2]
            refs[2, :2] = omega ** 2 * (com_m[:2] - cop)
        stats.step_adjustment_s += time.perf_counter() - start
        return com_des

    def task_weights(self, params: WalkParams, weights: PhaseWeights) -> PhaseWeights:
        """The QP's task weights this tick (walking.tasks.TASK_NAMES' order) from the
        phase's: as they are unless the step adjustment is engaged; then the CoM's is
        ENGAGED_COM_OVER_SWING times the swing foot's and the chest's and pelvis'
        ENGAGED_UPPER_BODY_SCALE times theirs (the constants' comment says why)."""
        if self.retargeted is None:
            return weights
        w_com, w_left, w_right, w_chest, w_pelvis, w_posture = weights
        w_com = max(w_com, ENGAGED_COM_OVER_SWING * params.w_foot_swing)
        scale = ENGAGED_UPPER_BODY_SCALE
        return w_com, w_left, w_right, w_chest * scale, w_pelvis * scale, w_posture

    def cop_command(self, refs: np.ndarray, feet_yaw_rad: dict[str, float], swing_side: str,
                    omega: float) -> np.ndarray:
        """p_cmd of the DCM feedback (module docstring) from the CoM plan's rows of `refs`,
        inside the stance sole (its anchor in `refs`) less COP_MARGIN_M (x, y)."""
        plan_cop = refs[0, :2] - refs[2, :2] / omega ** 2
        stance = other_side(swing_side)
        return clip_to_foot(plan_cop + (1.0 + DCM_FEEDBACK_GAIN) * (self.dcm - self.dcm_des),
                            refs[FOOT_ROW[stance]], feet_yaw_rad[stance],
                            FOOT_HALF_LENGTH_M - COP_MARGIN_M, FOOT_HALF_WIDTH_M - COP_MARGIN_M)

    def _adjust(self, params: WalkParams, spec: PhaseSpec, phase_time_s: float,
                refs: np.ndarray, feet_yaw_rad: dict[str, float], omega: float,
                stats: WalkStats) -> None:
        """Engage, and solve the step QP every ADJUST_EVERY_TICKS ticks (module
        docstring); the swing is re-planned to its answer."""
        side = spec.phase.swing_side
        footstep, target = spec.footstep, self.step_target
        time_left = self.phase_end_s - phase_time_s
        if side is None or footstep is None or target is None or time_left < ADJUST_FREEZE_S:
            return
        error = self.dcm - self.dcm_des
        norm = math.hypot(error[0], error[1])
        if self.retargeted is None:
            if norm <= DCM_DEADBAND_M:
                return  # following the plan: the plan's footstep
        else:
            self._ticks_to_adjust -= 1
            if self._ticks_to_adjust > 0:
                return
        self._ticks_to_adjust = ADJUST_EVERY_TICKS
        start = time.perf_counter()
        dcm_used = self.dcm_des + error * (max(0.0, norm - DCM_DEADBAND_M) / max(norm, 1e-12))
        stance = other_side(side)
        cop = self.cop_command(refs, feet_yaw_rad, side, omega)
        nominal = footstep.position_world_m[:2]
        p = params
        offset = steady_dcm_offset(p.step_length, 2 * p.spread, p.t_ssp, p.t_dsp, omega, side,
                                   footstep.yaw_rad, p.zmp_forward_offset)
        limits = self.step_limits(p, phase_time_s)
        try:
            answer = self.adjuster.solve(dcm_used, omega, cop, refs[FOOT_ROW[stance], :2],
                                         feet_yaw_rad[stance], side, nominal, offset,
                                         max(spec.duration_s - phase_time_s, 0.0),
                                         target, time_left, limits)
        except StepAdjustmentError as err:
            stats.step_adjustment_failures += 1
            self.message = str(err)
            return  # the foot keeps its last target
        row = FOOT_ROW[side]
        if self.retargeted is None:
            self.retargeted = RetargetedSwing(spec.duration_s / 2, p.swing_height,
                                              spec.duration_s, nominal)
        end = phase_time_s + answer.time_left_s
        self.retargeted.retarget(phase_time_s, refs[row:row + 3].copy(), answer.step_world_m,
                                 end)
        self.step_target = answer.step_world_m
        self.phase_end_s = end
        stats.step_adjustment_us.append((time.perf_counter() - start) * 1e6)

    def step_limits(self, params: WalkParams, phase_time_s: float) -> StepLimits:
        """The reach box with this swing's timing bounds, counted from `phase_time_s`."""
        shortest = max(SWING_TIME_MIN_FRACTION * params.t_ssp - phase_time_s, ADJUST_FREEZE_S)
        longest = max(SWING_TIME_MAX_FRACTION * params.t_ssp - phase_time_s, shortest)
        limits = self.limits
        return StepLimits(limits.forward_m, limits.back_m, limits.lateral_min_m,
                          limits.lateral_max_m, limits.swing_speed_m_s, shortest, longest,
                          limits.outward_offset_max_m)

    def recovery_dsp_s(self, params: WalkParams, feet_xy_m: dict[str, np.ndarray],
                       feet_yaw_rad: dict[str, float]) -> float:
        """How long the double support after a moved step lasts: RECOVERY_DSP_S when the
        measured DCM is inside both soles' hull (the CoP can bring it back over the feet
        before the next foot lifts), T_DSP when it is not."""
        inside = inside_feet_m(self.dcm, feet_xy_m, feet_yaw_rad) >= RECOVERY_DCM_INSIDE_M
        return max(params.t_dsp, RECOVERY_DSP_S) if inside else params.t_dsp

    def landed_step(self, spec: PhaseSpec) -> Footstep | None:
        """At the end of a swing: the footstep the foot was sent to if it moved
        (ADJUSTED_STEP_M, ADJUSTED_TIMING_S), else None. A moved step sets
        `replan_pending`."""
        target, footstep = self.step_target, spec.footstep
        if self.retargeted is None or target is None or footstep is None:
            return None
        nominal = footstep.position_world_m
        if (math.hypot(*(target - nominal[:2])) < ADJUSTED_STEP_M
                and abs(self.phase_end_s - spec.duration_s) < ADJUSTED_TIMING_S):
            return None
        self.replan_pending = True
        return Footstep(footstep.side, np.array([target[0], target[1], nominal[2]]),
                        footstep.yaw_rad)

    def capture_regions(self, params: WalkParams, spec: PhaseSpec, phase_time_s: float,
                        support_xy: np.ndarray, stance_centre_m: np.ndarray,
                        stance_yaw_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """(the 0-step region, the 1-step region) now, as counter-clockwise polygons
        (k, 2) in world x, y (module docstring); `support_xy` the corners of the soles
        on the ground. The 1-step region is empty outside single support, and when no
        step within reach and the rest of the swing can capture the robot."""
        zero_step = convex_hull(support_xy) if len(support_xy) else np.zeros((0, 2))
        side = spec.phase.swing_side
        if side is None or not math.isfinite(self.omega) or not len(support_xy):
            return zero_step, np.zeros((0, 2))
        limits = self.step_limits(params, phase_time_s)
        t_lo = max(limits.time_left_min_s, 0.0)
        t_hi = max(self.phase_end_s - phase_time_s, t_lo)
        if params.step_adjustment == "dcm":
            t_hi = max(limits.time_left_max_s, t_lo)
        growth = np.exp(self.omega * np.linspace(t_lo, t_hi, REGION_TIME_SAMPLES))
        r = zero_step
        # xi(T) = r + (xi - r) e^(omega T) for every CoP corner r and step time T.
        landing = (r[None, :, :] + (self.dcm[None, None, :] - r[None, :, :])
                   * growth[:, None, None]).reshape(-1, 2)
        c, s = math.cos(stance_yaw_rad), math.sin(stance_yaw_rad)
        sole = foot_rectangle(np.zeros(2), stance_yaw_rad)  # the new foot, stance heading
        feet = convex_hull((landing[:, None, :] + sole[None, :, :]).reshape(-1, 2))
        # The reach box (the QP's), in the stance foot's frame.
        sign = 1.0 if side == "left" else -1.0
        lateral = sorted((sign * limits.lateral_min_m, sign * limits.lateral_max_m))
        box = np.array([[-limits.back_m, lateral[0]], [limits.forward_m, lateral[0]],
                        [limits.forward_m, lateral[1]], [-limits.back_m, lateral[1]]])
        box_world = np.asarray(stance_centre_m, float)[:2] + box @ np.array([[c, s], [-s, c]])
        return zero_step, clip_convex(feet, box_world)


def foot_rectangle(centre_m: np.ndarray, yaw_rad: float) -> np.ndarray:
    """A sole's corners on the ground (4, 2), counter-clockwise, from its centre and
    heading."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    half = np.array([[FOOT_HALF_LENGTH_M, FOOT_HALF_WIDTH_M],
                     [-FOOT_HALF_LENGTH_M, FOOT_HALF_WIDTH_M],
                     [-FOOT_HALF_LENGTH_M, -FOOT_HALF_WIDTH_M],
                     [FOOT_HALF_LENGTH_M, -FOOT_HALF_WIDTH_M]])
    return np.asarray(centre_m, float)[:2] + half @ np.array([[c, s], [-s, c]])


def inside_feet_m(point: np.ndarray, feet_xy_m: dict[str, np.ndarray],
                  feet_yaw_rad: dict[str, float]) -> float:
    """How far `point` (x, y) is inside the hull of the soles at `feet_xy_m` (their
    centres) heading `feet_yaw_rad`, by side: negative outside, -inf with no foot [m]."""
    if not feet_xy_m:
        return -math.inf
    return inside_distance(point, convex_hull(np.vstack(
        [foot_rectangle(feet_xy_m[s], feet_yaw_rad[s]) for s in sorted(feet_xy_m)])))


def inside_distance(point: np.ndarray, polygon: np.ndarray) -> float:
    """How far `point` (x, y) is inside the convex, counter-clockwise `polygon` (k, 2):
    its distance to the nearest edge's line, negative outside [m]."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)  # inward for CCW
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return float(((np.asarray(point, float)[:2] - polygon) * normals).sum(axis=1).min())


def clip_convex(polygon: np.ndarray, window: np.ndarray) -> np.ndarray:
    """The part of the polygon (k, 2) inside the convex, counter-clockwise `window`
    (Sutherland-Hodgman), (m, 2), empty when they do not overlap."""
    out = [np.asarray(p, float) for p in polygon]
    n = len(window)
    for i in range(n):
        a, b = window[i], window[(i + 1) % n]
        edge = b - a

        def inside(p: np.ndarray, a: np.ndarray = a, edge: np.ndarray = edge) -> float:
            return edge[0] * (p[1] - a[1]) - edge[1] * (p[0] - a[0])

        points, out = out, []
        for j, current in enumerate(points):
            previous = points[j - 1]
            fc, fp = inside(current), inside(previous)
            if fc >= 0:
                if fp < 0:
                    out.append(previous + (current - previous) * (fp / (fp - fc)))
                out.append(current)
            elif fp >= 0:
                out.append(previous + (current - previous) * (fp / (fp - fc)))
        if not out:
            return np.zeros((0, 2))
    return np.array(out)
