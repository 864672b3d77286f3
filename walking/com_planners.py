"""CoM planners: where the CoM should be at every instant of a walk.

A planner is asked for the CoM trajectory of each FSM phase when the phase starts
(`CoMPlanner.phase_plan`), given what it needs to know then (`PlanContext`: the schedule,
the CoM and feet now, the last phase's plan). Two planners ship, and a student can write
a third (subclass `CoMPlanner`, pass it as `Walker(params, com_planner=...)`):

- `HermitePlanner`, the method's: a rest-to-rest cubic Hermite per phase. In a DSP the CoM
  goes from where it is to above the next support foot (moved `offset` toward the walking
  line); in an SSP it holds. It ignores the pendulum: moving the CoM by d in a DSP of T
  peaks at 6 d / T^2, a ZMP offset of a h / g far outside the feet at short T.
- `ZMPPreviewPlanner`: Kajita et al.'s (2003) preview control on the cart-table model (the
  linear inverted pendulum). Per horizontal axis the state is x = (c, c', c'') and the input
  the jerk u, sampled every PREVIEW_DT_S:
      x[k+1] = A x[k] + B u[k],  A = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]],
                                 B = [dt^3/6, dt^2/2, dt],
      zmp[k] = C x[k],           C = [1, 0, -h/g]   (h the CoM height, g gravity).
  The jerk minimises sum_k Qe (zmp[k] - zmp_ref[k])^2 + R u[k]^2 over an infinite horizon
  with the reference known `preview_horizon` ahead (N samples) and taken to hold
  beyond. With P the discrete Riccati solution for (A, B, C^T Qe C, R),
  K = (R + B^T P B)^-1 B^T P A and Ac = A - B K:
      u[k] = -K x[k] + sum_{j=1..N} f_j zmp_ref[k+j],
      f_j = (R + B^T P B)^-1 B^T (Ac^T)^(j-1) C^T Qe  (f_N also takes all j > N).
  The ZMP reference sits on the stance foot in single support (`zmp_forward_offset` ahead
  of its centre) and moves linearly from foot to foot in double support; at the start and
  the end of the walk it is between the feet. Because the planned CoM satisfies the
  pendulum, its ZMP c - h c'' / g follows that reference: inside the feet.
  With `zmp_travel` = d > 0 the reference rolls from heel to toe in single support
  instead: from offset - d / 2 to offset + d / 2 along the stance sole, linearly in
  time, and double support carries it from the toe of one foot to the heel of the next.
  The swing leg's own inertia, which the pendulum does not see, calls for it: swung
  forward, the leg pushes the whole-body ZMP toward the toe at lift-off and, braked
  before touchdown, toward the heel (walking.feasibility computes that ZMP with the
  legs' inertia); a reference rolling against that push keeps it on the sole and the
  stance ankle within its torque. The pendulum's own ZMP then starts each single support
  a few millimetres past the heel (8 mm on `brisk`), where the leg's push brings the
  whole-body one back onto the sole. The walk's last single support, the short step that
  brings the feet together, does not roll (rolling, its pendulum ZMP would also start 8
  mm past the heel; still, it stays 8 mm inside).
  Within a PREVIEW_DT_S interval the jerk is constant, so the plan is exact at every 1 ms
  control tick, not interpolated.

Each phase's plan is a `CoMTrajectory`: position, velocity and acceleration at any time of
the phase, and held at its end beyond it (a swing that waits for touchdown).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from walking.errors import ParameterError
from walking.footsteps import lateral_sign, left_normal
from walking.fsm import Phase, PhaseSpec
from walking.jit import compiled
from walking.params import COM_PLANNERS, GRAVITY_M_S2, WalkParams
from walking.references import Reference, Trajectory
from walking.splines import CubicHermite, hermite_samples

PREVIEW_DT_S = 0.005  # the preview controller's sample period [s] (Kajita et al. used 5 ms)
PREVIEW_ZMP_WEIGHT = 1.0  # Qe
PREVIEW_JERK_WEIGHT = 1e-6  # R [1/(m/s^3)^2, relative to Qe]
RICCATI_TOLERANCE = 1e-12  # relative change of P at which the Riccati iteration stops
RICCATI_MAX_ITERATIONS = 100_000
# How long past its nominal end a phase's plan reaches (a swing may wait for touchdown up
# to walking.outcome.TOUCHDOWN_WAIT_MAX_S); beyond it the plan holds.
PLAN_OVERRUN_S = 0.2
# The final stand's plan: long enough for the pendulum to come to rest [s].
FINAL_STAND_PLAN_S = 2.0
# Drawn preview (the "ghost"): this far ahead of the phase start [s].
GHOST_AHEAD_S = 1.5


# A phase's CoM plan (world frame, SI): any walking.references.Trajectory, whose
# duration_s and evaluate(t) are all the walker needs.
CoMTrajectory = Trajectory


@dataclass(frozen=True)
class PlanContext:
    """What a planner knows when a phase starts.

    `previous` is the plan this planner returned for the last phase. A planner that wraps
    another and changes its plan (shifts it, say) must show the inner one its own last
    plan and the CoM as if unchanged, or the inner planner, which starts from them,
    applies the change again at every phase (the README's `Lowered` does so).
    """

    params: WalkParams
    schedule: tuple[PhaseSpec, ...]
    index: int  # the phase starting now
    com_world_m: np.ndarray  # the CoM now (DART's in the walker; the plan's in feasibility)
    com_velocity_m_s: np.ndarray  # its velocity, likewise
    feet_world_m: dict[str, np.ndarray]  # each foot's centre now
    feet_yaw_rad: dict[str, float]  # each foot's heading now
    previous: CoMTrajectory | None  # the last phase's plan (None at the walk's start)
    previous_elapsed_s: float  # how long the last phase actually lasted

    @property
    def spec(self) -> PhaseSpec:
        return self.schedule[self.index]


class CoMPlanner:
    """The interface: a CoM trajectory for each phase as it starts."""

    name = "planner"

    def phase_plan(self, ctx: PlanContext) -> CoMTrajectory:
        raise NotImplementedError

    def ghost(self) -> tuple[np.ndarray, np.ndarray]:
        """What the planner last predicted, for drawing: (CoM positions (n, 3), ZMP
        reference (n, 3)) from the last phase start on; empty when it predicts nothing
        beyond the phase."""
        return np.zeros((0, 3)), np.zeros((0, 3))


def _hold_state(previous: CoMTrajectory | None, elapsed_s: float, com_now: np.ndarray
                ) -> Reference:
    if previous is None:
        return Reference(np.asarray(com_now, float).copy(), np.zeros(3), np.zeros(3))
    return previous.evaluate(elapsed_s)


# ---------------------------------------------------------------------------- Hermite
class HermiteCoM(Trajectory):
    """A CubicHermite as a CoMTrajectory."""

    def __init__(self, spline: CubicHermite) -> None:
        self.spline = spline

    @property
    def duration_s(self) -> float:
        return self.spline.duration_s

    def evaluate(self, t: float) -> Reference:
        """The spline at t; beyond its end it holds, at rest (as its samples do)."""
        return Reference(*self.spline.evaluate(t))

    def positions(self, ts: np.ndarray) -> np.ndarray:
        return self.spline.positions(ts)

    def samples(self, dt_s: float) -> np.ndarray:
        n = int(round(self.spline.duration_s / dt_s)) + 1
        return hermite_samples(self.spline.control, self.spline.duration_s,
                                       dt_s * np.arange(n))


def com_target(support_side: str, support_foot_centre_world_m: np.ndarray,
               support_yaw_rad: float, offset_m: float, com_height_m: float) -> np.ndarray:
    """Where the method puts the CoM when `support_side` carries the robot: above the
    support foot's centre, moved `offset_m` toward the walking line (across the foot, to
    its inner side), at `com_height_m`."""
    target = np.array(support_foot_centre_world_m, dtype=float).copy()
    target -= lateral_sign(support_side) * offset_m * left_normal(support_yaw_rad)
    target[2] = com_height_m
    return target


class HermitePlanner(CoMPlanner):
    """The method's CoM plan (module docstring)."""

    name = "hermite"

    def phase_plan(self, ctx: PlanContext) -> CoMTrajectory:
        p = ctx.params
        spec = ctx.spec
        zero = np.zeros(3)
        if spec.phase is Phase.DSP:
            feet = ctx.feet_world_m
            if spec.support_side is not None:
                target = com_target(spec.support_side, feet[spec.support_side],
                                    ctx.feet_yaw_rad[spec.support_side], p.offset,
                                    p.com_height)
            else:
                mid = (feet["left"] + feet["right"]) / 2
                target = np.array([mid[0], mid[1], p.com_height])
            start = np.asarray(ctx.com_world_m, float)
            return HermiteCoM(CubicHermite(start, zero, target, zero, spec.duration_s))
        # SSP and STAND hold where the last phase's plan ended (the CoM now at the start).
        if ctx.previous is None:
            hold = np.asarray(ctx.com_world_m, float).copy()
        else:
            hold = ctx.previous.evaluate(ctx.previous.duration_s).position
        duration = spec.duration_s if math.isfinite(spec.duration_s) else 1.0
        return HermiteCoM(CubicHermite(hold, zero, hold, zero, duration))


# ---------------------------------------------------------------------------- preview
@dataclass(frozen=True)
class PreviewGains:
    """The preview controller's gains (module docstring) for one CoM height and horizon."""

    A: np.ndarray  # (3, 3)
    B: np.ndarray  # (3,)
    C: np.ndarray  # (3,)
    K: np.ndarray  # (3,) state feedback
    preview: np.ndarray  # (N,) f_1 .. f_N


def cart_table(dt_s: float, com_height_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A, B, C of the cart-table model (module docstring)."""
    A = np.array([[1.0, dt_s, dt_s ** 2 / 2], [0.0, 1.0, dt_s], [0.0, 0.0, 1.0]])
    B = np.array([dt_s ** 3 / 6, dt_s ** 2 / 2, dt_s])
    C = np.array([1.0, 0.0, -com_height_m / GRAVITY_M_S2])
    return A, B, C


_GAINS: dict[tuple[float, float, int], PreviewGains] = {}


def preview_gains(com_height_m: float, horizon_s: float, dt_s: float = PREVIEW_DT_S
                  ) -> PreviewGains:
    """The gains for CoM height h and a preview of `horizon_s` (cached)."""
    if not horizon_s > 0:
        raise ParameterError(f"preview horizon {horizon_s!r} s must be > 0")
    n = max(1, int(round(horizon_s / dt_s)))
    key = (com_height_m, dt_s, n)
    if key in _GAINS:
        return _GAINS[key]
    A, B, C = cart_table(dt_s, com_height_m)
    Q = PREVIEW_ZMP_WEIGHT * np.outer(C, C)
    R = PREVIEW_JERK_WEIGHT
    P = Q.copy()
    for _ in range(RICCATI_MAX_ITERATIONS):
        PB = P @ B
        P_next = A.T @ P @ A - np.outer(A.T @ PB, PB @ A) / (R + B @ PB) + Q
        if np.abs(P_next - P).max() <= RICCATI_TOLERANCE * np.abs(P_next).max():
            P = P_next
            break
        P = P_next
    else:
        raise ParameterError("the preview controller's Riccati iteration did not converge")
    gain = 1.0 / (R + B @ P @ B)
    K = gain * (B @ P @ A)
    Ac_T = (A - np.outer(B, K)).T
    f = np.empty(n)
    column = PREVIEW_ZMP_WEIGHT * C  # (Ac^T)^(j-1) C^T Qe
    for j in range(n):
        f[j] = gain * (B @ column)
        column = Ac_T @ column
    # The reference is taken to hold its last previewed value beyond the horizon: the
    # gains of all later samples, sum_{j>N} = gain B^T (Ac^T)^N (I - Ac^T)^-1 C^T Qe, go to
    # the last one. Without this the truncated sum falls short of K[0] and the plan stops
    # short of a still reference by that fraction of its distance from the origin.
    f[-1] += gain * (B @ np.linalg.solve(np.eye(3) - Ac_T, column))
    gains = PreviewGains(A, B, C, K, f)
    _GAINS[key] = gains
    return gains


def zmp_reference(ctx: PlanContext, dt_s: float, length_s: float) -> np.ndarray:
    """The ZMP reference from the phase starting now, sampled every dt_s for length_s
    ((n, 2), world x y; module docstring). Phases beyond the schedule hold its last point.
    """
    p = ctx.params
    feet = {s: np.asarray(v, float)[:2].copy() for s, v in ctx.feet_world_m.items()}
    yaw = dict(ctx.feet_yaw_rad)

    schedule = ctx.schedule
    swings = [j for j, spec in enumerate(schedule) if spec.phase.swing_side is not None]
    last_swing = swings[-1] if swings else -1

    def travel(j: int) -> float:
        """How far the reference rolls in the single support at schedule index j: not in
        the walk's last one (module docstring)."""
        return p.zmp_travel if j != last_swing else 0.0

    def ahead_of(side: str) -> np.ndarray:
        return np.array([math.cos(yaw[side]), math.sin(yaw[side])])

    def on_foot(side: str, along_m: float = 0.0) -> np.ndarray:
        """The reference on a foot, along_m ahead of zmp_forward_offset."""
        return feet[side] + (p.zmp_forward_offset + along_m) * ahead_of(side)

    def between() -> np.ndarray:
        return (on_foot("left") + on_foot("right")) / 2

    def end_of(j: int) -> np.ndarray:
        spec = schedule[j]
        if spec.phase is Phase.STAND:
            return between()
        if spec.support_side is not None:  # the heel of the next single support's foot
            return on_foot(spec.support_side, -travel(j + 1) / 2)
        return between()

    i = ctx.index
    # Where the reference is as this phase starts: where the last phase left it.
    if i > 0 and schedule[i - 1].phase.swing_side is None:
        start = end_of(i - 1)
    elif i > 0:  # the toe of the last single support's foot
        start = on_foot(schedule[i - 1].support_side or "left", travel(i - 1) / 2)
    else:
        start = between()
    n_total = int(math.ceil(length_s / dt_s)) + 1
    out = np.empty((n_total, 2))
    k = 0
    while k < n_total:
        spec = schedule[i] if i < len(schedule) else None
        if spec is None or not math.isfinite(spec.duration_s):
            out[k:] = between()
            break
        n = max(1, int(round(spec.duration_s / dt_s)))
        m = min(n, n_total - k)
        if spec.phase is Phase.DSP:
            end = end_of(i)
            s = np.arange(m) / n  # the end is the next phase's first sample
            out[k:k + m] = start + s[:, None] * (end - start)
            start = end
        elif spec.phase.swing_side is not None:
            stance, roll = spec.support_side or "left", travel(i)
            s = np.arange(m) / n  # heel to toe (a still point when it does not roll)
            out[k:k + m] = on_foot(stance, -roll / 2) + (s * roll)[:, None] * ahead_of(stance)
            if spec.footstep is not None:  # the swing foot lands on its footstep
                feet[spec.phase.swing_side] = spec.footstep.position_world_m[:2].copy()
                yaw[spec.phase.swing_side] = spec.footstep.yaw_rad
            start = on_foot(stance, roll / 2)
        else:  # the initial stand
            out[k:k + m] = start
        k += m
        i += 1
    return out


class PreviewCoM(Trajectory):
    """A preview-control plan as a CoMTrajectory: the cart-table state at PREVIEW_DT_S
    knots and the constant jerk of each interval."""

    def __init__(self, states: np.ndarray, jerks: np.ndarray, dt_s: float, duration_s: float,
                 height_m: float) -> None:
        """states: (n + 1, 3, 2) rows c, c', c'' per horizontal axis; jerks (n, 2)."""
        self.states = states
        self.jerks = jerks
        self.dt_s = dt_s
        self._duration_s = duration_s
        self.height_m = height_m
        self._end_s = dt_s * len(jerks)

    @property
    def duration_s(self) -> float:
        return self._duration_s

    def _at(self, ts: np.ndarray) -> np.ndarray:
        """(len(ts), 3, 3): rows position, velocity, acceleration (x, y, z) at phase times."""
        ts = np.clip(np.asarray(ts, float), 0.0, self._end_s)
        k = np.minimum((ts / self.dt_s).astype(int), len(self.jerks) - 1)
        tau = ts - k * self.dt_s
        x = self.states[k]  # (n, 3, 2)
        j = self.jerks[k]  # (n, 2)
        out = np.zeros((len(ts), 3, 3))
        tau2 = tau[:, None]
        out[:, 0, :2] = x[:, 0] + x[:, 1] * tau2 + x[:, 2] * tau2 ** 2 / 2 + j * tau2 ** 3 / 6
        out[:, 1, :2] = x[:, 1] + x[:, 2] * tau2 + j * tau2 ** 2 / 2
        out[:, 2, :2] = x[:, 2] + j * tau2
        out[:, 0, 2] = self.height_m
        return out

    def evaluate(self, t: float) -> Reference:
        row = self._at(np.array([t]))[0]
        return Reference(row[0], row[1], row[2])

    def positions(self, ts: np.ndarray) -> np.ndarray:
        return self._at(ts)[:, 0]

    def samples(self, dt_s: float) -> np.ndarray:
        n = int(round(self._end_s / dt_s)) + 1
        return self._at(dt_s * np.arange(n))


class ZMPPreviewPlanner(CoMPlanner):
    """Preview control of the ZMP on the cart-table model (module docstring).

    Each phase start re-plans from the state the last plan reached (so the schedule may
    change: new gait parameters, a walk back, a late touchdown) over the phase and
    PLAN_OVERRUN_S beyond it, with the reference of the phases ahead.
    """

    name = "zmp-preview"

    def __init__(self) -> None:
        self._ghost = (np.zeros((0, 3)), np.zeros((0, 3)))
        self.last_plan: PreviewCoM | None = None  # the plan of the last phase started

    def phase_plan(self, ctx: PlanContext) -> CoMTrajectory:
        p = ctx.params
        h = p.com_height
        gains = preview_gains(h, p.preview_horizon)
        dt = PREVIEW_DT_S
        spec = ctx.spec
        duration = spec.duration_s if math.isfinite(spec.duration_s) else FINAL_STAND_PLAN_S
        plan_s = max(duration + PLAN_OVERRUN_S, GHOST_AHEAD_S)
        n_plan = int(math.ceil(plan_s / dt))
        n_pre = len(gains.preview)
        ref = zmp_reference(ctx, dt, (n_plan + n_pre) * dt)
        start = _hold_state(ctx.previous, ctx.previous_elapsed_s, ctx.com_world_m)
        if p.preview_feedback:  # from where the CoM is, at the speed it has
            start = Reference(ctx.com_world_m, ctx.com_velocity_m_s, start.acceleration)
        x0 = np.array([start.position[:2], start.velocity[:2], start.acceleration[:2]])
        states, jerks = preview_rollout(gains.A, gains.B, gains.K,
                                                gains.preview, ref, x0, n_plan)
        plan = PreviewCoM(states, jerks, dt, duration, h)
        ahead = np.arange(0.0, min(GHOST_AHEAD_S, plan_s), dt * 4)
        zmp_drawn = np.column_stack([ref[(ahead / dt).astype(int)], np.zeros(len(ahead))])
        self._ghost = (plan.positions(ahead), zmp_drawn)
        self.last_plan = plan
        return plan

    def ghost(self) -> tuple[np.ndarray, np.ndarray]:
        return self._ghost


def make_planner(name: str) -> CoMPlanner:
    """A fresh planner by its WalkParams.com_planner name."""
    if name == "hermite":
        return HermitePlanner()
    if name == "zmp-preview":
        return ZMPPreviewPlanner()
    raise ParameterError(f"CoM planner {name!r}: expected one of {list(COM_PLANNERS)}")


# ---------------------------------------------------------------------------- compiled
@compiled
def preview_rollout(A: np.ndarray, B: np.ndarray, K: np.ndarray, preview: np.ndarray,
                    zmp_ref: np.ndarray, x0: np.ndarray, n: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    """n steps of the ZMP preview controller (walking.com_planners) from x0, both
    horizontal axes at once.

    u[k] = -K x[k] + sum_{j=1..N} preview[j-1] zmp_ref[k+j];  x[k+1] = A x[k] + B u[k].

    Args:
        A (3, 3), B (3,), K (3,): the cart-table model and its state feedback.
        preview (N,): the preview gains f_1..f_N.
        zmp_ref (>= n + N + 1, 2): the reference, one row per sample from now.
        x0 (3, 2): rows c, c', c'' of the x and y axes.

    Returns:
        states (n + 1, 3, 2) and jerks (n, 2).
    """
    N = preview.shape[0]
    states = np.empty((n + 1, 3, 2))
    jerks = np.empty((n, 2))
    states[0] = x0
    for k in range(n):
        for axis in range(2):
            w = 0.0
            for j in range(N):
                w += preview[j] * zmp_ref[k + 1 + j, axis]
            x = states[k, :, axis]
            u = w - (K[0] * x[0] + K[1] * x[1] + K[2] * x[2])
            jerks[k, axis] = u
            for r in range(3):
                states[k + 1, r, axis] = (A[r, 0] * x[0] + A[r, 1] * x[1] + A[r, 2] * x[2]
                                          + B[r] * u)
    return states, jerks
