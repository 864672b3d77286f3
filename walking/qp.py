"""The whole-body QP (proxsuite, dense, warm-started).

Variables x = [dv, u, f_1 .. f_k] (the method's form), with

    min_x  1/2 x^T Q x + q^T x,   Q = sum_i w_i W_i^T W_i + r I,  q = -sum_i w_i W_i^T t_i
    s.t.   M' dv - S u - sum_i J'_i^T f_i = -h'         (dynamics, nv rows)
           friction pyramid on each f_i                  (walking.contacts)
           -tau_max <= u <= tau_max                      (URDF torque limits, optional)
           a_min <= dv_joints <= a_max                   (URDF position ranges and
                                                          velocity limits, optional)

where M', h' and J' hold the joints' viscous damping as DART integrates it
(walking.joints.damped_dynamics; M, h and J without damping), and a_min, a_max are
the accelerations that keep each joint inside its range and velocity limit
(walking.joints.acceleration_bounds).

The method writes the weighted sum as sum w_i ||W_i x - t_i||^2 and we use exactly that
(each task enters Q with its weight w_i, not w_i^2).

By default the QP is solved in an equivalent reduced form (`eliminate_torques=True`):
the actuated rows of the dynamics give u = M'_a dv + h'_a - J'_a^T f, so u is substituted;
only the 6 floating-base rows remain as equalities, the torque limits become inequality
rows on (dv, f), and the regularization r ||u||^2 becomes r ||M'_a dv + h'_a - J'_a^T f||^2.
The minimizer is the same as the full QP's (tests/test_qp.py checks it), at about half the
cost. Three instances exist, one per contact set (both feet, left, right), as in the
method's controller, controllerL and controllerR.

Unloaded points (`drop_unloaded_points=True`, the default with the reduced form): a
contact point that carried no force at the last solve is held at zero force and left out
of the next QP (its 3 force variables and its 4 pyramid rows), then the whole QP's
optimality conditions are checked at the points left out (no feasible force at such a
point would lower the Lagrangian, to proxsuite's own tolerance:
qp_kernels.unloaded_points_violating). A point that fails is put back and the QP solved
again. So the solution is the whole QP's; what changes is the size of the system
proxsuite factorizes: at an unloaded corner all four faces are active, and in double
support most corners are unloaded (measured: seed-feasible 78% of its double-support
ticks, 5.5 of 8 corners).
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
import proxsuite

from walking import qp_kernels
from walking.checkpoint import CheckpointError, QPWarmStart
from walking.contacts import (
    ROWS_PER_POINT,
    cone_edges_world,
    contact_points_local,
    friction_pyramid,
)
from walking.errors import QPError
from walking.joints import JOINT_BRAKE_RAD_S2, acceleration_bounds, damped_dynamics
from walking.kinematics import Kinematics, contact_jacobian
from walking.model import NQ_BASE, NV_BASE, RobotModel
from walking.params import TIME_STEP_S
from walking.qp_solvers import Solver as _Solver
from walking.qp_solvers import genesis as _genesis
from walking.qp_solvers import make_fresh, restore_solvers, solver_states
from walking.tasks import TaskStack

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
_WARM_START_PREVIOUS = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
# Subproblems (index maps and buffers) kept per contact set, one per pattern of loaded
# points seen (a walk meets a few dozen); past this many they are dropped and rebuilt on
# demand. Their solvers are shared by size, at most one per number of loaded points: a
# new proxsuite solver costs about 0.6 ms to set up, the whole p99 budget of a tick
# besides the physics step.
MAX_SUBPROBLEMS = 64
# A point whose normal force in a solution is at most this [N] is held at zero and left
# out of the next solve (then checked; see the module docstring). A millinewton: far
# below what the solver resolves along the forces' weakly regularized directions.
UNLOADED_FORCE_N = 1e-3
# A row within this of its bound counts as active (active_constraints), in the row's
# units: ten times the solver's tolerance (QP_EPS_ABS).
ACTIVE_TOLERANCE = 1e-5
# A point put back by the check stays in this many solves. A corner whose optimum sits at
# the edge of carrying fails the check by a few tolerances, then gets about 0 N again;
# without the hold it cost a second solve at every tick (measured on classroom: about
# 600 re-solves per walk, 60 with it).
REJOIN_HOLD_SOLVES = 20


class QPSolution(NamedTuple):
    dv: np.ndarray  # (nv,)
    tau_nm: np.ndarray  # (na,) actuated joint torques
    forces_n: np.ndarray  # (k, 3) contact forces at the contact points, world axes
    status: str
    iterations: int
    # proxsuite's update (or init) and solve; with unloaded points left out, also the
    # subproblem's copy, the check and any second solve
    solve_time_us: float
    update_time_us: float  # of which up to the last update (or init)


class WholeBodyQP:
    """The QP for one contact set (a tuple of sides in contact)."""

    def __init__(self, robot: RobotModel, contact_sides: tuple[str, ...],
                 eliminate_torques: bool = True,
                 points_local_m: np.ndarray | None = None,
                 drop_unloaded_points: bool = True) -> None:
        """Args:
            contact_sides: the feet in contact.
            eliminate_torques: solve the equivalent reduced QP (see the module docstring).
            points_local_m: contact points in each foot's centre frame, (k, 3); the
                method's 4 sole corners by default.
            drop_unloaded_points: leave points that carry no force out of the solve,
                checked (the module docstring); only with eliminate_torques.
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
        # Rows: friction faces, torque limits (reduced form only; the full form bounds u
        # directly), joint acceleration bounds.
        self.n_joint_rows = na
        self._first_joint_row = self.n_friction + (na if eliminate_torques else 0)
        self.n_in = self._first_joint_row + self.n_joint_rows
        self._f0 = self.n - nf  # first force column
        self._foot_frames = tuple(robot.foot_frame_id[s] for s in contact_sides)
        self.drop_unloaded_points = drop_unloaded_points and eliminate_torques
        self._qp = self._new_solver()
        self._initialized = False
        self._mu_tilde: float | None = None
        self._rays = np.zeros((4, 3))  # the pyramid's edges, for the unloaded-point check
        self._subproblems: dict[bytes, _Subproblem] = {}
        # By unknowns, one per number of points; the whole QP's is this QP's own solver.
        self._solvers: dict[int, _Solver] = {self.n: _Solver(self._qp, self.n_in)}
        # Solvers a restore took out of use, reset to a new solver's state, by size: the
        # next solver of that size is one of them (walking.checkpoint: with proxsuite's
        # AVX builds a solver's results depend on where its buffers are).
        self._spare: dict[int, list[_Solver]] = {}
        self._fresh_results: dict[int, str] = {}  # a new solver's Results, by size
        self._loaded = np.ones(self.n_points, dtype=bool)  # predicted for the next solve
        # Solves each point stays in after the check put it back (points_to_keep).
        self._held_in = np.zeros(self.n_points, dtype=np.int64)
        self._last: _Subproblem | None = None  # the subproblem solved last
        self._x = np.zeros(self.n)  # the last solution, whole-QP sized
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
        # The dynamics with the joints' damping (M', h'; the module docstring).
        self._M = np.zeros((nv, nv))
        self._h = np.zeros(nv)
        self._Jc_dynamics = np.zeros((self.nf, nv))
        # The torque-limit rows of the reduced QP (views, filled by the kernel).
        self._B = self._C[self.n_friction:self._first_joint_row]
        self._l_tau = self._l[self.n_friction:self._first_joint_row]
        self._u_tau = self._u[self.n_friction:self._first_joint_row]
        # The joint rows: dv of each actuated joint between its bounds (views).
        joint_rows = slice(self._first_joint_row, self.n_in)
        self._C[joint_rows, NV_BASE:nv] = np.eye(na)
        self._l_joint = self._l[joint_rows]
        self._u_joint = self._u[joint_rows]
        self._l_joint[:] = -QP_BIG
        self._u_joint[:] = QP_BIG
        self._joint_limits_on = False

    def _set_friction(self, mu_tilde: float) -> None:
        if self._mu_tilde == mu_tilde:
            return
        C_f, l_f, u_f = friction_pyramid(mu_tilde, self.n_points)
        self._C[: self.n_friction, self._f0:] = C_f
        self._l[: self.n_friction] = l_f
        self._u[: self.n_friction] = u_f
        self._rays = cone_edges_world(mu_tilde)
        self._mu_tilde = mu_tilde

    def contact_jacobian(self, kin: Kinematics) -> np.ndarray:
        """Stacked linear Jacobians of all contact points, (3k) x nv (a new array)."""
        return self._fill_contact_jacobian(kin).copy()

    def _fill_contact_jacobian(self, kin: Kinematics) -> np.ndarray:
        """The contact Jacobian in this QP's buffer (overwritten at the next call)."""
        if not self._foot_frames:
            return self._Jc
        J_feet, R_feet = kin.frames_jacobians_and_rotations(self._foot_frames)
        contact_jacobian(J_feet, R_feet, self.points_local, self._Jc)
        return self._Jc

    def solve(self, kin: Kinematics, stack: TaskStack, mu_tilde: float,
              regularization: float, torque_limits: bool, joint_limits: bool = True,
              joint_damping_nms_rad: float = 0.0) -> QPSolution:
        """Solve at the state in `kin`. Raises QPError when there is no usable solution.

        Args:
            torque_limits: bound u by the URDF effort limits.
            joint_limits: bound dv of the joints (walking.joints.acceleration_bounds).
            joint_damping_nms_rad: the joints' viscous damping d, as the simulation applies
                it (walking.joints.damped_dynamics).
        """
        nv, na, f0 = self.nv, self.na, self._f0
        M, h, Jc = self._M, self._h, self._Jc_dynamics
        damped_dynamics(kin.M, kin.h, kin.v, self._fill_contact_jacobian(kin),
                        joint_damping_nms_rad, TIME_STEP_S, M, h, Jc)
        self._set_joint_bounds(kin, joint_limits)
        self._set_friction(mu_tilde)
        tau_max = self.robot.effort_limit_nm if torque_limits else self._no_limit
        H, g, A, b = self._H, self._g, self._A, self._b
        if self.eliminate_torques:
            total = qp_kernels.reduced_qp_data(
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
        if self.drop_unloaded_points:
            return self._solve_loaded_points(M, h, Jc)
        start = time.perf_counter()
        whole = self._solvers[self.n]
        if not self._initialized:
            self._qp.init(H, g, A, b, self._C, self._l, self._u, **box)
            self._initialized = whole.initialized = True
            whole.genesis = _genesis((H, g, A, b, self._C, self._l, self._u), box)
        else:
            self._qp.update(H, g, A, b, self._C, self._l, self._u, **box)
        updated = time.perf_counter()
        self._qp.solve()
        whole.solves += 1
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
            tau = qp_kernels.reduced_qp_torques(M, h, Jc, dv, f)
        else:
            tau = x[nv:nv + na].copy()
        return QPSolution(dv, tau, f.reshape(-1, 3), "SOLVED", int(info.iter), solve_us,
                          (updated - start) * 1e6)

    def _set_joint_bounds(self, kin: Kinematics, joint_limits: bool) -> None:
        """The joint rows' bounds at the state in `kin` (none without joint limits)."""
        if joint_limits:
            robot = self.robot
            acceleration_bounds(kin.q[NQ_BASE:], kin.v[NV_BASE:], robot.lower_position_rad,
                                robot.upper_position_rad, robot.velocity_limit_rad_s,
                                JOINT_BRAKE_RAD_S2, TIME_STEP_S, self._l_joint,
                                self._u_joint)
        elif self._joint_limits_on:
            self._l_joint[:] = -QP_BIG
            self._u_joint[:] = QP_BIG
        self._joint_limits_on = joint_limits

    def _solve_loaded_points(self, M: np.ndarray, h: np.ndarray, Jc: np.ndarray
                             ) -> QPSolution:
        """The whole QP (data filled in) solved over the points predicted loaded, points
        put back until the check passes (see the module docstring)."""
        start = time.perf_counter()
        iterations = 0
        x = self._x
        # Each failed check puts at least one point back: at most n_points + 1 solves.
        for _ in range(self.n_points + 1):
            sub = self._subproblem(self._loaded.tobytes())
            if not sub.whole:
                qp_kernels.qp_subproblem(self._H, self._g, self._A, self._C, self._l,
                                      self._u, sub.variables, sub.rows, sub.H, sub.g,
                                      sub.A, sub.C, sub.lower, sub.upper)
            updated = self._solve_subproblem(sub)
            res = sub.solver.qp.results
            info = res.info
            iterations += int(info.iter)
            if info.status != _SOLVED:
                raise QPError(info.status.name.replace("PROXQP_", ""),
                              f"after {info.iter} iterations")
            self._last = sub
            total = qp_kernels.expand_solution(res.x, sub.variables, x)
            if not math.isfinite(total):
                raise QPError("NON_FINITE", "solution has NaN or inf")
            # A point that fails the check joins the loaded ones (never leaves them), so
            # the patterns only grow and the whole QP, which needs no check, ends it.
            if sub.whole or qp_kernels.unloaded_points_violating(
                    self._H, self._g, self._A, self._C, x, res.y, res.z, sub.rows,
                    self._f0, sub.unloaded, self._rays, QP_EPS_ABS, self._loaded,
                    self._held_in, REJOIN_HOLD_SOLVES) == 0:
                break
        # The next solve leaves out the points that carry nothing now (unless held in).
        qp_kernels.points_to_keep(x, self._f0, UNLOADED_FORCE_N, self._held_in, self._loaded)
        solve_us = (time.perf_counter() - start) * 1e6
        dv = x[: self.nv].copy()
        f = x[self._f0:].copy()
        tau = qp_kernels.reduced_qp_torques(M, h, Jc, dv, f)
        return QPSolution(dv, tau, f.reshape(-1, 3), "SOLVED", iterations, solve_us,
                          (updated - start) * 1e6)

    def _subproblem(self, key: bytes) -> _Subproblem:
        """The subproblem of one pattern of loaded points (`key`: the bool mask's bytes)."""
        sub = self._subproblems.get(key)
        if sub is None:
            if len(self._subproblems) >= MAX_SUBPROBLEMS:
                self._subproblems.clear()  # rare patterns; rebuilt on demand
            sub = self._subproblems[key] = self._make_subproblem(key)
        return sub

    def _make_subproblem(self, key: bytes) -> _Subproblem:
        """A new subproblem for pattern `key` (and its size's solver if there is none)."""
        loaded = np.frombuffer(key, dtype=bool)
        points = np.flatnonzero(loaded)
        variables = np.concatenate([np.arange(self._f0),
                                    (self._f0 + 3 * points[:, None]
                                     + np.arange(3)).ravel()]).astype(np.int64)
        rows = np.concatenate([(ROWS_PER_POINT * points[:, None]
                                + np.arange(ROWS_PER_POINT)).ravel(),
                               np.arange(self.n_friction, self.n_in)]).astype(np.int64)
        n, n_in = len(variables), len(rows)
        unloaded = np.flatnonzero(~loaded).astype(np.int64)
        # One solver per size, shared by the patterns with as many points.
        solver = self._solvers.get(n)
        if solver is None:
            spare = self._spare.get(n)
            solver = self._solvers[n] = (spare.pop() if spare else
                                         _Solver(self._new_solver(n, n_in), n_in))
        if len(unloaded) == 0:  # the whole QP: its own buffers, no copy
            return _Subproblem(key, variables, rows, unloaded, solver, self._H, self._g,
                               self._A, self._C, self._l, self._u)
        return _Subproblem(key, variables, rows, unloaded, solver, np.zeros((n, n)),
                           np.zeros(n), np.zeros((self.n_eq, n)),
                           np.zeros((n_in, n)), np.zeros(n_in), np.zeros(n_in))

    def _solve_subproblem(self, sub: _Subproblem) -> float:
        """Update (or init) and solve one subproblem; returns the time after the update.

        Warm start: the solver's previous result when this subproblem was also the last
        one solved; else the last solution (of another pattern) carried over to its
        variables and rows. A solver taking a pattern other than its last keeps the
        scaling it computed for the first (proxsuite's preconditioner, equilibrated at
        init): recomputing it cost 200 us per pattern change, and patterns of one size
        differ only in which corners they hold, which are alike."""
        solver, qp = sub.solver, sub.solver.qp
        last = self._last
        carried = None
        if last is not None and last is not sub:
            # self._x holds the last solution, whole-QP sized; its multipliers are still
            # in the solver that found it (read before an update may touch them).
            res = last.solver.qp.results
            z = np.zeros(self.n_in)
            z[last.rows] = res.z
            carried = (self._x[sub.variables], res.y.copy(), z[sub.rows])
        if not solver.initialized:
            qp.init(sub.H, sub.g, sub.A, self._b, sub.C, sub.lower, sub.upper)
            solver.initialized = True
            solver.genesis = _genesis((sub.H, sub.g, sub.A, self._b, sub.C, sub.lower,
                                       sub.upper), {})
        else:
            qp.update(sub.H, sub.g, sub.A, self._b, sub.C, sub.lower, sub.upper)
        updated = time.perf_counter()
        if carried is not None:
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START
            qp.solve(*carried)
            qp.settings.initial_guess = _WARM_START_PREVIOUS
        else:
            qp.solve()
        solver.solves += 1
        return updated

    def active_constraints(self) -> dict[str, int]:
        """How many inequality rows of the whole QP the last solution holds at a bound, by
        kind: "friction" (pyramid faces), "torque" (torque limits) and "joint" (joint
        acceleration bounds). A row is at a bound when C x is within ACTIVE_TOLERANCE of
        it (in the row's own units: N for faces, N m for torques, rad/s^2 for joints), x
        the whole QP's solution: a point held at zero force meets all four of its faces."""
        counts = {"friction": 0, "torque": 0, "joint": 0}
        if self.drop_unloaded_points and self._last is None:
            return counts
        if not self.drop_unloaded_points and not self._initialized:
            return counts
        x = self._x if self.drop_unloaded_points else self._qp.results.x
        Cx = self._C @ x
        at = (np.abs(Cx - self._u) <= ACTIVE_TOLERANCE) \
            | (np.abs(Cx - self._l) <= ACTIVE_TOLERANCE)
        counts["friction"] = int(np.count_nonzero(at[: self.n_friction]))
        counts["joint"] = int(np.count_nonzero(at[self._first_joint_row:]))
        if self.eliminate_torques:
            counts["torque"] = int(np.count_nonzero(at[self.n_friction:self._first_joint_row]))
        else:  # the full form bounds u directly
            u = x[self.nv:self.nv + self.na]
            counts["torque"] = int(np.count_nonzero(
                np.abs(np.abs(u) - self._u_box[self.nv:self.nv + self.na]) <= ACTIVE_TOLERANCE))
        return counts

    def rows_by_kind(self) -> dict[str, int]:
        """The whole QP's inequality rows by kind (active_constraints' totals)."""
        return {"friction": self.n_friction,
                "torque": self.na,
                "joint": self.n_joint_rows}

    def expect_all_points_loaded(self) -> None:
        """The next solves start with every point in. For a contact set taking over from
        another (a phase change): what this one last saw unloaded is a phase old, and a
        foot that has just landed carries weight on all its corners (measured on
        seed-feasible: 48 re-solves per walk instead of 55)."""
        self._loaded[:] = True
        self._held_in[:] = 0

    def _reset_loaded(self) -> None:
        self._subproblems.clear()
        self._solvers = {self.n: _Solver(self._qp, self.n_in)}
        self.expect_all_points_loaded()
        self._last = None

    def reset_warm_start(self) -> None:
        """Forget the previous solution (the next solve starts cold)."""
        self._initialized = False
        self._qp = self._new_solver()
        self._reset_loaded()

    # --- checkpoints (walking.checkpoint) ---
    def checkpoint_state(self) -> QPWarmStart:
        """What the next solves depend on (module docstring, "warm start"): each solver's
        proxsuite Results and init data, the loaded-point prediction and hold counters,
        the last solution, the subproblems kept and the last one solved.

        A solver's Results are taken again only when it solved since the last time (the
        loop solves one or two of them per tick; `results_state`); the init data are
        shared, never copied again."""
        last = self._last
        return QPWarmStart(
            self.contact_sides, self.n, self.n_in, solver_states(self._solvers),
            self._initialized,
            self._loaded.copy(), self._held_in.copy(), self._x.copy(),
            tuple(self._subproblems), None if last is None else last.key,
            last is not None and self._subproblems.get(last.key) is last,
            self._joint_limits_on)

    def restore_state(self, state: QPWarmStart) -> None:
        """Back to `state` (from a QP of the same contact set and form).

        A solver untouched since the checkpoint (same token, same solves) is kept as it
        is; any other is re-initialized with its init data (so proxsuite recomputes the
        same Ruiz scaling) and given the saved Results. The same proxsuite object is
        reused where there is one: its buffers stay where they were, which is what makes
        the AVX builds repeat themselves (walking.checkpoint)."""
        if (state.contact_sides, state.n, state.n_in) != (self.contact_sides, self.n,
                                                           self.n_in):
            raise CheckpointError(
                f"QP warm start of {state.contact_sides} with {state.n} unknowns and "
                f"{state.n_in} rows does not fit this QP ({self.contact_sides}, {self.n}, "
                f"{self.n_in}): another model or QP form")
        solvers = restore_solvers(self._solvers, self._spare, state.solvers,
                                  self._new_solver, self._make_fresh)
        if self.n not in solvers:
            raise CheckpointError(f"QP warm start without the whole QP's solver ({self.n})")
        self._solvers = solvers
        self._qp = solvers[self.n].qp
        self._initialized = state.whole_initialized
        self._loaded[:] = state.loaded
        self._held_in[:] = state.held_in
        self._x[:] = state.x
        self._joint_limits_on = state.joint_limits_on
        kept = {}
        for key in state.subproblem_keys:
            sub = self._subproblems.get(key)
            if sub is None or sub.solver is not solvers.get(len(sub.variables)):
                sub = self._make_subproblem(key)
            kept[key] = sub
        self._subproblems = kept
        if state.last_key is None:
            self._last = None
        elif state.last_kept:
            self._last = kept[state.last_key]
        else:  # solved last, then dropped by a clear: a subproblem of its own
            self._last = self._make_subproblem(state.last_key)

    def _make_fresh(self, solver: _Solver) -> None:
        """A used solver as a new one (walking.qp_solvers.make_fresh)."""
        make_fresh(solver, self._fresh_results, self._new_solver)

    def _new_solver(self, n: int | None = None, n_in: int | None = None
                    ) -> proxsuite.proxqp.dense.QP:
        """A proxsuite solver with this QP's settings, for n unknowns and n_in inequality
        rows (this QP's own by default)."""
        qp = proxsuite.proxqp.dense.QP(self.n if n is None else n, self.n_eq,
                                       self.n_in if n_in is None else n_in,
                                       box_constraints=not self.eliminate_torques)
        s = qp.settings
        s.eps_abs = QP_EPS_ABS
        s.eps_rel = 0.0
        s.max_iter = QP_MAX_ITER
        s.eps_primal_inf = QP_EPS_PRIMAL_INFEASIBLE
        s.max_iter_in = QP_MAX_ITER_IN
        s.initial_guess = _WARM_START_PREVIOUS
        s.verbose = False
        return qp


class _Subproblem:
    """The QP over one pattern of loaded points: index maps, buffers, its solver."""

    def __init__(self, key: bytes, variables: np.ndarray, rows: np.ndarray,
                 unloaded: np.ndarray, solver: _Solver, H: np.ndarray, g: np.ndarray,
                 A: np.ndarray, C: np.ndarray, lower: np.ndarray, upper: np.ndarray
                 ) -> None:
        self.key = key
        self.variables = variables  # of the whole QP's x, kept
        self.rows = rows  # of the whole QP's inequality rows, kept
        self.unloaded = unloaded  # points held at zero force
        self.solver = solver
        self.H, self.g, self.A, self.C, self.lower, self.upper = H, g, A, C, lower, upper
        self.whole = len(unloaded) == 0  # every point in: the buffers are the whole QP's
