"""The actuated joints as the controller sees them: their damping and their limits.

Both are physics in the simulation (walking.sim: DART applies the damping and enforces
the position range), and both enter the QP here, in one definition each.

Damping. DART integrates a joint's viscous damping d implicitly, and only in the motion
that the contact impulses do not make (measured on iCub standing, to 1e-11 rad/s^2; the
forms without it miss by 150 rad/s^2 and more):

    (M + dt D) a_free = S u - h - D v,        M (dv - a_free) = J^T f,

with D = diag(0 for the base, d per joint): the damping acts as -d v' with v' the velocity
at the end of the step, but DART's contact solver applies its impulses through M alone.
Multiplied out by (M + dt D) M^-1 this is the QP's dynamics in the usual form,

    M' dv + h' = S u + J'^T f,    M' = M + dt D,  h' = h + D v,  J'^T = J^T + dt D M^-1 J^T,

whose 6 base rows are the undamped ones (D is zero there). `damped_dynamics` computes
(M', h', J'); the QP takes them where it took (M, h, J). With d = 0 they are (M, h, J).

Limits. With DART's semi-implicit Euler step, v' = v + a dt and q' = q + v' dt for a
joint's acceleration a = dv_j. Three bounds on a follow (`acceleration_bounds`):

- velocity: |v'| <= v_max, i.e. (-v_max - v) / dt <= a <= (v_max - v) / dt;
- position, viable: from q' the joint must still be able to stop before its limit while
  braking at no more than a_brake (JOINT_BRAKE_RAD_S2), v'^2 <= 2 a_brake (q_max - q') for
  v' > 0. With q' = q + v' dt this is a quadratic in v' whose root gives
  v' <= -a_brake dt + sqrt((a_brake dt)^2 + 2 a_brake (q_max - q)), and the mirror image at
  q_min. It implies q' <= q_max (the one-step position bound) and asks for a deceleration
  of about a_brake, never more, when the joint is driven into its limit: the form of
  Del Prete's viability constraint for discrete-time acceleration control (RA-L 2018),
  written for DART's integrator.
- A joint found beyond its limit (DART lets it sit a fraction of a milliradian past its
  stop) counts as at the limit: v' may not move it further out.

Both bounds are satisfiable together: the velocity interval and the viable one each
contain v' = 0, so lower <= upper always.
"""

from __future__ import annotations

import numpy as np

from walking.jit import compiled
from walking.model import NV_BASE

# The deceleration a joint may need to stop at its limit [rad/s^2]. Lower is gentler (a
# joint is slowed further from its limit); higher lets it move faster close to it. At 20
# rad/s^2 a joint at 2 rad/s starts braking 0.1 rad from its stop.
JOINT_BRAKE_RAD_S2 = 20.0
# A joint this far beyond its range [rad] counts as a violation in the run's metrics.
JOINT_LIMIT_TOLERANCE_RAD = 1e-3


@compiled
def damped_dynamics(M: np.ndarray, h: np.ndarray, v: np.ndarray, Jc: np.ndarray,
                    damping_nms_rad: float, dt_s: float, M_out: np.ndarray,
                    h_out: np.ndarray, Jc_out: np.ndarray) -> None:
    """The dynamics as DART integrates them with joint damping (the module docstring):
    M' = M + dt D, h' = h + D v and J' = J + dt (D M^-1 J^T)^T into M_out, h_out, Jc_out,
    with D = damping_nms_rad on every actuated joint. Jc: the contact points' stacked
    Jacobian (3k, nv); k may be 0."""
    n = M.shape[0]
    M_out[:, :] = M
    h_out[:] = h
    Jc_out[:, :] = Jc
    if damping_nms_rad == 0.0:
        return
    d = damping_nms_rad
    for i in range(NV_BASE, n):
        M_out[i, i] += dt_s * d
        h_out[i] += d * v[i]
    if Jc.shape[0] > 0:
        G = np.linalg.solve(M, np.ascontiguousarray(Jc.T))  # M^-1 J^T, (nv, 3k)
        for k in range(Jc.shape[0]):
            for i in range(NV_BASE, n):
                Jc_out[k, i] += dt_s * d * G[i, k]


@compiled
def acceleration_bounds(q_a: np.ndarray, v_a: np.ndarray, lower_rad: np.ndarray,
                        upper_rad: np.ndarray, velocity_limit_rad_s: np.ndarray,
                        brake_rad_s2: float, dt_s: float, lower_out: np.ndarray,
                        upper_out: np.ndarray) -> None:
    """Bounds on the actuated joints' accelerations [rad/s^2] that keep each joint inside
    its position range and velocity limit (the module docstring), into lower_out and
    upper_out."""
    b = brake_rad_s2
    bdt = b * dt_s
    for j in range(q_a.shape[0]):
        q, v = q_a[j], v_a[j]
        room_up = max(upper_rad[j] - q, 0.0)
        room_down = max(q - lower_rad[j], 0.0)
        v_up = -bdt + np.sqrt(bdt * bdt + 2.0 * b * room_up)
        v_down = bdt - np.sqrt(bdt * bdt + 2.0 * b * room_down)
        v_max = velocity_limit_rad_s[j]
        upper_out[j] = (min(v_up, v_max) - v) / dt_s
        lower_out[j] = (max(v_down, -v_max) - v) / dt_s


def violation_rad(q_a: np.ndarray, lower_rad: np.ndarray, upper_rad: np.ndarray
                  ) -> np.ndarray:
    """How far each joint is beyond its range [rad] (0 inside), same shape as q_a."""
    return np.maximum(np.maximum(lower_rad - q_a, q_a - upper_rad), 0.0)


# ---------------------------------------------------------------------------- compiled
@compiled
def limit_torques(tau_nm: np.ndarray, limit_nm: np.ndarray, clip: bool,
                  peak_abs_nm: np.ndarray) -> np.ndarray:
    """The torques to apply: clipped to +-limit_nm when `clip`. |tau| as given (the QP's,
    before any clipping) is folded into the running peak `peak_abs_nm` (in place), so a
    controller that asks for more than a joint can give shows in the peak."""
    out = tau_nm.copy()
    for i in range(out.shape[0]):
        peak_abs_nm[i] = max(peak_abs_nm[i], abs(tau_nm[i]))
        if clip:
            out[i] = min(max(out[i], -limit_nm[i]), limit_nm[i])
    return out
