"""Compiled per-tick kernels (numba): the control loop's numeric glue.

The task rows, the walking frames' Jacobians and drifts, the contact Jacobian, the
reduced QP's data and torques, the DART-to-Pinocchio state, spline evaluation, torque
limiting and the log row. At 1 kHz the loop's cost was not arithmetic but the number of
numpy calls: each costs a microsecond or more once the physics step has run in between
(cold caches), and assembling the QP alone took about 25 of them. Each kernel replaces
such a sequence with one call, and is the one definition of its math: its docstring says
what it computes. The tests check them against finite differences of the kinematics
(tests/test_tasks.py), round trips through DART's state (tests/test_kernels.py) and the
QP's full form (walking.qp's eliminate_torques=False: the same problem before the torques
are eliminated).

Compiled on first use, once per machine (a few seconds), and cached next to this file
(numba's `cache=True`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

NV_BASE = 6  # walking.model.NV_BASE (the kernels do not import the model)


@njit(cache=True)
def contact_jacobian(J_feet: np.ndarray, R_feet: np.ndarray, points_local_m: np.ndarray,
                     out: np.ndarray) -> None:
    """Linear Jacobians of the contact points, foot by foot, into `out` (3 k n_feet, nv).

    v_p = v_o + omega x r with r = R p_local (world axes); J_feet are the feet's
    LOCAL_WORLD_ALIGNED Jacobians (n_feet, 6, nv), rows (linear, angular).
    """
    n_feet, nv = J_feet.shape[0], J_feet.shape[2]
    k = points_local_m.shape[0]
    for f in range(n_feet):
        R = R_feet[f]
        for i in range(k):
            p = points_local_m[i]
            rx = R[0, 0] * p[0] + R[0, 1] * p[1] + R[0, 2] * p[2]
            ry = R[1, 0] * p[0] + R[1, 1] * p[1] + R[1, 2] * p[2]
            rz = R[2, 0] * p[0] + R[2, 1] * p[1] + R[2, 2] * p[2]
            row = 3 * (f * k + i)
            for c in range(nv):
                wx, wy, wz = J_feet[f, 3, c], J_feet[f, 4, c], J_feet[f, 5, c]
                out[row, c] = J_feet[f, 0, c] + (wy * rz - wz * ry)
                out[row + 1, c] = J_feet[f, 1, c] + (wz * rx - wx * rz)
                out[row + 2, c] = J_feet[f, 2, c] + (wx * ry - wy * rx)


@njit(cache=True)
def reduced_qp_data(J_tasks: np.ndarray, target: np.ndarray, sqrt_weight: np.ndarray,
                    M: np.ndarray, h: np.ndarray, Jc: np.ndarray, regularization: float,
                    tau_max: np.ndarray, H: np.ndarray, g: np.ndarray, A: np.ndarray,
                    b: np.ndarray, B: np.ndarray, l_tau: np.ndarray, u_tau: np.ndarray
                    ) -> float:
    """Fill the reduced QP (walking.qp: x = [dv, f], u eliminated) in place.

    H = W^T W + r I + r B^T B, g = -W^T t + r B^T h_a with W, t the tasks scaled by
    sqrt(weight) and B = [M_a, -J_a^T] (u = B x + h_a); A = [M_b, -J_b^T], b = -h_b;
    -tau_max - h_a <= B x <= tau_max - h_a. Returns the sum of H, g and b: finite
    exactly when all of them are.
    """
    nv, n, m = M.shape[0], H.shape[0], J_tasks.shape[0]
    na, nf = nv - NV_BASE, n - nv
    r = regularization
    W = np.empty((m, nv))
    t = np.empty(m)
    for i in range(m):
        w = sqrt_weight[i]
        t[i] = target[i] * w
        for c in range(nv):
            W[i, c] = J_tasks[i, c] * w
    for i in range(na):
        for c in range(nv):
            B[i, c] = M[NV_BASE + i, c]
        for k in range(nf):
            B[i, nv + k] = -Jc[k, NV_BASE + i]
    WtW = W.T @ W
    Wtt = W.T @ t
    BtB = B.T @ B
    Bth = B.T @ h[NV_BASE:]
    total = 0.0
    for i in range(n):
        for j in range(n):
            v = WtW[i, j] if i < nv and j < nv else 0.0
            if i == j:
                v += r
            v += r * BtB[i, j]
            H[i, j] = v
            total += v
        gi = -Wtt[i] if i < nv else 0.0
        gi += r * Bth[i]
        g[i] = gi
        total += gi
    for i in range(NV_BASE):
        for c in range(nv):
            A[i, c] = M[i, c]
        for k in range(nf):
            A[i, nv + k] = -Jc[k, i]
        b[i] = -h[i]
        total += b[i]
    for i in range(na):
        l_tau[i] = -tau_max[i] - h[NV_BASE + i]
        u_tau[i] = tau_max[i] - h[NV_BASE + i]
    return total


@njit(cache=True)
def reduced_qp_torques(M: np.ndarray, h: np.ndarray, Jc: np.ndarray, dv: np.ndarray,
                       f: np.ndarray) -> np.ndarray:
    """u = M_a dv + h_a - J_a^T f: the torques of a reduced-QP solution."""
    nv, nf = M.shape[0], f.shape[0]
    tau = np.empty(nv - NV_BASE)
    for i in range(nv - NV_BASE):
        row = NV_BASE + i
        s = h[row]
        for j in range(nv):
            s += M[row, j] * dv[j]
        for k in range(nf):
            s -= Jc[k, row] * f[k]
        tau[i] = s
    return tau


@njit(cache=True)
def qp_subproblem(H: np.ndarray, g: np.ndarray, A: np.ndarray, C: np.ndarray,
                  lower: np.ndarray, upper: np.ndarray, variables: np.ndarray,
                  rows: np.ndarray, H_sub: np.ndarray, g_sub: np.ndarray,
                  A_sub: np.ndarray, C_sub: np.ndarray, lower_sub: np.ndarray,
                  upper_sub: np.ndarray) -> None:
    """The QP restricted to some variables (the others held at 0) and some inequality
    rows: H[v, v], g[v], A[:, v], C[r, v], l[r], u[r] into the *_sub buffers."""
    nv, nr = variables.shape[0], rows.shape[0]
    for i in range(nv):
        vi = variables[i]
        g_sub[i] = g[vi]
        for j in range(nv):
            H_sub[i, j] = H[vi, variables[j]]
    for e in range(A.shape[0]):
        for j in range(nv):
            A_sub[e, j] = A[e, variables[j]]
    for i in range(nr):
        ri = rows[i]
        lower_sub[i] = lower[ri]
        upper_sub[i] = upper[ri]
        for j in range(nv):
            C_sub[i, j] = C[ri, variables[j]]


@njit(cache=True)
def expand_solution(x_sub: np.ndarray, variables: np.ndarray, x: np.ndarray) -> float:
    """A subproblem's solution into the whole QP's x (the left-out forces 0). Returns the
    sum of x (finite exactly when x is)."""
    x[:] = 0.0
    total = 0.0
    for i in range(variables.shape[0]):
        x[variables[i]] = x_sub[i]
        total += x_sub[i]
    return total


@njit(cache=True)
def points_to_keep(x: np.ndarray, first_force: int, loaded_force_n: float,
                   held_in: np.ndarray, keep: np.ndarray) -> None:
    """After a solve, which points the next one keeps: keep[p] = point p's normal force
    exceeds `loaded_force_n`, or held_in[p] > 0 (solves it stays in regardless; counted
    down here)."""
    for p in range(keep.shape[0]):
        if held_in[p] > 0:
            held_in[p] -= 1
            keep[p] = True
        else:
            keep[p] = x[first_force + 3 * p + 2] > loaded_force_n


@njit(cache=True)
def unloaded_points_violating(H: np.ndarray, g: np.ndarray, A: np.ndarray, C: np.ndarray,
                              x: np.ndarray, y: np.ndarray, z_sub: np.ndarray,
                              rows: np.ndarray, first_force: int, unloaded: np.ndarray,
                              rays: np.ndarray, tolerance: float, loaded: np.ndarray,
                              held_in: np.ndarray, hold_solves: int) -> int:
    """Whether the points held at zero force (`unloaded`, point indices) are optimal
    there in the whole QP, given its solution x (those forces 0), y and the multipliers
    z_sub of the inequality rows `rows` that were in the solve.

    The gradient of the Lagrangian of the whole QP along a held point's force,
    grad = (H x + g + A^T y + C^T z)_f, must make every feasible force worse: grad . d >= 0
    for each edge ray d of the point's friction pyramid. With a slack of `tolerance` times
    |d|_1 that is proxsuite's own dual-residual test (|residual|_inf <= tolerance) for
    some nonnegative multipliers of the point's faces. Each held point p that fails
    goes back in: loaded[p] = True, and held_in[p] = hold_solves (points_to_keep keeps it
    in that many solves). Returns how many fail.
    """
    n = x.shape[0]
    count = 0
    grad = np.zeros(3)
    for k in range(unloaded.shape[0]):
        base = first_force + 3 * unloaded[k]
        for c in range(3):
            j = base + c
            s = g[j]
            for i in range(n):
                s += H[j, i] * x[i]
            for e in range(A.shape[0]):
                s += A[e, j] * y[e]
            for r in range(rows.shape[0]):
                s += C[rows[r], j] * z_sub[r]
            grad[c] = s
        for d in range(rays.shape[0]):
            dot = grad[0] * rays[d, 0] + grad[1] * rays[d, 1] + grad[2] * rays[d, 2]
            slack = tolerance * (abs(rays[d, 0]) + abs(rays[d, 1]) + abs(rays[d, 2]))
            if dot < -slack:
                loaded[unloaded[k]] = True
                held_in[unloaded[k]] = hold_solves
                count += 1
                break
    return count


# Below this rotation angle [rad] log3 uses the series of theta / (2 sin theta).
_LOG3_SMALL_RAD = 1e-4
# Above pi minus this [rad] the axis comes from the symmetric part of R (sin theta ~ 0).
_LOG3_NEAR_PI_RAD = 1e-3


@njit(cache=True)
def log3(R: np.ndarray) -> np.ndarray:
    """The rotation vector theta * axis of a rotation matrix, theta in [0, pi]
    (pinocchio.log3's result, computed in a kernel)."""
    out = np.empty(3)
    cos_theta = min(1.0, max(-1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    theta = np.arccos(cos_theta)
    vx, vy, vz = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]  # 2 sin(theta) axis
    if theta < _LOG3_SMALL_RAD:
        k = 0.5 * (1.0 + theta * theta / 6.0)
        out[0], out[1], out[2] = k * vx, k * vy, k * vz
        return out
    if theta < np.pi - _LOG3_NEAR_PI_RAD:
        k = theta / (2.0 * np.sin(theta))
        out[0], out[1], out[2] = k * vx, k * vy, k * vz
        return out
    # Near pi: R = cos I + (1 - cos) a a^T + sin [a]x; the largest a_i from the diagonal,
    # the others from the symmetric off-diagonal terms, the sign from the skew part.
    one_minus = 1.0 - cos_theta
    i = 0
    for j in range(1, 3):
        if R[j, j] > R[i, i]:
            i = j
    axis = np.empty(3)
    axis[i] = np.sqrt(max(0.0, (R[i, i] - cos_theta) / one_minus))
    for j in range(3):
        if j != i:
            axis[j] = (R[i, j] + R[j, i]) / (2.0 * one_minus * axis[i])
    if axis[0] * vx + axis[1] * vy + axis[2] * vz < 0.0:
        axis = -axis
    axis /= np.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    return theta * axis


@njit(cache=True)
def walking_task_rows(J_com, com, com_drift, frame_jacobians, frame_placements,
                      frame_drifts, rotations_desired, angular_references, references,
                      q_reference_a, q_a, v, kp, kd, J_out, error_out, target_out) -> None:
    """Fill the rows of walking.tasks.WalkingTasks in place.

    Rows: CoM (3), left foot pose (6), right foot pose (6), chest orientation (3), pelvis
    orientation (3), posture (na, whose Jacobian rows J_out already holds). Per row,
    target = (kp e + a_ff + kd (v_ref - J v)) - drift, the expression of
    walking.tasks.desired_acceleration.

    Args:
        frame_jacobians (4, 6, nv), frame_placements (4, 4, 4), frame_drifts (4, 6),
            rotations_desired (4, 3, 3), angular_references (4, 2, 3) (desired angular
            velocity and acceleration, world axes): of the left foot, right foot, chest
            and pelvis.
        references: (9, 3), position, velocity and acceleration of the CoM, the left
            foot and the right foot, in that order.
    """
    ref_velocity = np.zeros(J_out.shape[0])
    feedforward = np.zeros(J_out.shape[0])
    drift = np.zeros(J_out.shape[0])
    e = error_out
    J_out[0:3] = J_com
    for i in range(3):
        e[i] = references[0, i] - com[i]
        ref_velocity[i] = references[1, i]
        feedforward[i] = references[2, i]
        drift[i] = com_drift[i]
    for foot in range(2):
        r0 = 3 + 6 * foot
        J_out[r0:r0 + 6] = frame_jacobians[foot]
        ref = 3 + 3 * foot  # this foot's position, velocity, acceleration references
        for i in range(3):
            e[r0 + i] = references[ref, i] - frame_placements[foot, i, 3]
            ref_velocity[r0 + i] = references[ref + 1, i]
            feedforward[r0 + i] = references[ref + 2, i]
        e[r0 + 3:r0 + 6] = log3(_times_transpose(rotations_desired[foot],
                                                 frame_placements[foot, :3, :3]))
        for i in range(3):
            ref_velocity[r0 + 3 + i] = angular_references[foot, 0, i]
            feedforward[r0 + 3 + i] = angular_references[foot, 1, i]
        drift[r0:r0 + 6] = frame_drifts[foot]
    for k in range(2):  # chest, pelvis: orientation only
        r0 = 15 + 3 * k
        J_out[r0:r0 + 3] = frame_jacobians[2 + k, 3:]
        e[r0:r0 + 3] = log3(_times_transpose(rotations_desired[2 + k],
                                             frame_placements[2 + k, :3, :3]))
        for i in range(3):
            ref_velocity[r0 + i] = angular_references[2 + k, 0, i]
            feedforward[r0 + i] = angular_references[2 + k, 1, i]
        drift[r0:r0 + 3] = frame_drifts[2 + k, 3:]
    na = q_a.shape[0]
    for i in range(na):
        e[21 + i] = q_reference_a[i] - q_a[i]
    velocity = J_out @ v
    for i in range(J_out.shape[0]):
        t = kp[i] * e[i] + feedforward[i]
        t += kd[i] * (ref_velocity[i] - velocity[i])
        target_out[i] = t - drift[i]


@njit(cache=True)
def _times_transpose(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A B^T for 3 x 3 matrices."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2]
    return out


@njit(cache=True)
def _hermite_at(control: np.ndarray, duration_s: float, t: float, out: np.ndarray) -> None:
    """Rows position, velocity, acceleration of a cubic Hermite segment at time t into
    `out` (3, d); held (zero velocity and acceleration) outside [0, duration_s].

    control: rows p0, m0 = v0 T, p1, m1 = v1 T. On s = t / T the basis is
    h00 = 2s^3 - 3s^2 + 1, h10 = s^3 - 2s^2 + s, h01 = -2s^3 + 3s^2, h11 = s^3 - s^2;
    p = H(s), p' = H'(s) / T, p'' = H''(s) / T^2.
    """
    T = duration_s
    d = control.shape[1]
    if t < 0.0 or t > T:
        end = 0 if t < 0.0 else 2
        for j in range(d):
            out[0, j] = control[end, j]
            out[1, j] = 0.0
            out[2, j] = 0.0
        return
    s = t / T
    s2, s3 = s * s, s * s * s
    basis = ((2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2),
             (6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s),
             (12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2))
    scale = (1.0, 1.0 / T, 1.0 / (T * T))
    for row in range(3):
        b = basis[row]
        for j in range(d):
            out[row, j] = (b[0] * control[0, j] + b[1] * control[1, j] + b[2] * control[2, j]
                           + b[3] * control[3, j]) * scale[row]


@njit(cache=True)
def walking_references(com_samples: np.ndarray, dt_s: float,
                       swing_first: np.ndarray, swing_second: np.ndarray,
                       swing_half_s: float, swing_row: int, t: float,
                       descent_m_s: float, out: np.ndarray) -> None:
    """The walker's references at phase time t into `out` (9, 3), the rows of
    walking.tasks.WalkingTasks: position, velocity, acceleration of the CoM, the left foot
    and the right foot.

    - the CoM: the phase plan's sample nearest t (`com_samples` (n, 3, 3), one every dt_s
      from the phase start, CoMTrajectory.samples), its last one beyond the end;
    - the swing foot (rows swing_row..+3; -1 when no foot swings) on its two segments at
      min(t, 2 half), then, once overdue, descending at `descent_m_s` from there;
    - the other foot's rows are left as they are (the phase's anchor, set at its start).
    """
    k = min(int(t / dt_s + 0.5), com_samples.shape[0] - 1)
    out[0:3] = com_samples[k]
    if swing_row < 0:
        return
    duration = swing_half_s + swing_half_s
    ts = min(t, duration)
    rows = out[swing_row:swing_row + 3]
    if ts <= swing_half_s:
        _hermite_at(swing_first, swing_half_s, ts, rows)
    else:
        _hermite_at(swing_second, swing_half_s, ts - swing_half_s, rows)
    overdue = t - duration
    if overdue > 0:
        rows[0, 2] += overdue * -descent_m_s
        for j in range(3):
            rows[1, j] = 0.0
            rows[2, j] = 0.0
        rows[1, 2] = -descent_m_s


@njit(cache=True)
def hermite_samples(control: np.ndarray, duration_s: float, ts: np.ndarray) -> np.ndarray:
    """(len(ts), 3, d): position, velocity, acceleration at many times (_hermite_at)."""
    out = np.empty((ts.shape[0], 3, control.shape[1]))
    for i in range(ts.shape[0]):
        _hermite_at(control, duration_s, ts[i], out[i])
    return out


@njit(cache=True)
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


@njit(cache=True)
def hermite_evaluate(control: np.ndarray, duration_s: float, t: float) -> np.ndarray:
    """(3, d): position, velocity and acceleration at t (see _hermite_at)."""
    out = np.empty((3, control.shape[1]))
    _hermite_at(control, duration_s, t, out)
    return out


# Below this rotation angle [rad] the base quaternion is the identity (walking.model).
_ROTVEC_ZERO_RAD = 1e-12


@njit(cache=True)
def dart_to_pinocchio_state(q_dart: np.ndarray, v_dart: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
    """DART's free-floating state to Pinocchio's, in one call: walking.model.q_pin_to_dart
    and v_pin_to_dart inverted.

    q: [log3(R), p, joints] -> [p, quat xyzw, joints] (theta = |a|, q = (a/theta
    sin(theta/2), cos(theta/2))); v: [omega_world, v_world, joints] ->
    [R^T v_world, R^T omega_world, joints].
    """
    q = np.empty(q_dart.shape[0] + 1)
    v = v_dart.copy()
    ax, ay, az = q_dart[0], q_dart[1], q_dart[2]
    theta = np.sqrt(ax * ax + ay * ay + az * az)
    if theta < _ROTVEC_ZERO_RAD:
        x = y = z = 0.0
        w = 1.0
    else:
        s = np.sin(theta / 2.0) / theta
        x, y, z, w = ax * s, ay * s, az * s, np.cos(theta / 2.0)
    q[0:3] = q_dart[3:6]
    q[3], q[4], q[5], q[6] = x, y, z, w
    q[7:] = q_dart[6:]
    # R (world <- base) of the unit quaternion (x, y, z, w).
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - z * w)
    R[0, 2] = 2 * (x * z + y * w)
    R[1, 0] = 2 * (x * y + z * w)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - x * w)
    R[2, 0] = 2 * (x * z - y * w)
    R[2, 1] = 2 * (y * z + x * w)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    for i in range(3):
        v[i] = R[0, i] * v_dart[3] + R[1, i] * v_dart[4] + R[2, i] * v_dart[5]
        v[3 + i] = R[0, i] * v_dart[0] + R[1, i] * v_dart[1] + R[2, i] * v_dart[2]
    return q, v


@njit(cache=True)
def symmetrize_upper(M: np.ndarray) -> None:
    """Copy the upper triangle of a square matrix onto its lower one, in place."""
    n = M.shape[0]
    for i in range(n):
        for j in range(i):
            M[i, j] = M[j, i]


@njit(cache=True)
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


@njit(cache=True)
def frame_jacobians_and_drifts(J_world: np.ndarray, dJ_world: np.ndarray, v: np.ndarray,
                               placements: np.ndarray, supports: np.ndarray,
                               J_out: np.ndarray, drift_out: np.ndarray) -> None:
    """LOCAL_WORLD_ALIGNED Jacobians and drifts of frames, from the world-frame joint
    Jacobian and its time derivative (Pinocchio's data.J and data.dJ).

    A frame at world position p on a body whose ancestors move dofs `supports` (a 0/1
    mask): with the body's world twist V = (v_O, omega) = J v at the world origin,
    v_p = v_O + omega x p, so J_p = J_lin + J_ang x p (column by column) and, at dv = 0,
    a_p = dJ_lin v + (dJ_ang v) x p + omega x v_p; the angular rows are J_ang, dJ_ang v.

    Args:
        placements: (F, 4, 4) world placements of the frames.
        supports: (F, nv) 1 where the frame's ancestors have the dof.
        J_out: (F, 6, nv), rows (linear, angular). drift_out: (F, 6).
    """
    nv = v.shape[0]
    for f in range(placements.shape[0]):
        px, py, pz = placements[f, 0, 3], placements[f, 1, 3], placements[f, 2, 3]
        w = np.zeros(3)  # omega
        vp = np.zeros(3)
        dlin = np.zeros(3)  # dJ_lin v
        dang = np.zeros(3)  # dJ_ang v
        for c in range(nv):
            if supports[f, c] == 0.0:
                for r in range(6):
                    J_out[f, r, c] = 0.0
                continue
            ax, ay, az = J_world[3, c], J_world[4, c], J_world[5, c]
            lx = J_world[0, c] + (ay * pz - az * py)
            ly = J_world[1, c] + (az * px - ax * pz)
            lz = J_world[2, c] + (ax * py - ay * px)
            J_out[f, 0, c], J_out[f, 1, c], J_out[f, 2, c] = lx, ly, lz
            J_out[f, 3, c], J_out[f, 4, c], J_out[f, 5, c] = ax, ay, az
            vc = v[c]
            w[0] += ax * vc
            w[1] += ay * vc
            w[2] += az * vc
            vp[0] += lx * vc
            vp[1] += ly * vc
            vp[2] += lz * vc
            for r in range(3):
                dlin[r] += dJ_world[r, c] * vc
                dang[r] += dJ_world[3 + r, c] * vc
        drift_out[f, 0] = dlin[0] + (dang[1] * pz - dang[2] * py) + (w[1] * vp[2] - w[2] * vp[1])
        drift_out[f, 1] = dlin[1] + (dang[2] * px - dang[0] * pz) + (w[2] * vp[0] - w[0] * vp[2])
        drift_out[f, 2] = dlin[2] + (dang[0] * py - dang[1] * px) + (w[0] * vp[1] - w[1] * vp[0])
        drift_out[f, 3], drift_out[f, 4], drift_out[f, 5] = dang[0], dang[1], dang[2]


@njit(cache=True)
def fill_log_row(row: np.ndarray, t_s: float, phase_code: float, com_des: np.ndarray,
                 com: np.ndarray, left_des: np.ndarray, left: np.ndarray,
                 right_des: np.ndarray, right: np.ndarray, force_left_z_n: float,
                 force_right_z_n: float, qp_solve_us: float, qp_status_code: float,
                 qp_iterations: float, frame_placements: np.ndarray,
                 rotations_desired: np.ndarray, joint_row: np.ndarray, q: np.ndarray,
                 v: np.ndarray, tau_nm: np.ndarray) -> None:
    """One row of walking.recorder's layout (t, phase, com_des, com, left_des, left,
    right_des, right, f_left_z, f_right_z, qp_solve_us, qp_status, qp_iterations, then the
    feet's headings: left desired, left, right desired, right, atan2(R_10, R_00) of the
    desired rotation and of the foot's in `frame_placements`), and the joints' row (the
    floating base's q[:7], then positions q[7:], velocities v[6:], torques; na each)."""
    row[0] = t_s
    row[1] = phase_code
    for i in range(3):
        row[2 + i] = com_des[i]
        row[5 + i] = com[i]
        row[8 + i] = left_des[i]
        row[11 + i] = left[i]
        row[14 + i] = right_des[i]
        row[17 + i] = right[i]
    row[20] = force_left_z_n
    row[21] = force_right_z_n
    row[22] = qp_solve_us
    row[23] = qp_status_code
    row[24] = qp_iterations
    for foot in range(2):
        R_des = rotations_desired[foot]
        R = frame_placements[foot]
        row[25 + 2 * foot] = np.arctan2(R_des[1, 0], R_des[0, 0])
        row[26 + 2 * foot] = np.arctan2(R[1, 0], R[0, 0])
    na = tau_nm.shape[0]
    for i in range(7):
        joint_row[i] = q[i]
    for i in range(na):
        joint_row[7 + i] = q[7 + i]
        joint_row[7 + na + i] = v[6 + i]
        joint_row[7 + 2 * na + i] = tau_nm[i]
