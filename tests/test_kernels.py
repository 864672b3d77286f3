"""The compiled kernels (walking.jit's, beside their concepts) compute what the readable
numpy definitions do."""

import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import random_state
from walking import model as M
from walking import qp_kernels
from walking.contacts import contact_points_local, pyramid_mu
from walking.kinematics import Kinematics, contact_jacobian, symmetrize_upper
from walking.presets import PRESETS
from walking.qp import WholeBodyQP
from walking.references import FOOT_ROW, TOUCHDOWN_DESCENT_M_S
from walking.splines import hermite_evaluate, hermite_samples
from walking.tasks import log3
from walking.walker import Walker


def random_rotation(rng, angle_rad):
    axis = rng.normal(size=3)
    return pin.exp3(angle_rad * axis / np.linalg.norm(axis))


@pytest.mark.parametrize("angle_rad", [0.0, 1e-9, 1e-5, 1e-3, 0.3, 2.0, np.pi - 2e-3,
                                       np.pi - 1e-4, np.pi - 1e-7, np.pi])
def test_log3_matches_pinocchio(rng, angle_rad):
    for _ in range(20):
        R = random_rotation(rng, angle_rad)
        got = log3(R)
        assert np.linalg.norm(got) <= np.pi + 1e-12
        # Both are rotation vectors of R (at pi, w and -w are the same rotation).
        assert np.allclose(pin.exp3(got), R, atol=1e-9)
        if angle_rad < np.pi - 1e-3:
            assert np.allclose(got, pin.log3(R), atol=1e-9)


def test_contact_jacobian_by_finite_differences(robot, rng):
    """The contact points' world velocities are the rows of the contact Jacobian times v."""
    kin = Kinematics(robot)
    pts = contact_points_local()
    q, v = random_state(robot, rng)
    kin.update(q, v)
    frames = [robot.foot_frame_id[s] for s in M.SIDES]
    out = np.zeros((3 * len(pts) * 2, robot.nv))
    contact_jacobian(np.array([kin.jacobian(f) for f in frames]),
                             np.array([kin.rotation(f) for f in frames]), pts, out)
    h = 1e-6
    k_plus, k_minus = Kinematics(robot), Kinematics(robot)
    k_plus.update(pin.integrate(robot.model, q, v * h), v)
    k_minus.update(pin.integrate(robot.model, q, -v * h), v)
    velocity = np.concatenate([(k_plus.points_world(f, pts) - k_minus.points_world(f, pts))
                               .reshape(-1) / (2 * h) for f in frames])
    assert np.allclose(out @ v, velocity, atol=1e-6)


def walker_mid_walk(preset, ticks):
    w = Walker(PRESETS[preset])
    for _ in range(ticks):
        w.tick()
    return w


@pytest.mark.parametrize("sides", [("left", "right"), ("left",), ("right",)])
def test_reduced_qp_kernel_matches_numpy(robot, rng, sides):
    w = walker_mid_walk("classroom", 700)
    com_ref, foot_refs = w.references_now()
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


def test_symmetrize_upper(rng):
    A = rng.normal(size=(7, 7))
    expected = np.triu(A) + np.triu(A, 1).T
    symmetrize_upper(A)
    assert np.array_equal(A, expected)


def test_hermite_kernel_matches_basis(rng):
    control = rng.normal(size=(4, 3))
    T = 0.37
    for t in (-0.1, 0.0, 0.1, 0.2, T, 0.5):
        got = hermite_evaluate(control, T, t)
        if t < 0 or t > T:
            assert np.array_equal(got[0], control[0 if t < 0 else 2])
            assert not got[1:].any()
            continue
        s = t / T
        basis = np.array([[2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2,
                           s**3 - s**2],
                          [6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s,
                           3 * s**2 - 2 * s],
                          [12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2]])
        expected = basis @ control * np.array([[1.0], [1 / T], [1 / T**2]])
        assert np.allclose(got, expected, atol=1e-12)
    ts = np.linspace(-0.1, 0.5, 13)
    assert np.allclose(hermite_samples(control, T, ts),
                       [hermite_evaluate(control, T, t) for t in ts])


def test_foot_vertical_forces_match_foot_contacts():
    w = walker_mid_walk("classroom", 1100)  # single support: both feet and their contacts
    for _ in range(300):
        w.tick()
        feet = {s: w.kin.position(w.robot.foot_frame_id[s]) for s in M.SIDES}
        fast = dict(zip(M.SIDES, w.sim.vertical_forces_n(
            feet["left"][0], feet["left"][1], feet["right"][0], feet["right"][1]),
            strict=True))
        full = w.sim.foot_contacts(feet)
        for s in M.SIDES:
            assert fast[s] == pytest.approx(full[s].force_world_n[2], rel=1e-12, abs=1e-9)


def test_tracked_frames_match_pinocchio(robot, rng):
    kin = Kinematics(robot)
    for _ in range(3):
        q, v = random_state(robot, rng)
        kin.update(q, v)
        data = kin.data
        for i, fid in enumerate(kin.tracked_frame_ids):
            assert np.array_equal(kin.frame_placements[i], data.oMf[fid].homogeneous)
            J = pin.getFrameJacobian(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            assert np.allclose(kin.jacobian(fid), J, atol=1e-12)
            a = pin.getFrameClassicalAcceleration(robot.model, data, fid,
                                                  pin.LOCAL_WORLD_ALIGNED).vector
            assert np.allclose(kin.drift(fid), a, atol=1e-10 * max(1.0, np.abs(a).max()))


def test_log_row_kernel_follows_the_recorder_layout(rng):
    from walking.fsm import Phase
    from walking.recorder import Recorder

    log = Recorder(3)
    v = {k: rng.normal(size=3) for k in ("com_des", "com", "left_des", "left", "right_des",
                                         "right")}
    tau = rng.normal(size=3)
    q_state, v_state = rng.normal(size=7 + 3), rng.normal(size=6 + 3)  # base, then 3 joints
    from walking.footsteps import yaw_rotation

    placements = np.tile(np.eye(4), (4, 1, 1))
    placements[0, :3, :3], placements[1, :3, :3] = yaw_rotation(0.3), yaw_rotation(-2.0)
    desired = np.array([yaw_rotation(0.25), yaw_rotation(1.5), np.eye(3), np.eye(3)])
    log.append(0.25, Phase.DSP, v["com_des"], v["com"], {"left": v["left_des"],
               "right": v["right_des"]}, {"left": v["left"], "right": v["right"]},
               {"left": 12.5, "right": 3.25}, 87.5, "HELD", 4, q_state, v_state, tau,
               placements, desired)
    a = log.arrays()
    assert a["left_yaw"][0] == pytest.approx(0.3) and a["right_yaw"][0] == pytest.approx(-2.0)
    assert a["left_yaw_des"][0] == pytest.approx(0.25)
    assert a["right_yaw_des"][0] == pytest.approx(1.5)
    assert np.array_equal(a["q_base"][0], q_state[:7])
    for k, x in v.items():
        assert np.array_equal(a[k][0], x)
    assert a["t"][0] == 0.25 and a["phase"][0] == Phase.DSP.value
    assert a["f_left_z"][0] == 12.5 and a["f_right_z"][0] == 3.25
    assert a["qp_solve_us"][0] == 87.5 and a["qp_status"][0] == "HELD"
    assert a["qp_iterations"][0] == 4 and np.array_equal(a["tau"][0], tau)
    assert np.array_equal(a["q_joints"][0], q_state[7:])
    assert np.array_equal(a["dq_joints"][0], v_state[6:])


def test_contact_jacobian_same_with_or_without_tracked_frames(robot, rng):
    q, v = random_state(robot, rng)
    tracked, untracked = Kinematics(robot), Kinematics(robot, tracked_frame_ids=())
    tracked.update(q, v)
    untracked.update(q, v)
    for sides in (("left", "right"), ("right",)):
        qp = WholeBodyQP(robot, sides)
        assert np.allclose(qp.contact_jacobian(tracked), qp.contact_jacobian(untracked),
                           atol=1e-12)


def test_reference_rows_are_the_plans_at_the_phase_time():
    """The walker's per-tick references (walking.references.walking_references, read from
    each phase's samples) are its plans evaluated at the phase time, in every phase kind,
    and the swing foot's descends while it waits for touchdown."""
    w = Walker(PRESETS["classroom"], log=False)
    kinds = set()

    def check():
        rows = w.references.fill(w.phase_time)
        plan = w.phase_plan
        if w.phase_time >= plan.spec.duration_s:
            return  # a phase is over at its duration (the next tick starts the next one)
        np.testing.assert_allclose(rows[0:3], np.array(plan.com.evaluate(w.phase_time)),
                                   atol=1e-9, err_msg=f"{w.spec.phase} {w.phase_time}")
        side = plan.spec.phase.swing_side
        if side is not None:
            row = FOOT_ROW[side]
            np.testing.assert_allclose(rows[row:row + 3],
                                       np.array(plan.swing.evaluate(w.phase_time)),
                                       atol=1e-9, err_msg=f"{w.spec.phase} {w.phase_time}")

    for _ in range(2600):  # stand, DSPs and both swings
        w.tick()
        check()
        kinds.add(w.spec.phase.value)
    assert {"stand", "dsp", "ssp_left", "ssp_right"} <= kinds
    while w.spec.phase.swing_side is None:
        w.tick()
    for t in (0.0, 0.5 * w.spec.duration_s, w.spec.duration_s - 0.001):
        w.phase_time = t
        check()
    end = np.array(w.phase_plan.swing.evaluate(w.spec.duration_s).position)
    w.phase_time = w.spec.duration_s + 0.03  # overdue, descending toward touchdown
    row = FOOT_ROW[w.spec.phase.swing_side]
    rows = w.references.fill(w.phase_time)
    np.testing.assert_allclose(rows[row], end - [0.0, 0.0, 0.03 * TOUCHDOWN_DESCENT_M_S],
                               atol=1e-12)
    assert np.array_equal(rows[row + 1], [0.0, 0.0, -TOUCHDOWN_DESCENT_M_S])
    assert np.array_equal(rows[row + 2], [0.0, 0.0, 0.0])


def test_qp_subproblem_and_expansion_match_numpy(rng):
    n, n_eq, n_in = 11, 2, 9
    H, A, C = rng.normal(size=(n, n)), rng.normal(size=(n_eq, n)), rng.normal(size=(n_in, n))
    g, lower, upper = rng.normal(size=n), rng.normal(size=n_in), rng.normal(size=n_in)
    variables = np.array([0, 1, 2, 3, 4, 8, 9, 10])
    rows = np.array([1, 2, 7, 8])
    out = [np.zeros((8, 8)), np.zeros(8), np.zeros((n_eq, 8)), np.zeros((4, 8)),
           np.zeros(4), np.zeros(4)]
    qp_kernels.qp_subproblem(H, g, A, C, lower, upper, variables, rows, *out)
    expected = [H[np.ix_(variables, variables)], g[variables], A[:, variables],
                C[np.ix_(rows, variables)], lower[rows], upper[rows]]
    for got, want in zip(out, expected, strict=True):
        assert np.array_equal(got, want)
    x_sub = rng.normal(size=8)
    x_sub[-1] = 0.5  # point 1's f_z (x[10])
    x = np.full(n, 9.0)
    total = qp_kernels.expand_solution(x_sub, variables, x)
    want = np.zeros(n)
    want[variables] = x_sub
    assert np.array_equal(x, want) and total == pytest.approx(x_sub.sum())


def test_points_to_keep_holds_rejoined_points_in():
    x = np.zeros(9)  # first_force 3: point 0 at x[3:6], point 1 at x[6:9]
    x[5] = 2e-3  # point 0 carries 2 mN; point 1 nothing
    held_in, keep = np.array([0, 2]), np.zeros(2, dtype=bool)
    seen = []
    for _ in range(3):
        qp_kernels.points_to_keep(x, 3, 1e-3, held_in, keep)
        seen.append((held_in.tolist(), keep.tolist()))
    assert seen == [([0, 1], [True, True]), ([0, 0], [True, True]),
                    ([0, 0], [True, False])]


def test_unloaded_point_check_matches_numpy(rng):
    """The kernel's optimality test at held points against the same test in numpy, on
    random data where some points pass and some fail."""
    n, n_eq, first_force, mu = 12, 3, 3, 0.5
    rays = np.array([[mu, mu, 1.0], [-mu, mu, 1.0], [-mu, -mu, 1.0], [mu, -mu, 1.0]])
    outcomes = set()
    for _ in range(200):
        H, A = rng.normal(size=(n, n)), rng.normal(size=(n_eq, n))
        C = rng.normal(size=(10, n))
        g, x, y = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n_eq)
        rows = np.array([0, 3, 4, 9])
        z_sub = rng.normal(size=4)
        unloaded = np.array([0, 2])
        x[first_force + 3 * unloaded[:, None] + np.arange(3)] = 0.0
        loaded = np.zeros(3, dtype=bool)
        held_in = np.zeros(3, dtype=np.int64)
        count = qp_kernels.unloaded_points_violating(H, g, A, C, x, y, z_sub, rows, first_force,
                                                  unloaded, rays, 1e-6, loaded, held_in, 5)
        z = np.zeros(10)
        z[rows] = z_sub
        grad = H @ x + g + A.T @ y + C.T @ z
        for p in unloaded:
            gp = grad[first_force + 3 * p: first_force + 3 * p + 3]
            fails = bool((rays @ gp < -1e-6 * np.abs(rays).sum(1)).any())
            assert loaded[p] == fails
            assert held_in[p] == (5 if fails else 0)  # a failed point is held in
            outcomes.add(fails)
        assert count == loaded.sum()
    assert outcomes == {True, False}
