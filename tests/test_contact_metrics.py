"""metrics.json's account of DART's contacts (walking.contact_metrics) on logs made
up tick by tick, and on a real walk's log."""

import numpy as np
import pytest

from walking.contact_metrics import contact_metrics, lift_offs
from walking.observe import CONTACT_READING_FIELDS

FIELD = {name: i for i, name in enumerate(CONTACT_READING_FIELDS)}


def _log(rows):
    """A contacts log and its phases from (phase, normal_left, normal_right, friction_left,
    extras) rows; extras sets other fields by name."""
    contacts = np.zeros((len(rows), len(CONTACT_READING_FIELDS)))
    phases = []
    for k, (phase, left, right, friction_left, extras) in enumerate(rows):
        contacts[k, FIELD["normal_left"]] = left
        contacts[k, FIELD["normal_right"]] = right
        contacts[k, FIELD["friction_left_x"]] = friction_left
        for name, value in extras.items():
            contacts[k, FIELD[name]] = value
        phases.append(phase)
    return contacts, np.array(phases)


def test_flights_lift_offs_and_bounces_are_counted():
    """Row 0 precedes any step (not counted). One swing of the left foot: its planned
    lift-off, a touchdown that bounces once (a second lift-off), and one tick with no force
    on either foot (the right foot's lift-off: a third)."""
    contacts, phases = _log([
        ("stand", 0.0, 0.0, 0.0, {}),  # before the first step
        ("stand", 140.0, 140.0, 0.0, {}),
        ("dsp", 140.0, 140.0, 0.0, {}),
        ("ssp_left", 0.0, 280.0, 0.0, {}),  # lift-off
        ("ssp_left", 0.0, 0.0, 0.0, {}),  # flight: the right foot too
        ("ssp_left", 0.0, 290.0, 0.0, {}),
        ("ssp_left", 20.0, 270.0, 0.0, {}),  # touchdown
        ("ssp_left", 0.0, 280.0, 0.0, {}),  # bounce
        ("dsp", 30.0, 250.0, 0.0, {}),
    ])
    m = contact_metrics(contacts, phases, 1.0)
    assert m["flight_ticks"] == 1
    assert m["swings"] == 1
    assert m["lift_offs"] == 3 and m["extra_lift_offs"] == 2
    assert m["lift_offs_per_swing"] == 3.0


def test_lift_offs_and_short_losses_of_one_foot():
    """A swing's lift-off, a touchdown that bounces (back within 20 ms: short), a loaded
    foot dropping out for one tick (short), then a foot whose force flickers between 0 and
    a hundredth of a newton (never on the ground again: nothing)."""
    normal = np.concatenate([
        np.full(10, 100.0), np.zeros(100),  # stance, then the swing: a lift-off
        [20.0], np.zeros(5), np.full(50, 300.0),  # touchdown, bounce (short), stance
        [0.0], np.full(30, 300.0),  # a one-tick dropout (short)
        np.linspace(300.0, 0.5, 20), np.tile([0.0, 0.01], 10)])  # unloading, flicker
    assert lift_offs(normal) == (4, 2)  # the unloading to zero is the fourth


def test_friction_beyond_coulomb_and_without_normal_force():
    """A foot beyond the cone counts; one exactly on its edge (a sliding foot) does not,
    nor one whose normal force is too small for its ratio to mean anything; friction at
    unloaded contacts is summed into an impulse."""
    contacts, phases = _log([
        ("stand", 0.0, 0.0, 0.0, {}),
        ("dsp", 100.0, 100.0, 120.0, {"contact_ratio_max": 1.3}),  # beyond: 1.2
        ("dsp", 100.0, 100.0, 100.0, {}),  # on the edge
        ("dsp", 0.5, 100.0, 50.0, {}),  # 0.5 N: no ratio
        ("dsp", 100.0, 100.0, 0.0, {"unloaded_friction_contacts": 2,
                                    "unloaded_friction_max": 30.0,
                                    "unloaded_friction_sum": 40.0}),
        ("dsp", 100.0, 100.0, 0.0, {"unloaded_friction_contacts": 1,
                                    "unloaded_friction_max": 10.0,
                                    "unloaded_friction_sum": 10.0}),
    ])
    m = contact_metrics(contacts, phases, 1.0)
    assert m["friction_beyond_coulomb_ticks"] == 1
    assert m["friction_beyond_coulomb_worst_ratio"] == pytest.approx(1.2)
    assert m["contact_worst_friction_ratio"] == pytest.approx(1.3)
    assert m["friction_without_normal_contact_ticks"] == 3
    assert m["friction_without_normal_worst_n"] == 30.0
    assert m["friction_without_normal_impulse_ns"] == pytest.approx(0.05)
    # the same log against a ground of friction 1.25: nothing beyond
    assert contact_metrics(contacts, phases, 1.25)["friction_beyond_coulomb_ticks"] == 0


def test_a_walks_log_holds_darts_contact_reading():
    """The log's contact columns are the reading the walker acted on: their normal forces
    are the logged vertical forces, and both feet carry the robot's weight standing. The
    one flight tick is the first step: the feet start exactly at z = 0, where DART's
    collision detection (FCL) reports no contact yet."""
    from walking.presets import PRESETS
    from walking.walker import Walker

    w = Walker(PRESETS["classroom"].replace(distance=0.0))
    for _ in range(300):
        w.tick()
    arr = w.log.arrays()
    c = arr["contacts"]
    assert np.array_equal(c[:, FIELD["normal_left"]], arr["f_left_z"])
    assert np.array_equal(c[:, FIELD["normal_right"]], arr["f_right_z"])
    weight = w.robot.mass_kg * 9.81
    assert c[-1, FIELD["normal_left"]] + c[-1, FIELD["normal_right"]] == \
        pytest.approx(weight, rel=0.02)
    m = contact_metrics(c, arr["phase"], w.params.ground_friction)
    assert m["flight_ticks"] == 1 and m["lift_offs"] == 0
    assert c[1, FIELD["normal_left"]] == c[1, FIELD["normal_right"]] == 0.0
