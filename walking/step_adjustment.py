"""DCM step adjustment: where (and how soon) the swing foot must land to catch the robot.

The divergent component of motion (DCM, the instantaneous capture point) of the linear
inverted pendulum of height h is

    xi = c + c' / omega,        omega = sqrt(g / h),

(c the CoM's horizontal position) and it runs away from the centre of pressure p:

    xi' = omega (xi - p).

With p held at a point p_s of the stance foot for the time T left in the swing, the DCM at
touchdown is

    xi(T) = (xi_now - p_s) tau + p_s,        tau = e^(omega T).             (1)

At touchdown the new foot u carries the robot, and what the next steps need is the DCM
offset b = xi(T) - u (Khadiv et al., "Walking control based on step timing adaptation",
IEEE T-RO 2020): a steady walk has a fixed one, b_nom (`steady_dcm_offset`), and a foot
placed so that b = b_nom leaves the walk after it as if nothing had happened. The step
adjustment is the small QP over z = (u_x, u_y, tau, b_x, b_y) (world x, y):

    min  w_u |u - u_nom|^2 + w_tau (tau - tau_nom)^2 + w_b |b - b_nom|^2
    s.t. u + b - (xi_now - p_s) tau = p_s                         (1), two equalities
         lo <= R_s^T (u - s) <= hi                                reach box (below)
         |R_s^T (u - u_now)| <= v_max T_now  (per axis)           the foot can get there
         e^(omega T_min) <= tau <= e^(omega T_max)                 timing bounds
         sigma R_s^T b <= b_out                                    capture (below)

with u_nom the plan's footstep, tau_nom = e^(omega T_nom) its time left, s the stance
foot's centre and R_s its heading's rotation; the box is in the stance foot's frame
(x forward, y to the left): from REACH_BACK_M behind to REACH_FORWARD_M ahead, and
sideways, toward the swing foot's side, from LATERAL_MIN_M (the sole's width plus a
clearance: the swing foot never crosses the stance foot's line nor touches it) to
LATERAL_MAX_M (the leg's reach). u_now and T_now are where and when the foot is headed
now. The weights (w_b >> w_u, w_tau) make the foot move first to keep the DCM offset of a
steady walk, and change the timing when the foot meets its box: a step that cannot go far
enough is taken sooner (tau smaller), since the DCM runs further the longer the swing
lasts.

The capture row keeps the DCM at touchdown from landing beyond the new foot's outer edge
(sigma = +1 for a left swing: its outer side is its left): a DCM out there can be caught
only by the other foot stepping across the new one, which the reach box forbids, so no
later step catches it (a 10 N s push toward the stance side of `fast` fell so: the first
step went as far inward as it may, the second kept its planned time, its foot met the box
and the DCM landed 2 cm beyond it). b_out is the sole's half width less CAPTURE_MARGIN_M;
the QP meets it by taking the step sooner. When nothing within the bounds meets it (a DCM
that no step within the leg's reach can catch), the row is dropped and the QP is solved
again, to land as near as it can.

Without inequalities active the solution is closed form: with d = xi_now - p_s and
r = p_s - (u_nom + b_nom - d tau_nom), the Lagrange conditions give

    (a I + d d^T / w_tau) lam = r,   a = 1 / w_u + 1 / w_b,
    u = u_nom + lam / w_u,  b = b_nom + lam / w_b,  tau = tau_nom - d . lam / w_tau

(`unconstrained_solution`, which the tests compare with the QP).

The interface is plain numbers and arrays (`StepAdjuster.solve`); the walker decides when
to call it, which p_s and b_nom to give it and what to do with the answer
(walking.balance: Balance).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import proxsuite

from walking import model as M
from walking.errors import WalkingError
from walking.jit import compiled

# --- the reachable region, in the stance foot's frame (x forward, y toward the swing side)
REACH_FORWARD_M = 0.25  # farthest forward of the stance foot's centre [m]
REACH_BACK_M = 0.25  # farthest behind it [m]
# Least sideways distance between the feet's centres: the sole's width (0.061 m) plus a
# 0.019 m clearance, so the swing foot never crosses the stance foot's line or touches it.
LATERAL_MIN_M = 0.08
LATERAL_MAX_M = 0.35  # the leg's sideways reach [m]
SWING_SPEED_MAX_M_S = 2.0  # the swing foot's target moves at most this far per second left
# The capture row (module docstring): the DCM at touchdown stays this far inside the new
# foot's outer edge [m], the sole's half width less it.
CAPTURE_MARGIN_M = 0.01
CAPTURE_OUTWARD_MAX_M = M.FOOT_HALF_WIDTH_M - CAPTURE_MARGIN_M
CAPTURE_TOLERANCE_M = 1e-6  # an answer beyond the row by more did not meet it
# --- the QP's weights (unitless; m and tau are both of order 0.1-1)
# w_tau = 0.1 (research-dcm's) shortened the swing of a 10 N s push from the left on
# `fast` instead of moving the foot out, the foot landed short and the walk fell; at 1.0
# that push walks (fast --distance 1, 10 N s at 0.925 s: 0, 45, 90, 135, 180 deg walked,
# 270 fell, at both weights but 90).
W_STEP = 1.0
W_TIMING = 1.0
W_OFFSET = 100.0
QP_MAX_ITERATIONS = 200
QP_EPS_ABS = 1e-9
N_VARIABLES = 5  # u_x, u_y, tau, b_x, b_y
QP_BIG = 1e20  # proxsuite's "no bound"
SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED


class StepAdjustmentError(WalkingError):
    """The step-adjustment QP gave no usable answer (status in the message)."""


@dataclass(frozen=True)
class StepLimits:
    """Bounds of the adjustment (module docstring), distances in the stance foot's frame
    [m], times [s] counted from now."""

    forward_m: float = REACH_FORWARD_M
    back_m: float = REACH_BACK_M
    lateral_min_m: float = LATERAL_MIN_M
    lateral_max_m: float = LATERAL_MAX_M
    swing_speed_m_s: float = SWING_SPEED_MAX_M_S
    time_left_min_s: float = 0.0  # the timing bounds on T, the time left in the swing
    time_left_max_s: float = math.inf
    # b_out, the capture row's bound on the DCM offset's outward part (inf: no row)
    outward_offset_max_m: float = CAPTURE_OUTWARD_MAX_M


@dataclass(frozen=True)
class StepAdjustment:
    """The QP's answer: where the swing foot lands (world x, y), how much later than now
    (T, with tau = e^(omega T)), the DCM offset at touchdown it predicts, and the cost of
    finding it."""

    step_world_m: np.ndarray  # (2,)
    time_left_s: float
    tau: float
    dcm_offset_m: np.ndarray  # (2,) b = xi(T) - u
    solve_us: float
    iterations: int
    captured: bool  # the capture row held (False: no step within the bounds meets it)


@compiled
def dcm_into(com_m: np.ndarray, com_velocity_m_s: np.ndarray, omega_1_s: float,
             out: np.ndarray) -> None:
    """xi = c + c' / omega, horizontal, into `out` (2,): the DCM's one definition (the
    walker computes it every tick, walking.balance)."""
    out[0] = com_m[0] + com_velocity_m_s[0] / omega_1_s
    out[1] = com_m[1] + com_velocity_m_s[1] / omega_1_s


def dcm(com_m: np.ndarray, com_velocity_m_s: np.ndarray, omega_1_s: float) -> np.ndarray:
    """xi = c + c' / omega (horizontal, (2,); dcm_into)."""
    out = np.zeros(2)
    dcm_into(np.asarray(com_m, float), np.asarray(com_velocity_m_s, float), omega_1_s, out)
    return out


def steady_dcm_offset(step_length_m: float, step_width_m: float, t_ssp_s: float,
                      t_dsp_s: float, omega_1_s: float, swing_side: str, yaw_rad: float,
                      cop_forward_m: float = 0.0) -> np.ndarray:
    """The DCM offset b at touchdown of a steady LIP walk: steps of length L and width W,
    the CoP at each footstep's point (`cop_forward_m` ahead of its centre), moving
    linearly from the old foot to the new one over each double support T_d that follows
    a touchdown, then held on the new foot for the single support T_s. With
    E_d = e^(omega T_d), E_s = e^(omega T_s), and the DCM under a CoP a + v t,
    xi(t) = a + v t + v / omega + (xi_0 - a - v / omega) e^(omega t), the periodic walk has

        b_forward = L [E_s E_d - 1 + E_s (1 - E_d) / (omega T_d)] / (1 - E_s E_d)
        b_lateral = -sigma W [1 + E_s E_d + E_s (1 - E_d) / (omega T_d)] / (1 + E_s E_d)

    (sigma = +1 for a left footstep: the DCM lands inward of it), relative to the CoP
    point; as T_d -> 0 they are Khadiv et al.'s L / (E_s - 1) and -sigma W / (1 + E_s).
    Returned relative to the footstep's centre, in world x, y (2,)."""
    e_s = math.exp(omega_1_s * t_ssp_s)
    e_d = math.exp(omega_1_s * t_dsp_s)
    # (1 - E_d) / (omega T_d), -1 in the limit T_d -> 0.
    ramp = (1.0 - e_d) / (omega_1_s * t_dsp_s) if t_dsp_s > 1e-9 else -1.0
    forward = step_length_m * (e_s * e_d - 1.0 + e_s * ramp) / (1.0 - e_s * e_d)
    sigma = 1.0 if swing_side == "left" else -1.0
    lateral = -sigma * step_width_m * (1.0 + e_s * e_d + e_s * ramp) / (1.0 + e_s * e_d)
    forward += cop_forward_m
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([c * forward - s * lateral, s * forward + c * lateral])


def clip_to_foot(point_m: np.ndarray, centre_m: np.ndarray, yaw_rad: float,
                 half_length_m: float, half_width_m: float) -> np.ndarray:
    """The point of a foot's rectangle (centre, heading, half sizes) nearest `point_m`
    (x, y), (2,)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    d = np.asarray(point_m, float)[:2] - np.asarray(centre_m, float)[:2]
    forward = min(max(c * d[0] + s * d[1], -half_length_m), half_length_m)
    lateral = min(max(-s * d[0] + c * d[1], -half_width_m), half_width_m)
    return np.asarray(centre_m, float)[:2] + np.array([c * forward - s * lateral,
                                                       s * forward + c * lateral])


def unconstrained_solution(dcm_m: np.ndarray, cop_m: np.ndarray, step_nominal_m: np.ndarray,
                           tau_nominal: float, offset_nominal_m: np.ndarray,
                           weights: tuple[float, float, float] = (W_STEP, W_TIMING, W_OFFSET)
                           ) -> tuple[np.ndarray, float, np.ndarray]:
    """(u, tau, b) of the QP without its inequalities (module docstring)."""
    w_u, w_t, w_b = weights
    p = np.asarray(cop_m, float)[:2]
    d = np.asarray(dcm_m, float)[:2] - p
    u0 = np.asarray(step_nominal_m, float)[:2]
    b0 = np.asarray(offset_nominal_m, float)[:2]
    r = p - (u0 + b0 - d * tau_nominal)
    a = 1.0 / w_u + 1.0 / w_b
    lam = np.linalg.solve(a * np.eye(2) + np.outer(d, d) / w_t, r)
    return u0 + lam / w_u, float(tau_nominal - d @ lam / w_t), b0 + lam / w_b


class StepAdjuster:
    """The step-adjustment QP (module docstring), solved cold by a fresh proxsuite solver
    each time: its answer depends on that solve's data only (the QP is strictly convex, so
    a warm start would change nothing but iterations), and a checkpoint of the walk needs
    none of the solver's state (walking.checkpoint). Five unknowns: a new solver costs
    microseconds, once per walking.balance.ADJUST_EVERY_TICKS ticks while the adjustment
    is engaged."""

    def __init__(self, weights: tuple[float, float, float] = (W_STEP, W_TIMING, W_OFFSET)
                 ) -> None:
        self.weights = weights
        w_u, w_t, w_b = weights
        self._H = 2.0 * np.diag([w_u, w_u, w_t, w_b, w_b])
        self._g = np.zeros(N_VARIABLES)
        self._A = np.zeros((2, N_VARIABLES))
        self._A[0, 0] = self._A[1, 1] = self._A[0, 3] = self._A[1, 4] = 1.0
        self._b = np.zeros(2)
        self._C = np.zeros((4, N_VARIABLES))
        self._C[2, 2] = 1.0
        self._l = np.zeros(4)
        self._u = np.zeros(4)

    def solve(self, dcm_m: np.ndarray, omega_1_s: float, cop_m: np.ndarray,
              stance_centre_m: np.ndarray, stance_yaw_rad: float, swing_side: str,
              step_nominal_m: np.ndarray, offset_nominal_m: np.ndarray,
              time_left_nominal_s: float, step_now_m: np.ndarray, time_left_now_s: float,
              limits: StepLimits) -> StepAdjustment:
        """The adjusted footstep and time left.

        Args:
            dcm_m: the measured DCM xi_now (world x, y) [m].
            omega_1_s: the pendulum's omega = sqrt(g / h) [1/s].
            cop_m: p_s, where the centre of pressure is taken to stay until touchdown [m].
            stance_centre_m, stance_yaw_rad: the stance foot's centre (x, y) and heading.
            swing_side: "left" or "right", the foot that swings (sets the lateral sign).
            step_nominal_m: u_nom, the plan's footstep (x, y) [m].
            offset_nominal_m: b_nom (e.g. steady_dcm_offset) [m].
            time_left_nominal_s: the plan's time left in the swing (tau_nom) [s].
            step_now_m: where the swing foot is headed now (the last answer; the swing
                speed bound is around it) [m].
            time_left_now_s: the time left in the swing as it is now targeted [s].
            limits: the reach box and the timing bounds.

        Raises:
            StepAdjustmentError: the QP did not solve, or its answer is not finite.
        """
        w = omega_1_s
        p = np.asarray(cop_m, float)[:2]
        d = np.asarray(dcm_m, float)[:2] - p
        u0 = np.asarray(step_nominal_m, float)[:2]
        b0 = np.asarray(offset_nominal_m, float)[:2]
        tau0 = math.exp(w * time_left_nominal_s)
        w_u, w_t, w_b = self.weights
        g = self._g
        g[0:2] = -2.0 * w_u * u0
        g[2] = -2.0 * w_t * tau0
        g[3:5] = -2.0 * w_b * b0
        A = self._A
        A[0, 2], A[1, 2] = -d[0], -d[1]
        self._b[:] = p
        # The reach box and the swing-speed box, both along the stance foot's axes.
        c, s = math.cos(stance_yaw_rad), math.sin(stance_yaw_rad)
        C = self._C
        C[0, 0:2] = (c, s)  # forward
        C[1, 0:2] = (-s, c)  # left
        centre = np.asarray(stance_centre_m, float)[:2]
        forward0 = c * centre[0] + s * centre[1]
        left0 = -s * centre[0] + c * centre[1]
        sign = 1.0 if swing_side == "left" else -1.0
        lat_lo, lat_hi = ((limits.lateral_min_m, limits.lateral_max_m) if sign > 0
                          else (-limits.lateral_max_m, -limits.lateral_min_m))
        now = np.asarray(step_now_m, float)[:2]
        now_f = c * now[0] + s * now[1]
        now_l = -s * now[0] + c * now[1]
        reach = limits.swing_speed_m_s * max(time_left_now_s, 0.0)
        lo = np.array([max(forward0 - limits.back_m, now_f - reach),
                       max(left0 + lat_lo, now_l - reach)])
        hi = np.array([min(forward0 + limits.forward_m, now_f + reach),
                       min(left0 + lat_hi, now_l + reach)])
        hi = np.maximum(lo, hi)  # a target outside the box is let back in from there
        t_lo = max(limits.time_left_min_s, 0.0)
        t_hi = max(limits.time_left_max_s, t_lo)
        self._l[0:2], self._u[0:2] = lo, hi
        self._l[2] = math.exp(w * t_lo)
        self._u[2] = math.exp(w * t_hi) if w * t_hi < 40.0 else QP_BIG
        # The capture row: sigma (the offset's part to the stance foot's left) <= b_out.
        C[3, 3:5] = (-sign * s, sign * c)
        self._l[3] = -QP_BIG
        bounded = math.isfinite(limits.outward_offset_max_m)
        self._u[3] = limits.outward_offset_max_m if bounded else QP_BIG
        start = time.perf_counter()
        x, status, iterations = self._solve_qp(g)
        captured = (bounded and status == SOLVED and bool(np.isfinite(x).all())
                    and float(C[3] @ x) <= self._u[3] + CAPTURE_TOLERANCE_M)
        if bounded and not captured:  # no step within the bounds catches it: land nearest
            self._u[3] = QP_BIG
            x, status, more = self._solve_qp(g)
            iterations += more
        solve_us = (time.perf_counter() - start) * 1e6
        if status != SOLVED or not np.isfinite(x).all():
            raise StepAdjustmentError(f"step adjustment QP: {status.name}, x = {x}")
        tau = float(max(x[2], 1.0))
        return StepAdjustment(x[0:2].copy(), math.log(tau) / w, tau, x[3:5].copy(), solve_us,
                              iterations, captured)

    def _solve_qp(self, g: np.ndarray) -> tuple[np.ndarray, Any, int]:
        """One cold proxsuite solve of the QP as set: (x, status, iterations)."""
        qp = proxsuite.proxqp.dense.QP(N_VARIABLES, 2, len(self._l))
        settings = qp.settings
        settings.max_iter = QP_MAX_ITERATIONS
        settings.eps_abs = QP_EPS_ABS
        settings.verbose = False
        qp.init(self._H, g, self._A, self._b, self._C, self._l, self._u)
        qp.solve()
        return qp.results.x.copy(), qp.results.info.status, int(qp.results.info.iter)
