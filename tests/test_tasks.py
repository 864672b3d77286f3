"""Finite-difference checks of every task Jacobian and drift term."""

import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import random_state
from walking import model as M
from walking.errors import ModelError, TaskError
from walking.kinematics import Kinematics
from walking.model import joint_index
from walking.tasks import Task, TaskRows, critically_damped_kd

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


# How far along the motion each finite difference looks [s]: small enough for the
# second-order path, large enough for double precision.
H_PATH_S = 1e-4


def _along(robot, q, v, dv, s_values):
    """Kinematics at q(s) = q + s v + s^2 / 2 dv (Pinocchio's integration): a motion that
    has velocity v and acceleration dv at s = 0."""
    out = []
    for s in s_values:
        k = Kinematics(robot)
        k.update(pin.integrate(robot.model, q, s * v + 0.5 * s * s * dv), v)
        out.append(k)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("ticks", [0, 700, 1100])  # standing, double support, single support
def test_each_walking_task_asks_for_its_pd_acceleration(ticks):
    """Moving with a dv that meets a task block's rows exactly, the task's point or frame
    accelerates (finite differences of the kinematics along that motion) as the PD law
    with feed-forward says: a = a_ref + Kp e + Kd (v_ref - v), e the position error or
    log3(R_d R^T), v from the same finite differences. A turning walk, so the feet's and
    the pelvis' angular references are not zero."""
    from walking.presets import PRESETS
    from walking.walker import Walker

    w = Walker(PRESETS["classroom"].replace(turn_deg=40.0))
    for _ in range(ticks):
        w.tick()
    robot, kin = w.robot, w.kin
    q, v = kin.q.copy(), kin.v.copy()
    com_ref, foot_refs = w.references_now()
    stack = w.task_stack(com_ref, foot_refs)
    p = w.params
    h = H_PATH_S
    frames = {"left_foot": (0, robot.foot_frame_id["left"], foot_refs["left"]),
              "right_foot": (1, robot.foot_frame_id["right"], foot_refs["right"]),
              "chest": (2, robot.chest_frame_id, None), "pelvis": (3, robot.pelvis_frame_id,
                                                                   None)}
    kd = {n: critically_damped_kd(k) for n, k in (("com", p.kp_com), ("foot", p.kp_foot),
                                                   ("orientation", p.kp_orientation),
                                                   ("posture", p.kp_posture))}
    for name, rows in w.tasks.blocks.items():
        J, target = stack.jacobian[rows], stack.target[rows]
        dv = np.linalg.lstsq(J, target, rcond=None)[0]
        assert np.allclose(J @ dv, target, atol=1e-9)  # the block is met exactly
        k_m2, k_m1, k_0, k_p1, k_p2 = _along(robot, q, v, dv, (-2 * h, -h, 0.0, h, 2 * h))
        if name == "posture":
            q_a = q[M.NQ_BASE:]
            expected = p.kp_posture * (w.q0[M.NQ_BASE:] - q_a) - kd["posture"] * v[M.NV_BASE:]
            assert np.allclose(dv[M.NV_BASE:], expected, atol=1e-9)
            continue
        checks = []
        if name == "com":
            x = [k.com for k in (k_m1, k_0, k_p1)]
            checks.append((x, com_ref, p.kp_com, kd["com"]))
        else:
            index, fid, ref = frames[name]
            kp_rot = p.kp_foot if ref is not None else p.kp_orientation
            kd_rot = kd["foot"] if ref is not None else kd["orientation"]
            if ref is not None:
                x = [k.position(fid) for k in (k_m1, k_0, k_p1)]
                checks.append((x, ref, p.kp_foot, kd["foot"]))
            # angular velocity at -h, 0, +h from the rotations around them
            R = [k.rotation(fid) for k in (k_m2, k_m1, k_0, k_p1, k_p2)]
            omega = [pin.log3(R[i + 1] @ R[i - 1].T) / (2 * h) for i in (1, 2, 3)]
            alpha = (omega[2] - omega[0]) / (2 * h)
            R_des = w.references.rotations[index]
            omega_ref, alpha_ref = w.references.angular[index]
            error = pin.log3(R_des @ R[2].T)
            expected = alpha_ref + kp_rot * error + kd_rot * (omega_ref - omega[1])
            assert np.allclose(alpha, expected, rtol=1e-4, atol=1e-3 * (1 + np.abs(
                expected).max())), name
        for x, ref, kp, kd_lin in checks:
            velocity = (x[2] - x[0]) / (2 * h)
            acceleration = (x[2] - 2 * x[1] + x[0]) / (h * h)
            expected = ref.acceleration + kp * (ref.position - x[1]) + kd_lin * (
                ref.velocity - velocity)
            assert np.allclose(acceleration, expected, rtol=1e-4,
                               atol=1e-3 * (1 + np.abs(expected).max())), name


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


# ---------------------------------------------------------------- tasks of one's own
class _Rows(Task):
    def __init__(self, rows, name="mine"):
        self.name, self._rows = name, rows

    def rows(self, kin):
        return self._rows


@pytest.fixture(scope="module")
def walker_tasks():
    from walking.presets import PRESETS
    from walking.walker import Walker

    return Walker(PRESETS["classroom"].replace(distance=0.0), log=False)


@pytest.mark.parametrize("rows, message", [
    (TaskRows(np.zeros((1, 34)), np.zeros(1), 1.0), "jacobian has shape (1, 34)"),
    (TaskRows(np.zeros(35), np.zeros(1), 1.0), "jacobian has shape (35,)"),
    (TaskRows(np.zeros((2, 35)), np.zeros(1), 1.0), "acceleration has 1 rows"),
    (TaskRows(np.zeros((1, 35)), np.array([np.nan]), 1.0), "NaN or inf"),
    (TaskRows(np.zeros((1, 35)), np.zeros(1), -1.0), "weight -1.0"),
    (TaskRows(np.zeros((1, 35)), np.zeros(1), float("nan")), "weight nan"),
    ((np.zeros((1, 35)), np.zeros(1)), "expected TaskRows"),
])
def test_a_wrong_task_gets_one_clear_line(walker_tasks, rows, message):
    w = walker_tasks
    w.extra_tasks = (_Rows(rows),)
    w.extra_rows = (0,)
    try:
        with pytest.raises(TaskError) as err:
            w.tick()
    finally:
        w.extra_tasks, w.extra_rows = (), ()
    text = str(err.value)
    assert message in text and "'mine'" in text and "\n" not in text


def test_a_task_without_rows_is_refused_at_once():
    from walking.presets import PRESETS
    from walking.walker import Walker

    with pytest.raises(TaskError, match="has no rows"):
        Walker(PRESETS["classroom"], extra_tasks=[object()])


def test_an_unknown_joint_name_lists_the_joints(robot):
    with pytest.raises(ModelError, match="does not exist. Available: .*l_shoulder_pitch"):
        joint_index(robot, "l_shoulder_pich")


def test_an_extra_task_enters_the_qp_and_its_residual_is_reported(walker_tasks):
    """A task asking l_shoulder_pitch for 100 rad/s^2 moves the QP's dv toward it (it does
    not without the task), and the QP panel's residuals name it."""
    w = walker_tasks
    w.reset()
    j = joint_index(w.robot, "l_shoulder_pitch")
    J = np.zeros((1, w.robot.nv))
    J[0, 6 + j] = 1.0
    w.tick()
    without = w.last_solution.dv[6 + j]
    w.reset()
    w.extra_tasks, w.extra_rows = (_Rows(TaskRows(J, np.array([100.0]), 10.0), "push"),), (0,)
    try:
        w.tick()
        with_task = w.last_solution.dv[6 + j]
        residuals = w.snapshot().qp.residuals
    finally:
        w.extra_tasks, w.extra_rows = (), ()
        w.reset()
    assert abs(without) < 5.0 and with_task > 50.0
    assert "push" in residuals and residuals["push"] == pytest.approx(
        10.0 * (with_task - 100.0) ** 2, rel=1e-6)
