"""The compiled kernels (walking.kernels) compute what the readable numpy definitions do."""

import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import random_state
from walking import kernels
from walking import model as M
from walking.contacts import contact_points_local, pyramid_mu
from walking.kinematics import Kinematics
from walking.presets import PRESETS
from walking.qp import WholeBodyQP
from walking.tasks import stack_terms
from walking.walker import Walker


def random_rotation(rng, angle_rad):
    axis = rng.normal(size=3)
    return pin.exp3(angle_rad * axis / np.linalg.norm(axis))


@pytest.mark.parametrize("angle_rad", [0.0, 1e-9, 1e-5, 1e-3, 0.3, 2.0, np.pi - 2e-3,
                                       np.pi - 1e-4, np.pi - 1e-7, np.pi])
def test_log3_matches_pinocchio(rng, angle_rad):
    for _ in range(20):
        R = random_rotation(rng, angle_rad)
        got = kernels.log3(R)
        assert np.linalg.norm(got) <= np.pi + 1e-12
        # Both are rotation vectors of R (at pi, w and -w are the same rotation).
        assert np.allclose(pin.exp3(got), R, atol=1e-9)
        if angle_rad < np.pi - 1e-3:
            assert np.allclose(got, pin.log3(R), atol=1e-9)


def test_contact_jacobian_matches_point_jacobians(robot, rng):
    kin = Kinematics(robot)
    pts = contact_points_local()
    q, v = random_state(robot, rng)
    kin.update(q, v)
    frames = [robot.foot_frame_id[s] for s in M.SIDES]
    out = np.zeros((3 * len(pts) * 2, robot.nv))
    kernels.contact_jacobian(np.array([kin.jacobian(f) for f in frames]),
                             np.array([kin.rotation(f) for f in frames]), pts, out)
    expected = np.vstack([kin.point_jacobians(f, pts) for f in frames])
    assert np.allclose(out, expected, atol=1e-12)


def walker_mid_walk(preset, ticks):
    w = Walker(PRESETS[preset])
    for _ in range(ticks):
        w.tick()
    return w


@pytest.mark.parametrize("ticks", [0, 700, 1100])  # standing, double support, single support
def test_walking_tasks_match_task_terms(ticks):
    w = walker_mid_walk("classroom", ticks)
    com_ref, foot_refs = w._references()
    stack = w.task_stack(com_ref, foot_refs)
    terms = w.task_terms(com_ref, foot_refs)
    reference = stack_terms(terms)  # all weights are positive on this preset
    assert np.allclose(stack.jacobian, reference.jacobian, atol=1e-12)
    assert np.allclose(stack.target, reference.target, rtol=1e-10, atol=1e-9)
    assert np.array_equal(stack.sqrt_weight, reference.sqrt_weight)
    errors = np.concatenate([t.error for t in terms])
    assert np.allclose(w.tasks.error, errors, atol=1e-12)


@pytest.mark.parametrize("sides", [("left", "right"), ("left",), ("right",)])
def test_reduced_qp_kernel_matches_numpy(robot, rng, sides):
    w = walker_mid_walk("classroom", 700)
    com_ref, foot_refs = w._references()
    stack = w.task_stack(com_ref, foot_refs)
    qp = WholeBodyQP(robot, sides)
    p = w.params
    qp.solve(w.kin, stack, pyramid_mu(p.mu, p.cone), p.regularization, True)
    kin, r, nv, f0 = w.kin, p.regularization, robot.nv, qp._f0
    Jc = qp.contact_jacobian(kin)
    W = stack.jacobian * stack.sqrt_weight[:, None]
    t = stack.target * stack.sqrt_weight
    B = np.hstack([kin.M[M.NV_BASE:], -Jc[:, M.NV_BASE:].T])
    H = np.zeros((qp.n, qp.n))
    H[:nv, :nv] = W.T @ W
    H += r * np.eye(qp.n) + r * B.T @ B
    g = np.zeros(qp.n)
    g[:nv] = -W.T @ t
    g += r * B.T @ kin.h[M.NV_BASE:]
    A = np.hstack([kin.M[:M.NV_BASE], -Jc[:, :M.NV_BASE].T])
    assert np.allclose(qp._H, H, rtol=1e-12, atol=1e-9)
    assert np.allclose(qp._g, g, rtol=1e-12, atol=1e-9)
    assert np.allclose(qp._A, A, atol=1e-12)
    assert np.allclose(qp._b, -kin.h[:M.NV_BASE], atol=1e-12)
    assert np.allclose(qp._B, B, atol=1e-12)
    tau_max = robot.effort_limit_nm
    assert np.allclose(qp._l_tau, -tau_max - kin.h[M.NV_BASE:], atol=1e-12)
    assert np.allclose(qp._u_tau, tau_max - kin.h[M.NV_BASE:], atol=1e-12)
    assert f0 == nv
