import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import random_state
from walking import model as M
from walking.sim import DartSim, dart_to_pinocchio_state


def test_model_sizes(robot):
    assert robot.nq == 36 and robot.nv == 35 and robot.na == 29
    assert abs(robot.mass_kg - 28.347) < 1e-3


def test_state_round_trips(robot, rng):
    """Pinocchio -> DART (walking.model) -> Pinocchio (the loop's kernel) is the identity,
    at rotations near zero and near pi too."""
    for k in range(24):
        q, v = random_state(robot, rng)
        if k % 4 == 0:  # near-degenerate rotations of the base
            angle = (0.0, 1e-13, np.pi - 1e-9)[k // 4 % 3]
            axis = rng.normal(size=3)
            q[3:7] = pin.Quaternion(pin.exp3(angle * axis / np.linalg.norm(axis))).coeffs()
        R = M.base_rotation_from_q_pin(q)
        q_back, v_back = dart_to_pinocchio_state(M.q_pin_to_dart(q),
                                                         M.v_pin_to_dart(v, R))
        # q and -q are the same rotation
        assert np.allclose(pin.difference(robot.model, q, q_back), 0, atol=1e-10)
        assert np.allclose(v_back, v, atol=1e-10)


def test_dart_and_pinocchio_agree_on_poses_and_velocities(robot, rng):
    sim = DartSim()
    data = robot.model.createData()
    for _ in range(5):
        q, v = random_state(robot, rng)
        sim.set_state(q, v)
        pin.forwardKinematics(robot.model, data, q, v)
        pin.updateFramePlacements(robot.model, data)
        for name in ("l_sole", "r_sole", "chest", "root_link"):
            fid = robot.model.getFrameId(name)
            T_dart = sim.body_transform(name)
            assert np.allclose(T_dart, data.oMf[fid].homogeneous, atol=1e-9), name
            body = sim.link_frame(name)  # a body, or a frame on the body it was merged into
            v_pin = pin.getFrameVelocity(robot.model, data, fid,
                                         pin.LOCAL_WORLD_ALIGNED).vector
            assert np.allclose(body.getLinearVelocity(), v_pin[:3], atol=1e-9), name
            assert np.allclose(body.getAngularVelocity(), v_pin[3:], atol=1e-9), name
        q2, v2 = sim.state()
        assert np.allclose(pin.difference(robot.model, q, q2), 0, atol=1e-10)
        assert np.allclose(v2, v, atol=1e-10)
        assert np.allclose(sim.com_world_m(), pin.centerOfMass(robot.model, data, q), atol=1e-9)


def test_standing_configuration(robot):
    q = M.standing_configuration(robot, 0.06, 0.47)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    for side, y in (("left", 0.06), ("right", -0.06)):
        placement = data.oMf[robot.foot_frame_id[side]]
        assert np.allclose(placement.translation, [0, y, 0], atol=1e-5)
        assert np.allclose(placement.rotation, np.eye(3), atol=1e-5)
    assert np.allclose(pin.centerOfMass(robot.model, data, q), [0, 0, 0.47], atol=1e-5)
    knee = q[7 + M.joint_index(robot, "l_knee")]
    assert knee < -0.3  # bent, not hyperextended


def test_merged_fixed_links_simulate_the_same_robot(robot, rng):
    full = DartSim(merge_fixed_links=False)
    merged = DartSim()
    assert merged.skel.getNumBodyNodes() < full.skel.getNumBodyNodes()
    assert merged.skel.getNumDofs() == full.skel.getNumDofs()
    assert merged.skel.getMass() == pytest.approx(full.skel.getMass(), rel=1e-14)
    q = M.standing_configuration(robot, 0.06, 0.47)  # feet on the ground: contacts
    for sim in (full, merged):
        sim.set_state(q)
    assert np.allclose(merged.com_world_m(), full.com_world_m(), atol=1e-14)
    steps_in_contact = 0
    for _ in range(200):
        tau = rng.normal(scale=0.5, size=robot.na)  # [N m]
        full.step(tau)
        merged.step(tau)
        steps_in_contact += len(full.world.getLastCollisionResult().getContacts()) >= 4
    assert steps_in_contact >= 150  # the contact solver was part of the comparison
    # The same motion up to rounding (the robot falls over meanwhile).
    assert np.allclose(merged.skel.getPositions(), full.skel.getPositions(), atol=1e-11)
    assert np.allclose(merged.skel.getVelocities(), full.skel.getVelocities(), atol=1e-9)
    for side in M.SIDES:
        assert np.allclose(merged.foot_centre_world_m(side), full.foot_centre_world_m(side),
                           atol=1e-10)
