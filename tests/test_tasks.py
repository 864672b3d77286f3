"""Finite-difference checks of every task Jacobian and drift term."""

import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import random_state
from walking.contacts import contact_points_local
from walking.kinematics import Kinematics
from walking.tasks import critically_damped_kd

H = 1e-6


def frame_ids(robot):
    return [robot.foot_frame_id["left"], robot.foot_frame_id["right"], robot.chest_frame_id,
            robot.pelvis_frame_id]


def test_frame_and_com_jacobians_and_drifts(robot, rng):
    kin = Kinematics(robot)
    for _ in range(3):
        q, v = random_state(robot, rng)
        kin.update(q, v)
        q_plus = pin.integrate(robot.model, q, v * H)
        q_minus = pin.integrate(robot.model, q, -v * H)
        k_plus, k_minus = Kinematics(robot), Kinematics(robot)
        k_plus.update(q_plus, v)
        k_minus.update(q_minus, v)
        # CoM: d com/dt = J v ; d2 com/dt2 (dv = 0) = drift
        assert np.allclose((k_plus.com - k_minus.com) / (2 * H), kin.J_com @ v, atol=1e-6)
        assert np.allclose((k_plus.J_com @ v - k_minus.J_com @ v) / (2 * H), kin.com_drift,
                           atol=1e-4)
        for fid in frame_ids(robot):
            J = kin.jacobian(fid)
            dp = (k_plus.position(fid) - k_minus.position(fid)) / (2 * H)
            assert np.allclose(dp, J[:3] @ v, atol=1e-6)
            dR = pin.log3(k_plus.rotation(fid) @ k_minus.rotation(fid).T) / (2 * H)
            assert np.allclose(dR, J[3:] @ v, atol=1e-5)
            # drift = d/dt (J v) at dv = 0, linear (classical) and angular
            dJv = (k_plus.jacobian(fid) @ v - k_minus.jacobian(fid) @ v) / (2 * H)
            assert np.allclose(dJv, kin.drift(fid), atol=1e-4)


def test_contact_point_jacobians(robot, rng):
    kin = Kinematics(robot)
    pts = contact_points_local()
    q, v = random_state(robot, rng)
    kin.update(q, v)
    fid = robot.foot_frame_id["left"]
    Jp = kin.point_jacobians(fid, pts)
    k_plus, k_minus = Kinematics(robot), Kinematics(robot)
    k_plus.update(pin.integrate(robot.model, q, v * H), v)
    k_minus.update(pin.integrate(robot.model, q, -v * H), v)
    d = (k_plus.points_world(fid, pts) - k_minus.points_world(fid, pts)) / (2 * H)
    assert np.allclose(d.reshape(-1), Jp @ v, atol=1e-6)


def test_mass_matrix_symmetric_and_matches_crba(robot, rng):
    kin = Kinematics(robot)
    q, v = random_state(robot, rng)
    kin.update(q, v)
    assert np.allclose(kin.M, kin.M.T)
    M = pin.crba(robot.model, robot.model.createData(), q)
    assert np.allclose(np.triu(M), np.triu(kin.M))
    assert np.allclose(kin.h, pin.rnea(robot.model, robot.model.createData(), q, v,
                                       np.zeros(robot.nv)))


@pytest.mark.parametrize("kp", [0.0, 1.0, 100.0])
def test_critical_damping(kp):
    kd = critically_damped_kd(kp)
    assert kd * kd == pytest.approx(4 * kp)
