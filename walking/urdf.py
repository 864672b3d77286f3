"""URDF preprocessing for the simulation: links welded by fixed joints merged into one body.

A fixed joint makes its child link part of its parent rigid body; DART still builds one
body per link and updates each of them at every step. `merge_fixed_links` rewrites a URDF
so that every fixed-joint child becomes part of its parent: the masses and inertias are
combined (the parallel-axis theorem), visual and collision elements and child joints are
re-attached with their origins composed, and each merged link's place in its new body is
returned (to find it by name). The rigid-body system is the same; only the
floating-point rounding of its dynamics differs.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from walking.errors import ModelError


def _find(element: ET.Element, tag: str) -> ET.Element:
    found = element.find(tag)
    if found is None:
        raise ModelError(f"URDF element <{element.tag} {element.attrib}> has no <{tag}>")
    return found


def _attr(element: ET.Element, name: str) -> str:
    value = element.get(name)
    if value is None:
        raise ModelError(f"URDF element <{element.tag}> has no attribute {name!r}")
    return value


def _origin(element: ET.Element | None) -> np.ndarray:
    """The 4x4 transform of an element's <origin> (identity when absent)."""
    T = np.eye(4)
    origin = element.find("origin") if element is not None else None
    if origin is not None:
        T[:3, 3] = [float(x) for x in origin.get("xyz", "0 0 0").split()]
        T[:3, :3] = pin.rpy.rpyToMatrix(*[float(x) for x in origin.get("rpy", "0 0 0").split()])
    return T


def _set_origin(element: ET.Element, T: np.ndarray) -> None:
    origin = element.find("origin")
    if origin is None:
        origin = ET.SubElement(element, "origin")
    origin.set("xyz", " ".join(repr(float(x)) for x in T[:3, 3]))
    origin.set("rpy", " ".join(repr(float(x)) for x in pin.rpy.matrixToRpy(T[:3, :3])))


def _inertial(link: ET.Element) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, centre of mass, inertia about it), in the link's frame."""
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    mass = float(_attr(_find(inertial, "mass"), "value"))
    T = _origin(inertial)
    i = {k: float(v) for k, v in _find(inertial, "inertia").attrib.items()}
    I_local = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]],
                        [i["ixz"], i["iyz"], i["izz"]]])
    R = T[:3, :3]
    return mass, T[:3, 3].copy(), R @ I_local @ R.T


def _write_inertial(link: ET.Element, mass: float, com: np.ndarray, inertia: np.ndarray
                    ) -> None:
    old = link.find("inertial")
    if old is not None:
        link.remove(old)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "mass", value=repr(mass))
    ET.SubElement(inertial, "origin", xyz=" ".join(repr(float(x)) for x in com), rpy="0 0 0")
    names = (("ixx", 0, 0), ("ixy", 0, 1), ("ixz", 0, 2), ("iyy", 1, 1), ("iyz", 1, 2),
             ("izz", 2, 2))
    ET.SubElement(inertial, "inertia", {k: repr(float(inertia[r, c])) for k, r, c in names})


def combined_inertia(parts: list[tuple[float, np.ndarray, np.ndarray]]
                     ) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it of rigidly joined parts, each given as
    (mass, centre of mass, inertia about its centre of mass), all in one frame."""
    mass = float(sum(m for m, _, _ in parts))
    if mass == 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = np.sum([m * c for m, c, _ in parts], axis=0) / mass
    inertia = np.zeros((3, 3))
    for m, c, inertia_c in parts:
        d = c - com
        inertia += inertia_c + m * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def merge_fixed_links(urdf_text: str) -> tuple[str, dict[str, tuple[str, np.ndarray]]]:
    """The URDF with every fixed-joint child link merged into its parent.

    Returns the new URDF text and, for each merged link, the link it became part of and
    its placement there (4x4, that link <- the merged link).
    """
    root = ET.fromstring(urdf_text)
    links = {_attr(link, "name"): link for link in root.findall("link")}
    merged: dict[str, tuple[str, np.ndarray]] = {}
    while True:
        joint = next((j for j in root.findall("joint") if j.get("type") == "fixed"), None)
        if joint is None:
            return ET.tostring(root, encoding="unicode"), merged
        parent = links[_attr(_find(joint, "parent"), "link")]
        parent_name = _attr(parent, "name")
        child_name = _attr(_find(joint, "child"), "link")
        child = links.pop(child_name)
        T = _origin(joint)  # parent <- child
        R, p = T[:3, :3], T[:3, 3]
        m_c, c_c, I_c = _inertial(child)
        if m_c > 0.0:  # a massless child leaves the parent's inertia as written
            parts = [_inertial(parent), (m_c, R @ c_c + p, R @ I_c @ R.T)]
            _write_inertial(parent, *combined_inertia(parts))
        for tag in ("visual", "collision"):
            for element in child.findall(tag):
                _set_origin(element, T @ _origin(element))
                parent.append(element)
        for other in root.findall("joint"):
            if _attr(_find(other, "parent"), "link") == child_name:
                _find(other, "parent").set("link", parent_name)
                _set_origin(other, T @ _origin(other))
        # Links merged into the child before now sit in the parent.
        for name, (host, T_host) in merged.items():
            if host == child_name:
                merged[name] = (parent_name, T @ T_host)
        merged[child_name] = (parent_name, T)
        root.remove(joint)
        root.remove(child)


def without_geometry(urdf_text: str) -> str:
    """The URDF without its visual and collision elements (the simulation draws nothing
    and collides through boxes of its own)."""
    root = ET.fromstring(urdf_text)
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    return ET.tostring(root, encoding="unicode")
