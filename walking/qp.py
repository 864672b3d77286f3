"""The whole-body QP (proxsuite, dense, warm-started).

Variables x = [dv, u, f_1 .. f_k] (the method's form), with

    min_x  1/2 x^T Q x + q^T x,   Q = sum_i w_i W_i^T W_i + r I,  q = -sum_i w_i W_i^T t_i
    s.t.   M dv - S u - sum_i J_i^T f_i = -h            (dynamics, nv rows)
           friction pyramid on each f_i                  (walking.contacts)
           -tau_max <= u <= tau_max                      (URDF limits, optional)

The method writes the weighted sum as sum w_i ||W_i x - t_i||^2 and we use exactly that
(each task enters Q with its weight w_i, not w_i^2).

By default the QP is solved in an equivalent reduced form (`eliminate_torques=True`):
the actuated rows of the dynamics give u = M_a dv + h_a - J_a^T f, so u is substituted;
only the 6 floating-base rows remain as equalities, the torque limits become inequality
rows on (dv, f), and the regularization r ||u||^2 becomes r ||M_a dv + h_a - J_a^T f||^2.
The minimizer is the same as the full QP's (tests/test_qp.py checks it), at about half the
cost. Three instances exist, one per contact set (both feet, left, right), as in the
method's controller, controllerL and controllerR.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
import proxsuite

from walking import kernels
from walking.contacts import ROWS_PER_POINT, contact_points_local, friction_pyramid
from walking.errors import QPError
from walking.kinematics import Kinematics
from walking.model import NV_BASE, RobotModel
from walking.tasks import TaskStack, TaskTerm, stack_terms

# Bounded solver effort: one tick must never stall the loop.
QP_MAX_ITER = 200
# Inner (proximal) iterations per outer one; proxsuite's default 1500 let a truly
# infeasible problem run for about 5 s. Walking solves never come near it (measured:
# the same trajectories, solve maxima and failure counts at 1500, 100 and 30).
QP_MAX_ITER_IN = 30
QP_EPS_ABS = 1e-6
QP_BIG = 1e20  # proxsuite's "no bound"
# This QP always has a feasible point (zero torques, zero contact forces, dv the free fall
# -M^-1 h), so a primal-infeasibility verdict is always numerical. With proxsuite's
# default threshold (1e-4) the badly scaled problem (forces of hundreds of newtons, masses
# of grams) was declared infeasible on 0-5 ticks per walk and needed cold re-solves on
# about 20 (measured on seed-feasible); at 1e-9 neither happened.
QP_EPS_PRIMAL_INFEASIBLE = 1e-9
_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED


class QPSolution(NamedTuple):
    dv: np.ndarray  # (nv,)
    tau_nm: np.ndarray  # (na,) actuated joint torques
    forces_n: np.ndarray  # (k, 3) contact forces at the contact points, world axes
    status: str
    iterations: int
    solve_time_us: float  # proxsuite's update (or init) and solve
    update_time_us: float  # of which update (or init): the data copied in and rescaled


class WholeBodyQP:
    """The QP for one contact set (a tuple of sides in contact)."""

    def __init__(self, robot: RobotModel, contact_sides: tuple[str, ...],
                 eliminate_torques: bool = True,
                 points_local_m: np.ndarray | None = None) -> None:
        """Args:
            contact_sides: the feet in contact.
            eliminate_torques: solve the equivalent reduced QP (see the module docstring).
            points_local_m: contact points in each foot's centre frame, (k, 3); the
                method's 4 sole corners by default.
        """
        self.robot = robot
        self.contact_sides = contact_sides
        self.eliminate_torques = eliminate_torques
        self.nv, self.na = robot.nv, robot.na
        self.points_local = (contact_points_local() if points_local_m is None
                             else np.asarray(points_local_m, dtype=float))
        self.n_points = len(contact_sides) * len(self.points_local)
        self.nf = 3 * self.n_points
        nv, na, nf = self.nv, self.na, self.nf
        self.n = nv + nf if eliminate_torques else nv + na + nf
        self.n_eq = NV_BASE if eliminate_torques else nv
        self.n_friction = ROWS_PER_POINT * self.n_points
        self.n_in = self.n_friction + (na if eliminate_torques else 0)
        self._f0 = self.n - nf  # first force column
        self._foot_frames = tuple(robot.foot_frame_id[s] for s in contact_sides)
        self._qp = self._new_solver()
        self._initialized = False
        self._mu_tilde: float | None = None
        # QP data, preallocated and refilled every tick.
        self._C = np.zeros((self.n_in, self.n))
        self._l = np.zeros(self.n_in)
        self._u = np.zeros(self.n_in)
        self._H = np.zeros((self.n, self.n))
        self._g = np.zeros(self.n)
        self._A = np.zeros((self.n_eq, self.n))
        self._b = np.zeros(self.n_eq)
        self._l_box = np.full(self.n, -QP_BIG)
        self._u_box = np.full(self.n, QP_BIG)
        self._diag = np.diag_indices(self.n)
        self._no_limit = np.full(self.na, QP_BIG)
        self._Jc = np.zeros((self.nf, self.nv))
        # The torque-limit rows of the reduced QP (views, filled by the kernel).
        self._B = self._C[self.n_friction:]
        self._l_tau = self._l[self.n_friction:]
        self._u_tau = self._u[self.n_friction:]

    def _set_friction(self, mu_tilde: float) -> None:
        if self._mu_tilde == mu_tilde:
            return
        C_f, l_f, u_f = friction_pyramid(mu_tilde, self.n_points)
        self._C[: self.n_friction, self._f0:] = C_f
        self._l[: self.n_friction] = l_f
        self._u[: self.n_friction] = u_f
        self._mu_tilde = mu_tilde

    def contact_jacobian(self, kin: Kinematics) -> np.ndarray:
        """Stacked linear Jacobians of all contact points, (3k) x nv (a new array)."""
        return self._fill_contact_jacobian(kin).copy()

    def _fill_contact_jacobian(self, kin: Kinematics) -> np.ndarray:
        """The contact Jacobian in this QP's buffer (overwritten at the next call)."""
        if not self._foot_frames:
            return self._Jc
        J_feet, R_feet = kin.frames_jacobians_and_rotations(self._foot_frames)
        kernels.contact_jacobian(J_feet, R_feet, self.points_local, self._Jc)
        return self._Jc

    def solve(self, kin: Kinematics, tasks: TaskStack | list[TaskTerm], mu_tilde: float,
              regularization: float, torque_limits: bool) -> QPSolution:
        """Solve at the state in `kin`. Raises QPError when there is no usable solution."""
        nv, na, f0 = self.nv, self.na, self._f0
        stack = tasks if isinstance(tasks, TaskStack) else stack_terms(tasks)
        M, h = kin.M, kin.h
        Jc = self._fill_contact_jacobian(kin)
        self._set_friction(mu_tilde)
        tau_max = self.robot.effort_limit_nm if torque_limits else self._no_limit
        H, g, A, b = self._H, self._g, self._A, self._b
        if self.eliminate_torques:
            total = kernels.reduced_qp_data(
                stack.jacobian, stack.target, stack.sqrt_weight, M, h, Jc, regularization,
                tau_max, H, g, A, b, self._B, self._l_tau, self._u_tau)
            box = {}
        else:
            # The method's form, in numpy (the reference the reduced QP is tested against).
            sqrt_w = stack.sqrt_weight
            W = stack.jacobian * sqrt_w[:, None]
            H.fill(0.0)
            g.fill(0.0)
            H[:nv, :nv] = W.T @ W
            g[:nv] = -(W.T @ (stack.target * sqrt_w))
            H[self._diag] += regularization
            A[:, :nv] = M
            A[NV_BASE:, nv:nv + na] = -np.eye(na)
            A[:, f0:] = -Jc.T
            b[:] = -h
            self._l_box[nv:nv + na] = -tau_max
            self._u_box[nv:nv + na] = tau_max
            box = {"l_box": self._l_box, "u_box": self._u_box}
            total = H.sum() + g.sum() + b.sum()
        # A NaN or inf anywhere in the data makes the sum non-finite.
        if not math.isfinite(total):
            raise QPError("NON_FINITE", "non-finite QP data (state or task targets)")
        start = time.perf_counter()
        if not self._initialized:
            self._qp.init(H, g, A, b, self._C, self._l, self._u, **box)
            self._initialized = True
        else:
            self._qp.update(H, g, A, b, self._C, self._l, self._u, **box)
        updated = time.perf_counter()
        self._qp.solve()
        solve_us = (time.perf_counter() - start) * 1e6
        res = self._qp.results
        info = res.info
        status = info.status
        if status != _SOLVED:
            raise QPError(status.name.replace("PROXQP_", ""), f"after {info.iter} iterations")
        x = res.x.copy()  # res.x is a view of the solver's memory
        if not math.isfinite(x.sum()):
            raise QPError("NON_FINITE", "solution has NaN or inf")
        dv = x[:nv]
        f = x[f0:]
        if self.eliminate_torques:
            tau = kernels.reduced_qp_torques(M, h, Jc, dv, f)
        else:
            tau = x[nv:nv + na].copy()
        return QPSolution(dv, tau, f.reshape(-1, 3), "SOLVED", int(info.iter), solve_us,
                          (updated - start) * 1e6)

    def reset_warm_start(self) -> None:
        """Forget the previous solution (the next solve starts cold)."""
        self._initialized = False
        self._qp = self._new_solver()

    def _new_solver(self) -> proxsuite.proxqp.dense.QP:
        qp = proxsuite.proxqp.dense.QP(self.n, self.n_eq, self.n_in,
                                       box_constraints=not self.eliminate_torques)
        s = qp.settings
        s.eps_abs = QP_EPS_ABS
        s.eps_rel = 0.0
        s.max_iter = QP_MAX_ITER
        s.eps_primal_inf = QP_EPS_PRIMAL_INFEASIBLE
        s.max_iter_in = QP_MAX_ITER_IN
        s.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        s.verbose = False
        return qp
