import numpy as np
import pytest

from walking import model as M
from walking.contacts import pyramid_mu
from walking.errors import QPError
from walking.kinematics import Kinematics
from walking.qp import QP_MAX_ITER, QP_MAX_ITER_IN, WholeBodyQP
from walking.tasks import TaskStack, WalkingTasks

MU = pyramid_mu(0.7, "inner")


@pytest.fixture(scope="module")
def standing(robot):
    q = M.standing_configuration(robot, 0.06, 0.47)
    kin = Kinematics(robot)
    rng = np.random.default_rng(7)
    kin.update(q, rng.normal(scale=0.05, size=robot.nv))
    return q, kin


GAINS = (100.0, 100.0, 100.0, 10.0)  # CoM, feet, orientations, posture [1/s^2]
WEIGHTS = (10.0, 100.0, 100.0, 1.0, 0.0, 0.01)  # CoM, feet, chest, pelvis (off), posture


def tasks_for(robot, kin, q0, com_offset=(0.0, 0.0, 0.0)):
    """The walker's tasks (walking.tasks.WalkingTasks): the CoM to com_offset from
    (0, 0, 0.47), the feet, chest and pelvis held where they are, the posture q0."""
    references = np.zeros((9, 3))
    references[0] = np.array([0.0, 0.0, 0.47]) + np.array(com_offset)
    references[3] = kin.position(robot.foot_frame_id["left"])
    references[6] = kin.position(robot.foot_frame_id["right"])
    rotations = np.array([kin.rotation(f) for f in (robot.foot_frame_id["left"],
                                                    robot.foot_frame_id["right"],
                                                    robot.chest_frame_id, robot.pelvis_frame_id)])
    stack = WalkingTasks(kin).update_rows(references, rotations, q0, GAINS, WEIGHTS,
                                          np.zeros((4, 2, 3)))
    return TaskStack(stack.jacobian.copy(), stack.target.copy(), stack.sqrt_weight.copy())


@pytest.mark.parametrize("sides", [("left", "right"), ("left",), ("right",)])
def test_reduced_qp_equals_full_qp(robot, standing, sides):
    q0, kin = standing
    terms = tasks_for(robot, kin, q0, com_offset=(0.01, 0.02, 0.0))
    full = WholeBodyQP(robot, sides, eliminate_torques=False).solve(kin, terms, MU, 1e-6, True)
    red = WholeBodyQP(robot, sides, eliminate_torques=True).solve(kin, terms, MU, 1e-6, True)
    # Same minimizer up to the solver's tolerance (QP_EPS_ABS on a problem whose forces are
    # hundreds of newtons): agreement to 1e-5 relative.
    scale_f = np.abs(full.forces_n).max()
    assert np.allclose(full.forces_n, red.forces_n, atol=1e-5 * scale_f)
    assert np.allclose(full.tau_nm, red.tau_nm, atol=1e-5 * scale_f)
    assert np.allclose(full.dv, red.dv, atol=1e-5 * np.abs(full.dv).max())


@pytest.mark.parametrize("eliminate", [True, False])
def test_solution_satisfies_dynamics_friction_and_limits(robot, standing, eliminate):
    q0, kin = standing
    qp = WholeBodyQP(robot, ("left", "right"), eliminate_torques=eliminate)
    sol = qp.solve(kin, tasks_for(robot, kin, q0, (0.0, 0.03, 0.0)), MU, 1e-6, True)
    Jc = qp.contact_jacobian(kin)
    tau_full = np.r_[np.zeros(6), sol.tau_nm]
    residual = kin.M @ sol.dv + kin.h - tau_full - Jc.T @ sol.forces_n.reshape(-1)
    assert np.abs(residual).max() < 1e-3
    f = sol.forces_n
    assert (f[:, 2] >= -1e-6).all()
    assert (np.abs(f[:, 0]) <= MU * f[:, 2] + 1e-5).all()
    assert (np.abs(f[:, 1]) <= MU * f[:, 2] + 1e-5).all()
    assert (np.abs(sol.tau_nm) <= robot.effort_limit_nm + 1e-5).all()
    assert f[:, 2].sum() == pytest.approx(robot.mass_kg * 9.81, rel=0.2)


def test_torque_limits_bind_when_asked_for_too_much(robot, standing):
    q0, kin = standing
    terms = tasks_for(robot, kin, q0, (0.0, 0.0, 0.3))  # a violent jump
    qp = WholeBodyQP(robot, ("left", "right"))
    limited = qp.solve(kin, terms, MU, 1e-6, True)
    free = WholeBodyQP(robot, ("left", "right")).solve(kin, terms, MU, 1e-6, False)
    assert (np.abs(limited.tau_nm) <= robot.effort_limit_nm + 1e-5).all()
    assert (np.abs(free.tau_nm) > robot.effort_limit_nm + 1e-3).any()


def test_nan_data_raises(robot, standing):
    q0, kin = standing
    tasks = tasks_for(robot, kin, q0)
    tasks.target[:3] = np.nan
    with pytest.raises(QPError) as err:
        WholeBodyQP(robot, ("left",)).solve(kin, tasks, MU, 1e-6, True)
    assert err.value.status == "NON_FINITE"


def test_extreme_weights_still_finite_or_raise(robot, standing):
    q0, kin = standing
    terms = tasks_for(robot, kin, q0, (0.0, 0.5, 0.0))
    heavy = TaskStack(terms.jacobian, terms.target, terms.sqrt_weight * 1e4)  # weights x 1e8
    try:
        sol = WholeBodyQP(robot, ("right",)).solve(kin, heavy, MU, 1e-9, True)
    except QPError as err:
        assert err.status
    else:
        assert np.isfinite(sol.tau_nm).all()
        assert (np.abs(sol.tau_nm) <= robot.effort_limit_nm + 1e-4).all()


def test_contradictory_constraints_raise(robot, standing, monkeypatch):
    """Bounds that cannot hold together (a friction face both >= 1 kN and <= 0 N) give a
    QPError within the bounded iterations, never a solution."""
    from walking import contacts

    def impossible(mu_tilde, n_points):
        C, lower, upper = friction_pyramid_original(mu_tilde, n_points)
        lower = lower.copy()
        upper = upper.copy()
        lower[0::4] = 1000.0  # f_x - mu f_z >= 1000 N ...
        upper[0::4] = 0.0  # ... and <= 0 N
        return C, lower, upper

    friction_pyramid_original = contacts.friction_pyramid
    monkeypatch.setattr("walking.qp.friction_pyramid", impossible)
    q0, kin = standing
    qp = WholeBodyQP(robot, ("left", "right"))
    with pytest.raises(QPError) as err:
        qp.solve(kin, tasks_for(robot, kin, q0), MU, 1e-6, True)
    assert err.value.status != "SOLVED"
    # bounded by the solver's iteration limits, not by how long it is let run
    info = qp._qp.results.info
    # (proxsuite counts each outer iteration and its inner ones)
    assert info.iter_ext <= QP_MAX_ITER and info.iter <= QP_MAX_ITER * (QP_MAX_ITER_IN + 1)


def test_unloaded_points_left_out_give_the_whole_qps_solution():
    """Along a walk, the QP that leaves out the unloaded corners ends at the whole QP's
    optimum: both are compared with the whole QP solved to 1e-10 (the walk's solves stop
    at 1e-6) on states where corners were left out."""
    from walking.presets import PRESETS
    from walking.walker import Walker

    w = Walker(PRESETS["classroom"], log=False)
    p = w.params
    mu = pyramid_mu(p.mu, p.cone)
    left_out = 0
    for tick in range(2500):
        w.tick()
        if tick % 50:
            continue
        tasks = w.task_stack(*w.references_now())
        sides = w.spec.phase.support_sides
        exact_qp = WholeBodyQP(w.robot, sides, drop_unloaded_points=False)
        exact_qp._qp.settings.eps_abs = 1e-10
        exact = exact_qp.solve(w.kin, tasks, mu, p.regularization, p.torque_limits)
        qp = WholeBodyQP(w.robot, sides)
        qp.solve(w.kin, tasks, mu, p.regularization, p.torque_limits)  # predicts the loads
        sol = qp.solve(w.kin, tasks, mu, p.regularization, p.torque_limits)
        left_out += len(qp._last.unloaded)
        assert np.abs(sol.dv - exact.dv).max() < 1e-4
        assert np.abs(sol.tau_nm - exact.tau_nm).max() < 0.2
        assert np.abs(sol.forces_n - exact.forces_n).max() < 2.0
    assert left_out >= 20  # the comparison covered solves with corners left out


def test_a_loaded_point_wrongly_left_out_is_put_back(robot, standing):
    """Standing on both feet every corner carries weight; a solve told to leave out the
    left foot's corners must find that out and end at the whole QP's optimum (compared
    with it solved to 1e-10, within what the walk's 1e-6 solves reach: the split of the
    weight among the corners is set only by the 1e-6 regularization)."""
    q0, kin = standing
    terms = tasks_for(robot, kin, q0)
    exact_qp = WholeBodyQP(robot, ("left", "right"), drop_unloaded_points=False)
    exact_qp._qp.settings.eps_abs = 1e-10
    exact = exact_qp.solve(kin, terms, MU, 1e-6, True)
    assert (exact.forces_n[:4, 2] > 1.0).all()
    qp = WholeBodyQP(robot, ("left", "right"))
    qp._loaded[:4] = False  # the left foot's corners
    sol = qp.solve(kin, terms, MU, 1e-6, True)
    assert len(qp._last.unloaded) == 0  # all back in
    assert np.abs(sol.dv - exact.dv).max() < 1e-5
    assert np.abs(sol.tau_nm - exact.tau_nm).max() < 0.2
    assert np.abs(sol.forces_n - exact.forces_n).max() < 2.0


@pytest.mark.parametrize("damping", [1.0, 2.0])
def test_the_damped_qp_predicts_darts_step(robot, damping):
    """The QP's dynamics are DART's: at a state in the air (no contact force to differ),
    the joint accelerations dv the QP solves for are the ones DART integrates when it
    applies the QP's torques for one step, with DART damping every joint by `damping`
    (walking.joints.damped_dynamics; its end stops off, as they are no part of the QP's
    dynamics). The same QP told the joints are undamped misses DART's step by far more:
    the comparison can fail."""
    from walking.params import TIME_STEP_S
    from walking.sim import DartSim

    q = M.standing_configuration(robot, 0.06, 0.47)
    q[2] += 0.5
    rng = np.random.default_rng(5)
    v = np.zeros(robot.nv)
    v[6:] = rng.normal(0.0, 1.0, robot.na)
    kin = Kinematics(robot)
    kin.update(q, v)
    sim = DartSim(joint_damping=damping)
    sim.enforce_joint_limits(False)
    predicted, scale = {}, {}
    for model_damping in (damping, 0.0):
        qp = WholeBodyQP(robot, ())
        sol = qp.solve(kin, tasks_for(robot, kin, q), MU, 1e-6, True, True, model_damping)
        sim.set_state(q, v)
        sim.step(sol.tau_nm)
        _, v_next = sim.state()
        # Joints only: DART's base velocity is in other axes (walking.joints' test).
        predicted[model_damping] = np.abs((v_next[6:] - v[6:]) / TIME_STEP_S - sol.dv[6:]).max()
        scale[model_damping] = np.abs(sol.dv[6:]).max()
        assert scale[model_damping] > 10.0  # the joints do accelerate [rad/s^2]
    assert predicted[damping] < 1e-6 * scale[damping]
    assert predicted[0.0] > 1e3 * 1e-6 * scale[damping]
