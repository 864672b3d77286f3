"""The joints' damping and limits (walking.joints) against DART's physics and their own
definitions: accelerations DART produces, a joint driven into its limit, the bounds'
guarantees."""

import numpy as np
import pinocchio as pin
import pytest

from walking import model as M
from walking.joints import (
    JOINT_BRAKE_RAD_S2,
    acceleration_bounds,
    damped_dynamics,
    violation_rad,
)
from walking.params import TIME_STEP_S, WalkParams
from walking.presets import PRESETS
from walking.sim import DartSim

DT = TIME_STEP_S


@pytest.fixture(scope="module")
def robot():
    return M.load_robot_model()


def test_walk_damping_default_is_the_urdf_value(robot):
    assert np.all(robot.damping_nms_rad == WalkParams().joint_damping)


def _dart_step(sim, tau):
    """DART's accelerations over one step from its state under tau, and the contact forces
    it applied (points, forces in world axes)."""
    q0, v0 = sim.state()
    sim.step(tau)
    _, v1 = sim.state()
    contacts = sim.foot_contacts()
    points = np.vstack([contacts[s].points_world_m for s in M.SIDES])
    forces = np.vstack([contacts[s].point_forces_world_n for s in M.SIDES])
    return q0, v0, (v1 - v0) / DT, points, forces


def _contact_jacobian(robot, q, points):
    """Linear Jacobians (3k, nv), LOCAL_WORLD_ALIGNED, of world points on the feet."""
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobians(model, data, q)
    rows = []
    for p in points:
        # the nearer sole's joint carries the point
        side = min(M.SIDES, key=lambda s: np.linalg.norm(
            data.oMi[model.frames[robot.sole_frame_id[s]].parentJoint].translation[:2] - p[:2]))
        jid = model.frames[robot.sole_frame_id[side]].parentJoint
        J = pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)
        rows.append(J[:3] - pin.skew(p - data.oMi[jid].translation) @ J[3:])
    return np.vstack(rows) if rows else np.zeros((0, robot.nv))


@pytest.mark.parametrize("where", ["in the air", "standing"])
@pytest.mark.parametrize("damping", [0.0, 1.0])
def test_damped_dynamics_are_darts(robot, where, damping):
    """M' dv + h' = S u + J'^T f with (M', h', J') from damped_dynamics reproduces the
    accelerations DART integrates, with the contact forces DART applied."""
    from walking.walker import Walker

    rng = np.random.default_rng(3)
    tau = rng.normal(0.0, 0.3, robot.na)
    if where == "in the air":
        sim = DartSim(joint_damping=damping)
        q = M.standing_configuration(robot, 0.06, 0.47)
        q[2] += 0.5
        v = np.zeros(robot.nv)
        v[6:] = rng.normal(0.0, 1.0, robot.na)
        sim.set_state(q, v)
    else:  # standing under control for 50 ms: the feet in steady contact
        walker = Walker(PRESETS["classroom"].replace(distance=0.0, joint_damping=damping))
        for _ in range(50):
            walker.tick()
        sim = walker.sim
        tau = walker.last_solution.tau_nm + tau
    q0, v0, a_dart, points, forces = _dart_step(sim, tau)
    assert (len(points) > 0) == (where == "standing")
    model, data = robot.model, robot.model.createData()
    Mass = pin.crba(model, data, q0).copy()
    Mass = np.triu(Mass) + np.triu(Mass, 1).T
    h = pin.nonLinearEffects(model, data, q0, v0).copy()
    Jc = _contact_jacobian(robot, q0, points)
    M_d, h_d, Jc_d = np.zeros_like(Mass), np.zeros_like(h), np.zeros_like(Jc)
    damped_dynamics(Mass, h, v0, Jc, damping, DT, M_d, h_d, Jc_d)
    a_model = np.linalg.solve(M_d, np.r_[np.zeros(6), tau] - h_d + Jc_d.T @ forces.ravel())
    # Joints only: DART's base velocity is in other axes, and (v1 - v0) / dt of a local
    # base velocity is not its derivative.
    scale = np.abs(a_dart[6:]).max()
    assert np.abs(a_model[6:] - a_dart[6:]).max() < 1e-6 * scale + 1e-6
    if damping > 0:  # the undamped model misses DART's motion: the test can fail
        a_plain = np.linalg.solve(Mass, np.r_[np.zeros(6), tau] - h + Jc.T @ forces.ravel())
        assert np.abs(a_plain[6:] - a_dart[6:]).max() > 1e3 * (1e-6 * scale + 1e-6)


def _bounds(robot, q, v):
    lo, up = np.zeros(robot.na), np.zeros(robot.na)
    acceleration_bounds(q, v, robot.lower_position_rad, robot.upper_position_rad,
                        robot.velocity_limit_rad_s, JOINT_BRAKE_RAD_S2, DT, lo, up)
    return lo, up


def test_bounds_are_consistent_and_keep_the_joint_stoppable(robot):
    """For random states (inside and a little beyond the ranges): lower <= upper; the
    velocity after a step at either bound is within the velocity limit; and a joint that
    takes the upper bound and then brakes at JOINT_BRAKE_RAD_S2 (DART's integrator) never
    passes its upper limit, nor the lower one from the lower bound."""
    rng = np.random.default_rng(0)
    lo_q, up_q, v_max = robot.lower_position_rad, robot.upper_position_rad, \
        robot.velocity_limit_rad_s
    for _ in range(200):
        q = rng.uniform(lo_q - 0.002, up_q + 0.002)
        v = rng.normal(0.0, 3.0, robot.na)
        lo, up = _bounds(robot, q, v)
        assert np.all(lo <= up)
        for a, limit, sign in ((up, up_q, 1.0), (lo, lo_q, -1.0)):
            v1 = v + a * DT
            assert np.all(np.abs(v1) <= v_max + 1e-9)
            q1 = q + v1 * DT
            start = np.maximum(sign * q, sign * limit)  # a joint beyond may not go further
            # brake from (q1, v1) with at most JOINT_BRAKE_RAD_S2 until the joint stops
            qb, vb = q1.copy(), v1.copy()
            for _ in range(2000):
                moving_out = sign * vb > 0
                vb = np.where(moving_out, vb - sign * np.minimum(
                    JOINT_BRAKE_RAD_S2 * DT, np.abs(vb)), vb)
                qb = qb + vb * DT
                assert np.all(sign * qb <= np.maximum(start, sign * limit) + 1e-9)
                if not moving_out.any():
                    break


def test_bounds_far_from_the_limits_leave_the_joint_free(robot):
    """Mid-range and slow, a joint may accelerate by hundreds of rad/s^2 either way: the
    bounds bind only near a limit."""
    q = 0.5 * (robot.lower_position_rad + robot.upper_position_rad)
    lo, up = _bounds(robot, q, np.zeros(robot.na))
    assert np.all(lo < -500.0) and np.all(up > 500.0)


def test_violation_is_the_distance_beyond_the_range(robot):
    lo_q, up_q = robot.lower_position_rad, robot.upper_position_rad
    q = 0.5 * (lo_q + up_q)
    q[0], q[1] = up_q[0] + 0.01, lo_q[1] - 0.02
    out = violation_rad(q, lo_q, up_q)
    assert out[0] == pytest.approx(0.01) and out[1] == pytest.approx(0.02)
    assert np.all(out[2:] == 0.0)


@pytest.mark.slow
def test_a_joint_driven_into_its_limit_stops_there(robot):
    """Standing, the posture task pulls l_shoulder_pitch 0.5 rad past its upper limit
    (strongly). With DART's end stops off, only the QP's joint bounds can hold it: it
    comes to rest at the limit, within 1 mrad. Without them it goes past: the bounds are
    what holds it."""
    from walking.walker import Walker

    joint = M.joint_index(robot, "l_shoulder_pitch")
    upper = robot.upper_position_rad[joint]
    reached = {}
    for limits in (True, False):
        params = PRESETS["classroom"].replace(distance=0.0, w_posture=10.0, kp_posture=100.0,
                                              joint_limits=limits)
        w = Walker(params)
        w.sim.enforce_joint_limits(False)
        w.q0[M.NQ_BASE + joint] = upper + 0.5
        peak = -np.inf
        for _ in range(1500):
            w.tick()
            peak = max(peak, w.kin.q[M.NQ_BASE + joint])
        assert not w.fell, w.fall_reason
        reached[limits] = (peak, w.kin.q[M.NQ_BASE + joint], w.kin.v[M.NV_BASE + joint])
    peak, final, speed = reached[True]
    assert peak <= upper + 1e-3
    assert final == pytest.approx(upper, abs=2e-3) and abs(speed) < 0.01
    assert reached[False][0] > upper + 0.1
