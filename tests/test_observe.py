"""What the page is given to draw (walking.observe, the snapshot) against the backend's
own numbers: DART's contacts, the logged references, the QP solver."""

import numpy as np
import pytest

from walking.contacts import pyramid_mu
from walking.observe import centre_of_pressure, planned_zmp, slip_ratios
from walking.params import TIME_STEP_S
from walking.presets import PRESETS
from walking.qp import ACTIVE_TOLERANCE, WholeBodyQP
from walking.sim import GRAVITY_M_S2
from walking.walker import Walker


@pytest.fixture(scope="module")
def walking_now():
    """seed-feasible 0.6 s in: single support, ankles working, some corners unloaded."""
    w = Walker(PRESETS["seed-feasible"])
    for _ in range(600):
        w.tick()
    return w


def _dart_contacts(w):
    """DART's contact points and the forces on the robot, read straight from DART: the
    force acts on collision object 1, so it is negated where that is the ground."""
    points, forces = [], []
    for c in w.sim.world.getLastCollisionResult().getContacts():
        f = np.array(c.force)
        body = c.collisionObject1.getShapeFrame().asShapeNode().getBodyNodePtr()
        robot_first = body.getSkeleton().getName() == w.sim.skel.getName()
        points.append(np.array(c.point))
        forces.append(f if robot_first else -f)
    return np.array(points), np.array(forces)


def test_centre_of_pressure_is_the_force_weighted_mean_of_darts_contacts(walking_now):
    snap = walking_now.snapshot()
    points, forces = _dart_contacts(walking_now)
    expected = (points[:, :2] * forces[:, 2:3]).sum(axis=0) / forces[:, 2].sum()
    assert snap.cop is not None
    assert np.allclose(snap.cop[:2], expected, atol=1e-12) and snap.cop[2] == 0.0
    assert centre_of_pressure(np.zeros((0, 3)), np.zeros((0, 3))) is None


def test_slip_ratio_is_the_measured_tangential_over_mu_normal(walking_now):
    snap = walking_now.snapshot()
    _, forces = _dart_contacts(walking_now)
    mu = walking_now.params.mu
    expected = np.hypot(forces[:, 0], forces[:, 1]) / (mu * forces[:, 2])
    assert np.allclose(np.sort(snap.slip_ratio), np.sort(expected), rtol=1e-9)
    assert np.allclose(slip_ratios(np.array([[3.0, 4.0, 10.0]]), 0.5), [1.0])


def test_planned_zmp_is_the_cart_table_formula_on_the_logged_reference():
    """The snapshot's ZMP against c - (c_z / g) c_ddot, with c_ddot the central second
    difference of the logged CoM reference (exact for the cubic segments)."""
    w = Walker(PRESETS["classroom"])
    while not (w.spec.phase.value == "dsp" and w.phase_time > 0.3):
        w.tick()
    snap = w.snapshot()  # the reference of the next tick
    for _ in range(2):
        w.tick()
    c = w.log.arrays()["com_des"]
    assert np.allclose(c[-2], snap.com_des, atol=1e-15)
    acc = (c[-1] - 2 * c[-2] + c[-3]) / TIME_STEP_S ** 2
    expected = c[-2, :2] - c[-2, 2] / GRAVITY_M_S2 * acc[:2]
    assert np.allclose(snap.zmp_plan[:2], expected, atol=1e-6)
    assert np.abs(snap.zmp_plan[:2] - c[-2, :2]).max() > 1e-4  # the CoM accelerates here
    assert np.allclose(planned_zmp(np.array([0.0, 0.0, 0.5]), np.array([9.81, 0.0, 0.0]),
                                   9.81), [-0.5, 0.0, 0.0])


def _counts_from_the_solvers_result(qp):
    """Rows at a bound, by kind, recounted from proxsuite's own result of the last solve
    (the subproblem it solved: its rows, C, bounds and x), plus the four faces of each
    point that solve held at zero force."""
    sub = qp._last
    x = sub.solver.qp.results.x
    Cx = sub.C @ x
    at = (np.abs(Cx - sub.upper) <= ACTIVE_TOLERANCE) | (np.abs(Cx - sub.lower) <= ACTIVE_TOLERANCE)
    rows = sub.rows[at]
    n_f, first_joint = qp.n_friction, qp.n_friction + qp.na
    return {"friction": int(np.count_nonzero(rows < n_f)) + 4 * len(sub.unloaded),
            "torque": int(np.count_nonzero((rows >= n_f) & (rows < first_joint))),
            "joint": int(np.count_nonzero(rows >= first_joint))}


def test_active_constraint_counts_match_the_solver(walking_now):
    """The QP panel's counts equal a recount from proxsuite's own result of the same
    solve, tick after tick. The whole QP solved alone at the same state (every point in)
    binds the same torque and joint rows but for the odd row at its bound to within the
    solver's tolerance, and the same faces but for one point's four: a corner the walker's
    QP holds at zero force (it carried at most 1 mN) may carry a fraction of a millinewton
    in the whole QP's solution, off its faces by more than the tolerance."""
    w = walking_now
    p = w.params
    ticks = exact = nonzero = 0
    for _ in range(200):
        w.tick()
        qp = w.qp_now
        counts = w.snapshot().qp.active
        assert counts == _counts_from_the_solvers_result(qp)
        whole = WholeBodyQP(w.robot, qp.contact_sides, drop_unloaded_points=False)
        whole.solve(w.kin, w.tasks.stack, pyramid_mu(p.mu, p.cone), p.regularization,
                    p.torque_limits, p.joint_limits, p.joint_damping)
        expected = whole.active_constraints()
        slack = {"friction": 4, "torque": 1, "joint": 1}
        assert all(abs(counts[k] - expected[k]) <= slack[k] for k in counts), \
            (counts, expected)
        ticks += 1
        exact += counts == expected
        nonzero += sum(counts.values()) > 0
    assert exact >= 0.8 * ticks and nonzero > 100
