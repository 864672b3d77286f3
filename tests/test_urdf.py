"""walking.urdf: merging fixed-joint links keeps the rigid-body model."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from walking import model as M
from walking.urdf import combined_inertia, merge_fixed_links, without_geometry


def test_combined_inertia_of_two_point_masses():
    point = np.zeros((3, 3))
    mass, com, inertia = combined_inertia([(1.0, np.array([1.0, 0, 0]), point),
                                           (3.0, np.array([-1.0, 0, 0]), point)])
    assert mass == 4.0
    assert np.allclose(com, [-0.5, 0, 0])
    # About the centre of mass: 1 kg at 1.5 m and 3 kg at 0.5 m off the x axis.
    assert np.allclose(inertia, np.diag([0.0, 3.0, 3.0]))


@pytest.fixture(scope="module")
def models():
    text = M.urdf_path().read_text()
    merged_text, merged = merge_fixed_links(text)
    flyer = pin.JointModelFreeFlyer()
    return (pin.buildModelFromXML(text, flyer), pin.buildModelFromXML(merged_text, flyer),
            merged)


def test_merging_keeps_every_joint_inertia_and_link_placement(models):
    original, merged, placements = models
    assert "l_sole" in placements and "root_link" in placements
    assert [j.shortname() for j in merged.joints] == [j.shortname() for j in original.joints]
    assert list(merged.names) == list(original.names)
    # Pinocchio folds fixed links into their joint's body itself: each joint's body must
    # be the same whether the URDF or walking.urdf merged the links.
    for a, b in zip(original.inertias, merged.inertias, strict=True):
        assert a.mass == pytest.approx(b.mass, rel=1e-12, abs=1e-15)
        assert np.allclose(a.lever, b.lever, atol=1e-12)
        assert np.allclose(a.inertia, b.inertia, atol=1e-12)
    # Every merged link is where it was: its host link's placement times the returned one.
    data_a, data_b = original.createData(), merged.createData()
    for _ in range(3):
        q = pin.randomConfiguration(original, -np.ones(original.nq), np.ones(original.nq))
        pin.framesForwardKinematics(original, data_a, q)
        pin.framesForwardKinematics(merged, data_b, q)
        for name, (host, T) in placements.items():
            expected = data_a.oMf[original.getFrameId(name)].homogeneous
            got = data_b.oMf[merged.getFrameId(host)].homogeneous @ T
            assert np.allclose(got, expected, atol=1e-12), name


def test_a_merged_link_is_gone_and_its_children_reattached():
    urdf = """<robot name="r">
      <link name="a"><inertial><mass value="1"/><origin xyz="0 0 0"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <link name="b"><inertial><mass value="2"/><origin xyz="0 0 0"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
      <link name="c"/>
      <joint name="ab" type="fixed"><parent link="a"/><child link="b"/>
        <origin xyz="0 0 1.5" rpy="0 0 0"/></joint>
      <joint name="bc" type="revolute"><parent link="b"/><child link="c"/>
        <origin xyz="1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
    </robot>"""
    text, merged = merge_fixed_links(urdf)
    assert list(merged) == ["b"]
    assert merged["b"][0] == "a" and np.allclose(merged["b"][1][:3, 3], [0.0, 0.0, 1.5])
    root = ET.fromstring(text)
    assert [link.get("name") for link in root.findall("link")] == ["a", "c"]
    (joint,) = root.findall("joint")
    assert joint.find("parent").get("link") == "a"
    assert np.allclose([float(x) for x in joint.find("origin").get("xyz").split()],
                       [1.0, 0.0, 1.5])
    inertial = root.find("link").find("inertial")
    assert float(inertial.find("mass").get("value")) == 3.0
    assert np.allclose([float(x) for x in inertial.find("origin").get("xyz").split()],
                       [0.0, 0.0, 1.0])
    # a: unit inertia, 1 m below the joint CoM; b: a point of 2 kg 0.5 m above it.
    i = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
    assert i["ixx"] == pytest.approx(2.5) and i["iyy"] == pytest.approx(2.5)
    assert i["izz"] == pytest.approx(1.0)
    assert i["ixy"] == i["ixz"] == i["iyz"] == 0.0


def test_without_geometry_keeps_links_and_joints_only():
    text = M.urdf_path().read_text()
    original, stripped = ET.fromstring(text), ET.fromstring(without_geometry(text))
    assert original.findall(".//visual") and original.findall(".//collision")
    assert not stripped.findall(".//visual") and not stripped.findall(".//collision")
    assert [e.get("name") for e in stripped.findall("link")] == \
        [e.get("name") for e in original.findall("link")]
    assert len(stripped.findall(".//inertial")) == len(original.findall(".//inertial"))
    assert len(stripped.findall("joint")) == len(original.findall("joint"))
