"""iCub's visual meshes, loaded once, and their world poses from a configuration.

The iCub ``.dae`` files declare ``<up_axis>Y_UP</up_axis>``, which trimesh ignores, so a
mesh comes out with its Y axis where the URDF expects Z (thighs horizontal, feet turned).
Rotating every vertex by Rx(+90 deg) before the URDF visual origin puts it right:

    p_geometry = scale * (Rx(+90 deg) @ p_file)

(the URDF scale applies to the mesh as its file means it, that is after the up-axis fix).

The renderer owns its own Pinocchio model and data (built here from the same URDF as the
backend), so drawing never shares a Pinocchio object with the simulation process.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import trimesh

from walking.model import share_dir, urdf_path

# Collada Y-up -> URDF Z-up: a rotation of +90 deg about x.
ROTATION_Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

# iCub's look: light grey covers, dark joints and hands. A mesh with at most this many
# vertices is one of the small joint cylinders or the box-shaped hands.
SMALL_PART_MAX_VERTICES = 100
SHELL_COLOR_RGB = (222, 224, 228)
JOINT_COLOR_RGB = (125, 128, 135)


@dataclass(frozen=True)
class LinkMesh:
    """One visual mesh, in its geometry frame (already turned Z-up and scaled)."""

    name: str
    vertices_m: np.ndarray  # (V, 3) float32
    faces: np.ndarray  # (F, 3) uint32
    color_rgb: tuple[int, int, int]


@dataclass(frozen=True)
class MeshPoses:
    """World poses of every mesh: positions [m] and unit quaternions (w, x, y, z)."""

    positions_world_m: np.ndarray  # (k, 3)
    wxyz: np.ndarray  # (k, 4)


class RobotMeshes:
    """The robot's visual geometry and a forward-kinematics helper for drawing.

    Args:
        urdf: the URDF to load; iCub reduced by default (the backend's model).
    """

    def __init__(self, urdf: str | None = None) -> None:
        path = str(urdf or urdf_path())
        self.model = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
        self._data = self.model.createData()
        visual = pin.buildGeomFromUrdf(self.model, path, pin.GeometryType.VISUAL,
                                       package_dirs=[str(share_dir().parent)])
        geometries = visual.geometryObjects
        self.meshes: tuple[LinkMesh, ...] = tuple(_load_mesh(g) for g in geometries)
        # Drawing needs each mesh's joint and placement only; the geometry model itself
        # (with a collision tree built from every mesh, about 20 MB) is dropped here.
        self._joints = [g.parentJoint for g in geometries]
        self._placements = [pin.SE3(g.placement) for g in geometries]
        del visual, geometries
        _return_freed_memory()

    def meshes_of_joint(self, joint_name: str) -> tuple[int, ...]:
        """Indices (in `meshes`) of the meshes moved by joint `joint_name` directly (its
        child link's); () for an unknown name."""
        if not self.model.existJointName(joint_name):
            return ()
        joint = self.model.getJointId(joint_name)
        return tuple(i for i, j in enumerate(self._joints) if j == joint)

    def poses(self, q: np.ndarray) -> MeshPoses:
        """World pose of each mesh's geometry frame at Pinocchio configuration `q`."""
        pin.forwardKinematics(self.model, self._data, q)
        oMi = self._data.oMi
        placements = [oMi[j] * p for j, p in zip(self._joints, self._placements, strict=True)]
        positions = np.array([T.translation for T in placements])
        # pin.Quaternion.coeffs() is (x, y, z, w); viser wants (w, x, y, z).
        xyzw = np.array([pin.Quaternion(T.rotation).coeffs() for T in placements])
        return MeshPoses(positions, np.roll(xyzw, 1, axis=1))


def _return_freed_memory() -> None:
    """Give the heap freed after loading (the parsed .dae files, the dropped geometry
    model; about 20 MB) back to the OS, where the C library can (glibc's malloc_trim)."""
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):
        pass  # not glibc: the memory stays reusable by this process


def _load_mesh(geometry: pin.GeometryObject) -> LinkMesh:
    loaded = trimesh.load(geometry.meshPath, force="mesh")
    vertices = (np.asarray(loaded.vertices) @ ROTATION_Y_UP_TO_Z_UP.T) \
        * np.asarray(geometry.meshScale)
    color = JOINT_COLOR_RGB if len(vertices) <= SMALL_PART_MAX_VERTICES else SHELL_COLOR_RGB
    return LinkMesh(geometry.name, vertices.astype(np.float32),
                    np.asarray(loaded.faces, dtype=np.uint32), color)
