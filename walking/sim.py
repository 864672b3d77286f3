"""The physics: iCub in a dartpy world at 1 kHz.

Modelling choices (each measured or needed for a faithful, fast simulation):

- The robot is free-floating: only gravity, ground contact, the controller's joint
  torques, the joints' viscous damping (`joint_damping`: the URDF's 1 N m s/rad by
  default, 0 for frictionless joints), the joints' end stops and, on request, a push on
  the pelvis act on it.
- Collision: the URDF's visual and collision meshes are not loaded (nothing is drawn
  from DART; without their shape nodes each step is about 9 us shorter, with bit-identical
  results) and each foot gets one box (0.1565 x 0.061 x 0.02 m, bottom on the sole
  plane), giving 4 contacts per foot, like the 4 contact points of the method. The ground
  is a welded box with its top at z = 0. Non-foot contact with the ground is detected
  kinematically by the walker (origins of NON_FOOT_BODIES near the ground).
- Links welded by fixed joints are merged into one DART body each (walking.urdf): 30
  bodies for the 35 dofs (base and 29 joints) instead of the URDF's 56 links, with the
  same masses, centres of mass and inertias; a merged link read by name (the pelvis, the
  soles) is a frame fixed on its body (`link_frame`). Each step then updates 30 bodies
  instead of 56 (measured: about 25 us less per step in the walk); only rounding differs
  (tests/test_model.py; the classroom walk's CoM stays within 2e-15 m of the unmerged
  one's).
- Joint damping: every actuated joint gets `joint_damping` (the URDF gives each 1 N m s/rad;
  WalkParams' default is that value). DART integrates it implicitly; the QP models it in
  that form (walking.joints).
- Contacts: DART's boxed-LCP constraint solver with one of two LCP solvers
  (`contact_solver`, CONTACT_SOLVERS). "dantzig" (the default, DART's own): the Dantzig
  pivoting solver, whose friction is a box |f_t,i| <= mu f_n per tangent axis (up to
  sqrt(2) mu) with f_n taken from the frictionless solve before the friction rows are
  added (dart/lcpsolver/dantzig/lcp.cpp, dSolveLCP: "all non-special constraints are
  solved for, then the lo and hi values for the special constraints are set"); the normal
  forces can still change, to zero too, afterwards, so it applies friction at contacts
  that carry no normal force (measured on `fast` over 3 m: 764 contact-ticks, up to
  76.8 N) and whole feet beyond the Coulomb cone (25 ticks, up to 1.34 mu). metrics.json
  and the app show both (walking.report, RESEARCH.md). "coulomb": DART's
  NsgsFrictionSolver with the Coulomb law, each contact's impulse inside the cone
  |f_t| <= mu f_n of the ground friction mu, solved contact by contact in Gauss-Seidel
  sweeps (at most 100; 96-99% of a walk's solves converge to 1e-5 m/s, the rest stop at
  the cap): none of either. It is not the default because seed-feasible walks worse on it
  (its CoM rises 24-26 mm above the plan in mid-swing, beyond the 25 mm the walk tests
  hold; 16.6 mm on dantzig, which lets its feet use up to 2.8 mu). Both keep DART's PGS
  solver as the fallback it uses when the first one fails.
- Joint position limits are end stops: DART enforces the URDF ranges (its joint-limit
  constraint, `setLimitEnforcement`), as a real iCub's mechanical stops and its firmware
  limits do. The QP keeps joints inside them too (walking.joints), so the stops act only
  where the controller's model and DART differ.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from dataclasses import dataclass

import dartpy as dart
import numpy as np

from walking import model as M
from walking import urdf
from walking.errors import ModelError
from walking.jit import compiled
from walking.observe import CONTACT_READING_FIELDS, FRICTION_READ_N, NO_NORMAL_FORCE_N
from walking.params import CONTACT_SOLVERS, GRAVITY_M_S2, TIME_STEP_S, WalkParams

# Centred on the origin; wider than twice the longest walk (WalkParams.distance <= 20 m),
# so no walk, straight or turning, forward or back, reaches an edge.
GROUND_SIZE_M = (50.0, 50.0, 0.1)
# Bodies whose origins near the ground mean a non-foot contact (a fall; the walker checks).
NON_FOOT_BODIES = ("l_hand", "r_hand", "l_lower_leg", "r_lower_leg", "root_link", "head",
                   "l_forearm", "r_forearm", "chest")


@contextlib.contextmanager
def _stderr_silenced():
    """Send the C-level stderr to /dev/null for the duration (DART's loader warnings)."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


@dataclass(frozen=True)
class FootContact:
    """Contact measured by DART on one foot: total world force and centre of pressure."""

    force_world_n: np.ndarray  # (3,)
    points_world_m: np.ndarray  # (k, 3)
    point_forces_world_n: np.ndarray  # (k, 3)

    @property
    def in_contact(self) -> bool:
        return self.force_world_n[2] > 1.0


def forces_on_robot(forces_world_n: np.ndarray, normals_world: np.ndarray) -> np.ndarray:
    """DART's contact forces turned to act on the robot, (k, 3) from (k, 3) each.

    DART reports each contact's force on its collisionObject1, as normal lambda_n / dt plus
    friction (ContactConstraint::applyImpulse, lambda_n >= 0), with the normal pointing
    into object 1. The robot stands on the ground, above it: it is object 1 exactly when
    the normal points up, and the force is negated when it points down (the robot is
    object 2). Read from the normal, not from the force's own vertical component: at a
    contact that carries friction but no normal force that component is zero up to
    rounding, its sign says nothing, and the friction would come out reversed about half
    the time (tests/test_sim.py)."""
    sign = np.where(normals_world[:, 2] >= 0.0, 1.0, -1.0)
    return forces_world_n * sign[:, None]


def sim_key(p: WalkParams) -> tuple[float, float, str]:
    """The parameters that make the simulated world (a new DartSim when they change)."""
    return p.ground_friction, p.joint_damping, p.contact_solver


class DartSim:
    """dartpy world with iCub and a ground box. The only object that touches dartpy."""

    @classmethod
    def for_params(cls, p: WalkParams) -> DartSim:
        """The world `p` asks for (sim_key)."""
        friction, damping, solver = sim_key(p)
        return cls(friction, damping, contact_solver=solver)

    def __init__(self, ground_friction: float = 1.0, joint_damping: float = 1.0,
                 merge_fixed_links: bool = True, contact_solver: str = "dantzig") -> None:
        """Args:
            ground_friction: Coulomb friction of the feet on the ground.
            joint_damping: viscous damping of every actuated joint [N m s/rad].
            merge_fixed_links: one body per rigid group of links (see the module
                docstring); False keeps one body per URDF link (tests compare the two).
            contact_solver: "coulomb" or "dantzig" (the module docstring).
        """
        if contact_solver not in CONTACT_SOLVERS:
            raise ModelError(f"contact_solver {contact_solver!r}: expected one of "
                             f"{list(CONTACT_SOLVERS)}")
        self.world = dart.simulation.World()
        self.world.setTimeStep(TIME_STEP_S)
        self.world.setGravity([0.0, 0.0, -GRAVITY_M_S2])
        loader = dart.utils.DartLoader()
        loader.addPackageDirectory("example-robot-data", str(M.share_dir()))
        with _stderr_silenced():
            # DART warns once per massless URDF frame link (l_sole, *_dh_frame, ...); they
            # carry no inertia in Pinocchio either.
            if merge_fixed_links:
                text, self.merged_links = urdf.merge_fixed_links(
                    urdf.without_geometry(M.urdf_path().read_text()))
                skel = loader.parseSkeletonString(
                    text, dart.common.Uri.createFromPath(str(M.urdf_path())))
            else:
                self.merged_links = {}
                skel = loader.parseSkeleton(str(M.urdf_path()))
        if skel is None:
            raise ModelError(f"DART could not parse {M.urdf_path()}")
        self.skel = skel
        self._link_frames: dict[str, dart.dynamics.Frame] = {}
        if skel.getNumDofs() != 35:
            raise ModelError(f"expected 35 DOFs in DART, got {skel.getNumDofs()}")
        self._setup_collision(ground_friction)
        self.contact_solver = contact_solver
        solver = self.world.getConstraintSolver()
        if contact_solver == "coulomb":
            # DART's own PGS stays the secondary solver (used if this one fails).
            solver.setBoxedLcpSolver(dart.constraint.NsgsFrictionSolver())
        for i in range(skel.getNumJoints()):
            joint = skel.getJoint(i)
            for k in range(joint.getNumDofs()):
                joint.setDampingCoefficient(k, joint_damping if i > 0 else 0.0)
                joint.setCoulombFriction(k, 0.0)
        self.enforce_joint_limits(True)
        self.world.addSkeleton(skel)
        self._ground = self._make_ground(ground_friction)
        self.world.addSkeleton(self._ground)
        pelvis = self.link_frame(M.PELVIS_FRAME)
        self._pelvis = pelvis if isinstance(pelvis, dart.dynamics.BodyNode) \
            else pelvis.getParentFrame()
        # Pushes act at the pelvis origin: where it is in its body (body axes).
        self._pelvis_offset_m = np.array(pelvis.getTransform(self._pelvis).translation())
        self._forces = np.zeros(skel.getNumDofs())  # generalized forces: base (none), joints
        self._reading = np.zeros(len(CONTACT_READING_FIELDS))  # contact_reading's row
        self._pending_force: np.ndarray | None = None
        self._push_steps_left = 0

    # --- construction ---
    def _setup_collision(self, friction: float) -> None:
        skel = self.skel
        for i in range(skel.getNumBodyNodes()):
            body = skel.getBodyNode(i)
            for shape_node in list(body.getShapeNodes()):
                if shape_node.hasCollisionAspect():
                    shape_node.removeCollisionAspect()
                    shape_node.removeDynamicsAspect()
        size = np.array([M.FOOT_X_MAX_M - M.FOOT_X_MIN_M, M.FOOT_Y_MAX_M - M.FOOT_Y_MIN_M,
                         M.FOOT_BOX_HEIGHT_M])
        # The box sits on the sole plane (sole-frame z in [0, height]).
        centre = M.foot_box_center_in_sole() + np.array([0, 0, M.FOOT_BOX_HEIGHT_M / 2])
        for side in M.SIDES:
            sole = self.link_frame(M.SOLE_FRAME[side])
            # The sole is welded to the foot; the box goes on the foot's body itself so
            # contacts are reported on the foot.
            foot = sole.getParentFrame()
            if not isinstance(foot, dart.dynamics.BodyNode):
                raise ModelError(f"the {side} sole's parent is not a DART body")
            sole_in_foot = sole.getTransform(foot)
            tf = dart.math.Isometry3()
            tf.set_translation(sole_in_foot.multiply(centre))
            tf.set_rotation(sole_in_foot.rotation())
            node = foot.createShapeNode(dart.dynamics.BoxShape(size), f"{side}_foot_box")
            node.setRelativeTransform(tf)
            node.createCollisionAspect()
            node.createDynamicsAspect().setFrictionCoeff(friction)

    @staticmethod
    def _make_ground(friction: float) -> dart.dynamics.Skeleton:
        ground = dart.dynamics.Skeleton("ground")
        _, body = ground.createWeldJointAndBodyNodePair()
        node = body.createShapeNode(dart.dynamics.BoxShape(np.array(GROUND_SIZE_M)), "ground")
        tf = dart.math.Isometry3()
        tf.set_translation([0.0, 0.0, -GROUND_SIZE_M[2] / 2])
        node.setRelativeTransform(tf)
        node.createCollisionAspect()
        node.createDynamicsAspect().setFrictionCoeff(friction)
        return ground

    def enforce_joint_limits(self, on: bool = True) -> None:
        """DART's end stops at the URDF position ranges: on from construction. Off only
        for experiments and tests that must see what the controller alone does."""
        for i in range(1, self.skel.getNumJoints()):
            joint = self.skel.getJoint(i)
            if joint.getNumDofs() > 0:
                joint.setLimitEnforcement(on)

    # --- state ---
    @property
    def time_s(self) -> float:
        return self.world.getTime()

    def set_state(self, q_pin: np.ndarray, v_pin: np.ndarray | None = None) -> None:
        R = M.base_rotation_from_q_pin(q_pin)
        self.skel.setPositions(M.q_pin_to_dart(q_pin))
        self.skel.setVelocities(np.zeros(35) if v_pin is None else M.v_pin_to_dart(v_pin, R))
        self.skel.resetAccelerations()
        self.skel.resetGeneralizedForces()
        self.world.setTime(0.0)
        # Forget the previous run's contacts (they would be read back before the next step).
        self.world.getConstraintSolver().clearLastCollisionResult()
        self._pending_force = None
        self._push_steps_left = 0

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in Pinocchio's conventions, read from DART."""
        return dart_to_pinocchio_state(self.skel.getPositions(),
                                               self.skel.getVelocities())

    # --- stepping ---
    def push(self, force_world_n: np.ndarray, duration_s: float = TIME_STEP_S) -> None:
        """Apply `force_world_n` at the pelvis origin for the next `duration_s` (an impulse
        of force x duration)."""
        self._pending_force = np.asarray(force_world_n, dtype=float)
        self._push_steps_left = max(1, int(round(duration_s / TIME_STEP_S)))

    def step(self, tau_actuated_nm: np.ndarray) -> None:
        self._forces[6:] = tau_actuated_nm
        self.skel.setForces(self._forces)
        pushing = self._push_steps_left > 0
        if pushing:
            self._pelvis.addExtForce(self._pending_force, self._pelvis_offset_m, False, True)
        self.world.step()
        if pushing:
            self._pelvis.clearExternalForces()
            self._push_steps_left -= 1

    # --- measurements ---
    def foot_contacts(self, foot_centres_world_m: dict[str, np.ndarray] | None = None
                      ) -> dict[str, FootContact]:
        """Contacts of the last step, per foot (world frame, force acting on the foot).

        Only the foot boxes collide, and only with the ground, so each contact is a foot
        touching the ground: it belongs to the nearer foot centre, and its force is turned
        to act on the foot by its normal (forces_on_robot). Pass the foot centres if they
        are known already.
        """
        if foot_centres_world_m is None:
            foot_centres_world_m = {s: self.foot_centre_world_m(s) for s in M.SIDES}
        contacts = self.world.getLastCollisionResult().getContacts()
        points = np.array([c.point for c in contacts]).reshape(-1, 3)
        forces = forces_on_robot(np.array([c.force for c in contacts]).reshape(-1, 3),
                                 np.array([c.normal for c in contacts]).reshape(-1, 3))
        d_left = np.sum((points[:, :2] - foot_centres_world_m["left"][:2]) ** 2, axis=1)
        d_right = np.sum((points[:, :2] - foot_centres_world_m["right"][:2]) ** 2, axis=1)
        left = d_left <= d_right
        out = {}
        for s, mask in (("left", left), ("right", ~left)):
            f = forces[mask]
            out[s] = FootContact(f.sum(axis=0), points[mask], f)
        return out

    def contact_reading(self, left_x_m: float, left_y_m: float, right_x_m: float,
                        right_y_m: float) -> np.ndarray:
        """The last step's contacts summed per foot, given the foot centres' x, y (the
        assignment of `foot_contacts`): a row in CONTACT_READING_FIELDS' order, refilled
        at every call. Each force f is split along its normal n: f_n = f . n is the normal
        force (lambda_n / dt, the same whichever body DART made object 1), the rest,
        turned to act on the robot (forces_on_robot), is friction."""
        # Python floats throughout (numpy scalars' arithmetic costs several times more).
        lx, ly, rx, ry = float(left_x_m), float(left_y_m), float(right_x_m), float(right_y_m)
        nl = nr = tlx = tly = tlz = trx = tr_y = trz = 0.0
        unloaded = 0
        unloaded_max = unloaded_sum = ratio_max = 0.0
        for c in self.world.getLastCollisionResult().getContacts():
            px, py, _ = c.point.tolist()
            fx, fy, fz = c.force.tolist()
            nx, ny, nz = c.normal.tolist()
            fn = fx * nx + fy * ny + fz * nz
            sign = 1.0 if nz >= 0.0 else -1.0
            tx, ty, tz = sign * (fx - fn * nx), sign * (fy - fn * ny), sign * (fz - fn * nz)
            ft = math.sqrt(tx * tx + ty * ty + tz * tz)
            if fn <= NO_NORMAL_FORCE_N:
                if ft > FRICTION_READ_N:
                    unloaded += 1
                    unloaded_sum += ft
                    unloaded_max = max(unloaded_max, ft)
            else:
                ratio_max = max(ratio_max, ft / fn)
            if (px - lx) ** 2 + (py - ly) ** 2 <= (px - rx) ** 2 + (py - ry) ** 2:
                nl += fn
                tlx += tx
                tly += ty
                tlz += tz
            else:
                nr += fn
                trx += tx
                tr_y += ty
                trz += tz
        row = self._reading
        row[:] = (nl, nr, tlx, tly, tlz, trx, tr_y, trz, unloaded, unloaded_max,
                  unloaded_sum, ratio_max)
        return row

    def vertical_forces_n(self, left_x_m: float, left_y_m: float, right_x_m: float,
                          right_y_m: float) -> tuple[float, float]:
        """The normal (on flat ground: vertical) contact force on each foot in the last
        step, (left, right) [N], given the foot centres' x, y (contact_reading's first
        two fields)."""
        row = self.contact_reading(left_x_m, left_y_m, right_x_m, right_y_m)
        return float(row[0]), float(row[1])

    def contact_solver_stats(self) -> dict[str, float] | None:
        """The coulomb solver's counts since this world was made (solves, converged,
        stopped at the sweep cap, failed (DART then used PGS), sweeps, the largest residual
        accepted); None for dantzig, which keeps none."""
        lcp = self.world.getConstraintSolver().getBoxedLcpSolver()
        if not hasattr(lcp, "getStats"):
            return None
        st = lcp.getStats()
        return {"solves": int(st.numSolves), "converged": int(st.numConverged),
                "stopped_at_sweep_cap": int(st.numAcceptedAtCap), "failed": int(st.numFailed),
                "sweeps": int(st.numIterations), "largest_residual": float(st.maxViolation)}

    def com_world_m(self) -> np.ndarray:
        """Whole-body CoM from DART."""
        return np.array(self.skel.getCOM())

    def link_frame(self, link_name: str) -> dart.dynamics.Frame:
        """The DART frame of a URDF link: its body, or for a link merged into another
        body a frame fixed on that body where the link was."""
        frame = self._link_frames.get(link_name)
        if frame is None:
            body = self.skel.getBodyNode(link_name)
            if body is not None:
                frame = body
            elif link_name in self.merged_links:
                host, T = self.merged_links[link_name]
                tf = dart.math.Isometry3()
                tf.set_translation(T[:3, 3])
                tf.set_rotation(T[:3, :3])
                frame = dart.dynamics.SimpleFrame(self.skel.getBodyNode(host), link_name, tf)
            else:
                raise ModelError(f"no link {link_name!r} in the simulated robot")
            self._link_frames[link_name] = frame
        return frame

    def body_transform(self, link_name: str) -> np.ndarray:
        """4x4 world transform of a URDF link (see link_frame)."""
        return self.link_frame(link_name).getWorldTransform().matrix()

    def foot_centre_world_m(self, side: str) -> np.ndarray:
        """World position of the centre of a foot's support rectangle, from DART."""
        sole = self.link_frame(M.SOLE_FRAME[side])
        return np.array(sole.getWorldTransform().multiply(M.foot_box_center_in_sole()))


# ---------------------------------------------------------------------------- compiled
# Below this rotation angle [rad] the base quaternion is the identity (walking.model).
_ROTVEC_ZERO_RAD = 1e-12


@compiled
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
