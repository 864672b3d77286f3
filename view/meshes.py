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
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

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
        cache = _cache_file(path)
        loaded = _read_cache(cache) if cache is not None else None
        if loaded is None:
            loaded = _load_meshes(self.model, path)
            if cache is not None:
                _write_cache(cache, *loaded)
        self.meshes: tuple[LinkMesh, ...] = loaded[0]
        self._joints: list[int] = loaded[1]
        self._placements = [pin.SE3(T) for T in loaded[2]]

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


def _load_meshes(model: pin.Model, path: str
                 ) -> tuple[tuple[LinkMesh, ...], list[int], list[np.ndarray]]:
    """The URDF's visual meshes (read by trimesh), each mesh's joint and its placement
    on it (4 x 4)."""
    visual = pin.buildGeomFromUrdf(model, path, pin.GeometryType.VISUAL,
                                   package_dirs=[str(share_dir().parent)])
    geometries = visual.geometryObjects
    meshes = tuple(_load_mesh(g) for g in geometries)
    # Drawing needs each mesh's joint and placement only; the geometry model itself
    # (with a collision tree built from every mesh, about 20 MB) is dropped here.
    joints = [int(g.parentJoint) for g in geometries]
    placements = [np.array(g.placement.homogeneous) for g in geometries]
    del visual, geometries
    _return_freed_memory()
    return meshes, joints, placements


def _load_mesh(geometry: pin.GeometryObject) -> LinkMesh:
    import trimesh  # 0.5 s to import: only when the meshes are not in the cache

    loaded: trimesh.Trimesh = trimesh.load(geometry.meshPath, force="mesh")  # type: ignore[assignment]
    vertices = (np.asarray(loaded.vertices) @ ROTATION_Y_UP_TO_Z_UP.T) \
        * np.asarray(geometry.meshScale)
    color = JOINT_COLOR_RGB if len(vertices) <= SMALL_PART_MAX_VERTICES else SHELL_COLOR_RGB
    return LinkMesh(geometry.name, vertices.astype(np.float32),
                    np.asarray(loaded.faces, dtype=np.uint32), color)


# --- the mesh cache ----------------------------------------------------------------------
# Loading the .dae files takes about 1.2 s (trimesh's import and parsing); the meshes as
# drawn (Z-up, scaled) are kept in one .npz file in the user's cache folder, named by the
# URDF's path, size and modification time and MESH_CACHE_VERSION (raise it when what is
# stored changes). A cache that cannot be read or written is ignored: the meshes are then
# loaded from the URDF as without one.
MESH_CACHE_VERSION = 1
CACHE_DIR_ENV = "ICUB_WALKING_CACHE"  # overrides the folder ("" turns the cache off)


def cache_dir() -> Path | None:
    """The cache folder: $ICUB_WALKING_CACHE, else $XDG_CACHE_HOME (or ~/.cache) /
    icub-walking-class; None when ICUB_WALKING_CACHE is empty."""
    chosen = os.environ.get(CACHE_DIR_ENV)
    if chosen is not None:
        return Path(chosen) if chosen else None
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "icub-walking-class"


def _cache_file(urdf: str) -> Path | None:
    folder = cache_dir()
    if folder is None:
        return None
    try:
        stat = os.stat(urdf)
    except OSError:
        return None
    key = f"{os.path.abspath(urdf)}|{stat.st_size}|{stat.st_mtime_ns}|{MESH_CACHE_VERSION}"
    return folder / f"meshes-{hashlib.sha1(key.encode()).hexdigest()[:16]}.npz"


def _write_cache(path: Path, meshes: tuple[LinkMesh, ...], joints: list[int],
                 placements: list[np.ndarray]) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        with partial.open("wb") as fh:
            np.savez(fh, names=np.array([m.name for m in meshes]),
                     colors=np.array([m.color_rgb for m in meshes], dtype=np.int64),
                     vertex_counts=np.array([len(m.vertices_m) for m in meshes]),
                     face_counts=np.array([len(m.faces) for m in meshes]),
                     vertices=np.concatenate([m.vertices_m for m in meshes]),
                     faces=np.concatenate([m.faces for m in meshes]),
                     joints=np.array(joints), placements=np.array(placements))
        os.replace(partial, path)  # whole or not at all, also with two writers
    except OSError:
        pass


def _read_cache(path: Path) -> tuple[tuple[LinkMesh, ...], list[int], list[np.ndarray]] \
        | None:
    try:
        with np.load(path) as data:
            vertex_ends = np.cumsum(data["vertex_counts"])
            face_ends = np.cumsum(data["face_counts"])
            vertices = np.split(data["vertices"], vertex_ends[:-1])
            faces = np.split(data["faces"], face_ends[:-1])
            meshes = tuple(
                LinkMesh(str(name), v.astype(np.float32), f.astype(np.uint32),
                         (int(c[0]), int(c[1]), int(c[2])))
                for name, v, f, c in zip(data["names"], vertices, faces, data["colors"],
                                         strict=True))
            return meshes, [int(j) for j in data["joints"]], list(data["placements"])
    except (OSError, KeyError, ValueError):
        return None
