"""The whole-body QP's per-tick data, compiled (walking.jit): the reduced QP's matrices
and torques (walking.qp's module docstring has the problem), its restriction to the
contact points that carry force, and the optimality check of the points left out.
"""

from __future__ import annotations

import numpy as np

from walking.jit import compiled
from walking.model import NV_BASE


@compiled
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


@compiled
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


@compiled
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


@compiled
def expand_solution(x_sub: np.ndarray, variables: np.ndarray, x: np.ndarray) -> float:
    """A subproblem's solution into the whole QP's x (the left-out forces 0). Returns the
    sum of x (finite exactly when x is)."""
    x[:] = 0.0
    total = 0.0
    for i in range(variables.shape[0]):
        x[variables[i]] = x_sub[i]
        total += x_sub[i]
    return total


@compiled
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


@compiled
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
