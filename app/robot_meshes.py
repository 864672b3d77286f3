"""iCub's visual meshes, loaded once, and their world poses from a configuration.

The iCub ``.dae`` files declare ``<up_axis>Y_UP</up_axis>``, which trimesh ignores, so a
mesh comes out with its Y axis where the URDF expects Z (thighs horizontal, feet turned).
Rotating every vertex by Rx(+90 deg) before the URDF visual origin puts it right:

    p_geometry = scale * (Rx(+90 deg) @ p_file)

(the URDF scale applies to the mesh as its file means it, that is after the up-axis fix).

The renderer owns its own Pinocchio model and data (built here from the same URDF as the
backend), so drawing never shares a Pinocchio object with the simulation thread.
"""

from __future__ import annotations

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
        share = share_dir()
        self.model, _collision, self.visual_model = pin.buildModelsFromUrdf(
            str(urdf or urdf_path()), package_dirs=[str(share.parent)],
            root_joint=pin.JointModelFreeFlyer())
        self._data = self.model.createData()
        self._visual_data = pin.GeometryData(self.visual_model)
        self.meshes: tuple[LinkMesh, ...] = tuple(
            _load_mesh(g) for g in self.visual_model.geometryObjects)

    def poses(self, q: np.ndarray) -> MeshPoses:
        """World pose of each mesh's geometry frame at Pinocchio configuration `q`."""
        pin.forwardKinematics(self.model, self._data, q)
        pin.updateGeometryPlacements(self.model, self._data, self.visual_model,
                                     self._visual_data)
        placements = self._visual_data.oMg
        positions = np.array([placements[i].translation for i in range(len(self.meshes))])
        # pin.Quaternion.coeffs() is (x, y, z, w); viser wants (w, x, y, z).
        xyzw = np.array([pin.Quaternion(placements[i].rotation).coeffs()
                         for i in range(len(self.meshes))])
        return MeshPoses(positions, np.roll(xyzw, 1, axis=1))


def _load_mesh(geometry: pin.GeometryObject) -> LinkMesh:
    loaded = trimesh.load(geometry.meshPath, force="mesh")
    vertices = (np.asarray(loaded.vertices) @ ROTATION_Y_UP_TO_Z_UP.T) \
        * np.asarray(geometry.meshScale)
    color = JOINT_COLOR_RGB if len(vertices) <= SMALL_PART_MAX_VERTICES else SHELL_COLOR_RGB
    return LinkMesh(geometry.name, vertices.astype(np.float32),
                    np.asarray(loaded.faces, dtype=np.uint32), color)
