"""walking.sim's reading of DART's contacts: the force on the robot, split into its
normal force and its friction, whichever body DART made collision object 1."""

from types import SimpleNamespace

import numpy as np
import pytest

from walking.observe import CONTACT_READING_FIELDS
from walking.sim import DartSim, forces_on_robot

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
