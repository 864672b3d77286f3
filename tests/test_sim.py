"""walking.sim's reading of DART's contacts: the force on the robot, split into its
normal force and its friction, whichever body DART made collision object 1; and the
contact solvers it offers."""

from types import SimpleNamespace

import numpy as np
import pytest

from walking import model as M
from walking.errors import ModelError
from walking.observe import CONTACT_READING_FIELDS
from walking.params import TIME_STEP_S, WalkParams
from walking.presets import PRESETS
from walking.sim import DartSim, forces_on_robot, sim_key

FIELD = {name: i for i, name in enumerate(CONTACT_READING_FIELDS)}


@pytest.fixture(scope="module")
def sim():
    return DartSim()


def _dart_contact(point, normal, force):
    """A contact as dartpy gives it (numpy arrays; only what walking.sim reads)."""
    return SimpleNamespace(point=np.array(point, float), normal=np.array(normal, float),
                           force=np.array(force, float))


def _reported(monkeypatch, sim, contacts):
    """Make `sim`'s world report `contacts` as the last step's."""
    result = SimpleNamespace(getContacts=lambda: contacts)
    monkeypatch.setattr(sim, "world", SimpleNamespace(getLastCollisionResult=lambda: result))


FEET = {"left": np.array([0.05, 0.06, 0.0]), "right": np.array([0.05, -0.06, 0.0])}


def test_friction_at_zero_normal_force_reads_with_the_right_sign(monkeypatch, sim):
    """DART makes the ground collision object 1 (its normal points down, into the
    ground) and reports the force on it: normal lambda_n / dt + friction. At a contact
    with lambda_n = 0 the force is friction alone and its vertical component is exactly
    0, as DART's tangent basis has none: the force on the foot is the opposite one. A
    loaded contact beside it reads as before."""
    unloaded = _dart_contact([0.10, 0.06, 0.0], [0.0, 0.0, -1.0], [8.0, -3.0, 0.0])
    loaded = _dart_contact([0.0, 0.06, 0.0], [0.0, 0.0, -1.0], [2.0, 1.0, -100.0])
    right = _dart_contact([0.05, -0.06, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 50.0])
    _reported(monkeypatch, sim, [unloaded, loaded, right])
    feet = sim.foot_contacts(FEET)
    assert np.allclose(feet["left"].point_forces_world_n, [[-8.0, 3.0, 0.0],
                                                           [-2.0, -1.0, 100.0]])
    assert np.allclose(feet["left"].force_world_n, [-10.0, 2.0, 100.0])
    # a contact where the robot is object 1 (normal up) is read as it is
    assert np.allclose(feet["right"].point_forces_world_n, [[-1.0, 0.0, 50.0]])
    row = sim.contact_reading(*FEET["left"][:2], *FEET["right"][:2])
    assert row[FIELD["normal_left"]] == pytest.approx(100.0)
    assert row[FIELD["normal_right"]] == pytest.approx(50.0)
    assert np.allclose(row[FIELD["friction_left_x"]:FIELD["friction_left_z"] + 1],
                       [-10.0, 2.0, 0.0])
    assert np.allclose(row[FIELD["friction_right_x"]:FIELD["friction_right_z"] + 1],
                       [-1.0, 0.0, 0.0])
    assert row[FIELD["unloaded_friction_contacts"]] == 1
    assert row[FIELD["unloaded_friction_max"]] == pytest.approx(np.hypot(8.0, 3.0))
    assert row[FIELD["contact_ratio_max"]] == pytest.approx(np.hypot(2.0, 1.0) / 100.0)
    assert sim.vertical_forces_n(*FEET["left"][:2], *FEET["right"][:2]) == \
        pytest.approx((100.0, 50.0))


def test_forces_on_robot_follow_the_normal_not_the_force(rng):
    """Any force (friction of either sign, a normal part or none) is turned by the sign of
    its normal's vertical component alone."""
    forces = rng.normal(size=(50, 3))
    normals = np.zeros((50, 3))
    normals[:, 2] = np.where(rng.random(50) < 0.5, -1.0, 1.0)
    out = forces_on_robot(forces, normals)
    assert np.array_equal(out, forces * normals[:, 2:3])


def _dart_forces_on_robot(sim):
    """The contact forces on the robot read the long way: DART's force on collision
    object 1, negated when that body is not the robot's (by name)."""
    out = []
    for c in sim.world.getLastCollisionResult().getContacts():
        body = c.collisionObject1.getShapeFrame().asShapeNode().getBodyNodePtr()
        robot_first = body.getSkeleton().getName() == sim.skel.getName()
        out.append(np.array(c.force) * (1.0 if robot_first else -1.0))
    return np.array(out).reshape(-1, 3)


@pytest.mark.slow
def test_contact_forces_close_newton_on_darts_state_at_unloaded_friction():
    """On `fast` with DART's dantzig solver (which applies friction at contacts carrying
    no normal force): at every tick, the contact forces on the robot as walking.sim reads
    them, plus gravity, equal the rate of change of DART's linear momentum (within 1 N:
    the whole walk's residual is 0.09 N RMS; over two ticks after one without any contact
    force), and they are the forces read the long way (by collision object). At ticks
    with friction at a contact without normal force, the vertical-component rule of the
    old reading misses Newton by several newtons."""
    from walking.walker import Walker

    w = Walker(PRESETS["fast"].replace(contact_solver="dantzig"))
    sim = w.sim
    mass = sim.skel.getMass()
    gravity = np.array([0.0, 0.0, -9.81])
    momentum = mass * np.array(sim.skel.getCOMLinearVelocity())
    unloaded_ticks, old_misses, flights = 0, [], 0
    after_flight = None  # the residual of a tick without contact force, carried
    while sim.time_s < 1.05:
        w.tick()
        new_momentum = mass * np.array(sim.skel.getCOMLinearVelocity())
        rate = (new_momentum - momentum) / TIME_STEP_S - mass * gravity
        momentum = new_momentum
        feet = sim.foot_contacts()
        forces = np.vstack([feet[s].point_forces_world_n for s in M.SIDES])
        residual = rate - forces.sum(axis=0)
        if after_flight is not None:
            # A tick without any contact force shows a residual of about 2 N, which the
            # next tick takes back (DART's state over the two steps, measured): Newton
            # holds over the two.
            residual = residual + after_flight
            after_flight = None
        elif not np.abs(forces).any():
            flights += 1
            after_flight = residual
            continue
        assert np.abs(residual).max() < 1.0
        long_way = _dart_forces_on_robot(sim)
        assert np.allclose(np.sort(forces, axis=0), np.sort(long_way, axis=0), atol=1e-12)
        if sim.contact_reading(0, 0.06, 0, -0.06)[FIELD["unloaded_friction_max"]] > 5.0:
            unloaded_ticks += 1
            raw = np.array([c.force for c in sim.world.getLastCollisionResult().getContacts()])
            raw[raw[:, 2] < 0] *= -1.0  # the old reading
            old_misses.append(np.abs(rate - raw.sum(axis=0)).max())
    assert unloaded_ticks >= 3  # the case was met
    assert min(old_misses) > 5.0
    assert flights <= 5


@pytest.mark.slow
def test_the_coulomb_solver_keeps_every_contact_inside_the_cone():
    """With the coulomb solver, no contact carries friction without a normal force and
    none goes beyond |f_t| <= mu f_n of the ground (to 1e-9), over the same stretch of
    `fast` where dantzig (the default) does both (the test above)."""
    from walking.walker import Walker

    assert PRESETS["fast"].contact_solver == "dantzig"
    p = PRESETS["fast"].replace(contact_solver="coulomb")
    w = Walker(p)
    worst = 0.0
    while w.sim.time_s < 1.05:
        w.tick()
        row = w.sim.contact_reading(0, 0.06, 0, -0.06)
        assert row[FIELD["unloaded_friction_contacts"]] == 0
        worst = max(worst, row[FIELD["contact_ratio_max"]])
    assert worst <= p.ground_friction * (1 + 1e-9)
    assert worst > 0.5 * p.ground_friction  # friction was used
    stats = w.sim.contact_solver_stats()
    assert stats["solves"] > 1000 and stats["failed"] == 0


def test_the_contact_solver_is_part_of_the_world():
    p = WalkParams()
    assert sim_key(p.replace(contact_solver="coulomb")) != sim_key(p)
    assert DartSim().contact_solver_stats() is None  # dantzig keeps none
    with pytest.raises(ModelError):
        DartSim(contact_solver="nope")
