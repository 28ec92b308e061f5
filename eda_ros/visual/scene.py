"""What a trial looks like, without ROS or a viewer: link poses, meshes, stiffness ellipsoids, wrench arrows.

Everything here is numpy plus the core: the browser viewer (:mod:`eda_ros.visual.viewer`), the ROS visual
topics (:mod:`eda_ros.visual.markers`) and the tests use the same functions. Poses are (p [m], R) in the
world (= robot base) frame; quaternions (x, y, z, w) only at the boundaries.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from eda_ros.core.impedance import CartesianImpedance

#: Drawing scales: an ellipsoid semi-axis is the stiffness along that axis times these [m per N/m] and
#: [m per Nm/rad]; an arrow is the force [N] / torque [Nm] times these [m/N], [m/Nm].
TRANSLATIONAL_STIFFNESS_SCALE = 5e-5  # 1000 N/m -> 50 mm
ROTATIONAL_STIFFNESS_SCALE = 5e-4  # 100 Nm/rad -> 50 mm
FORCE_SCALE = 0.004  # 10 N -> 40 mm
TORQUE_SCALE = 0.04  # 1 Nm -> 40 mm

Pose = tuple[NDArray[np.float64], NDArray[np.float64]]


@dataclass(frozen=True)
class SceneSample:
    """One moment of a trial: joint positions q (n,) [rad], TCP pose (p, R) and virtual pose (p0, R0) in
    the world, the active impedance, estimated and (sim) true external wrench (6,) [N, Nm] in world axes
    at the TCP, the sequencer state; t [s] sim or ROS time. :attr:`stiffness` is computed when drawn (a
    sampler in the control loop only stores the impedance)."""

    t: float
    q: NDArray[np.float64]
    p: NDArray[np.float64]
    R: NDArray[np.float64]
    p0: NDArray[np.float64]
    R0: NDArray[np.float64]
    impedance: CartesianImpedance
    wrench: NDArray[np.float64]
    true_wrench: NDArray[np.float64] | None
    state: str

    @cached_property
    def stiffness(self) -> NDArray[np.float64]:
        """(6, 6) in world axes at x0 [N/m, N/rad; Nm/m, Nm/rad]."""
        return world_stiffness(self.impedance, self.R0)


@dataclass(frozen=True)
class Ellipsoid:
    """A stiffness ellipsoid: centre [m], axes (3, 3) (columns = principal directions, world) and the
    stiffness along each (3,) [N/m or Nm/rad]; ``radii(scale)`` are its semi-axes [m]."""

    centre: NDArray[np.float64]
    axes: NDArray[np.float64]
    stiffness: NDArray[np.float64]

    def radii(self, scale: float) -> NDArray[np.float64]:
        """Semi-axes [m]: stiffness x ``scale`` (at least 1 mm, so a zero stiffness stays visible)."""
        return np.maximum(self.stiffness * scale, 1e-3)


def world_stiffness(impedance: CartesianImpedance, R0: NDArray[np.float64]) -> NDArray[np.float64]:
    """The (6, 6) stiffness of ``impedance`` in world axes, given x0's orientation R0 (tool-frame
    impedances are rotated by R0: K_w = A K A^T with A = diag(R0, R0))."""
    K = impedance.K_frame
    if impedance.frame != "tool":
        return np.array(K, dtype=np.float64)
    A = np.zeros((6, 6))
    A[:3, :3] = A[3:, 3:] = R0
    return np.asarray(A @ K @ A.T, dtype=np.float64)


def stiffness_ellipsoids(K_world: NDArray[np.float64],
                         p0: NDArray[np.float64]) -> tuple[Ellipsoid, Ellipsoid]:
    """(translational, rotational) ellipsoids at x0 from the world-axes stiffness (6, 6): the principal
    directions and stiffnesses of its symmetric 3x3 diagonal blocks (right-handed axes)."""
    out = []
    for block in (K_world[:3, :3], K_world[3:, 3:]):
        k, V = np.linalg.eigh(0.5 * (block + block.T))
        if np.linalg.det(V) < 0.0:
            V[:, 2] = -V[:, 2]
        out.append(Ellipsoid(np.asarray(p0, dtype=np.float64).copy(), V, np.maximum(k, 0.0)))
    return out[0], out[1]


def arrow(origin: NDArray[np.float64], vector: NDArray[np.float64], scale: float) -> tuple[
        NDArray[np.float64], NDArray[np.float64]]:
    """(start, end) [m] of an arrow at ``origin`` [m] drawing ``vector`` (force [N] or torque [Nm]) x
    ``scale`` [m per unit]."""
    start = np.asarray(origin, dtype=np.float64)
    return start, start + scale * np.asarray(vector, dtype=np.float64)


def arrow_rotation(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """A rotation whose z axis is ``direction`` (any non-zero 3-vector; identity for a zero one)."""
    n = float(np.linalg.norm(direction))
    if n < 1e-12:
        return np.eye(3)
    z = np.asarray(direction, dtype=np.float64) / n
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def link_poses(model: pin.Model, data: pin.Data, q: NDArray[np.float64]) -> dict[str, Pose]:
    """World pose (p [m], R) of every link (Pinocchio BODY frame, fixed links included) at q [rad]."""
    pin.framesForwardKinematics(model, data, np.asarray(q, dtype=np.float64))
    out: dict[str, Pose] = {}
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.BODY:
            M = data.oMf[i]
            out[f.name] = (M.translation.copy(), M.rotation.copy())
    return out


@dataclass(frozen=True)
class LinkVisual:
    """One <visual> of a URDF link: mesh file, its placement in the link frame (p [m], R), colour RGBA."""

    link: str
    mesh: Path
    p: NDArray[np.float64]
    R: NDArray[np.float64]
    rgba: tuple[float, float, float, float]


def _rpy(rpy: list[float]) -> NDArray[np.float64]:
    return np.asarray(pin.rpy.rpyToMatrix(*rpy), dtype=np.float64)


def urdf_visuals(urdf: Path) -> list[LinkVisual]:
    """The mesh visuals of ``urdf`` (mesh paths relative to the file; other geometry is skipped);
    ValueError names a mesh that does not exist."""
    root = ET.parse(urdf).getroot()
    colours = {}
    for m in root.findall("material"):
        c = m.find("color")
        if c is not None:
            colours[m.get("name", "")] = tuple(float(v) for v in c.get("rgba", "0.7 0.7 0.7 1").split())
    out = []
    for link in root.findall("link"):
        for vis in link.findall("visual"):
            mesh = vis.find("geometry/mesh")
            if mesh is None:
                continue
            path = (urdf.parent / mesh.get("filename", "")).resolve()
            if not path.is_file():
                raise ValueError(f"urdf: mesh {mesh.get('filename')!r} of link {link.get('name')!r} "
                                 "not found")
            origin = vis.find("origin")
            xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
            rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
            mat = vis.find("material")
            rgba = (0.7, 0.7, 0.7, 1.0)
            if mat is not None:
                c = mat.find("color")
                rgba = (tuple(float(v) for v in c.get("rgba", "").split()) if c is not None
                        else colours.get(mat.get("name", ""), rgba))  # type: ignore[assignment]
            out.append(LinkVisual(link.get("name", ""), path, np.array(xyz), _rpy(rpy), rgba))
    return out


def load_obj(path: Path) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """(vertices (n, 3) [m], triangles (m, 3)) of a Wavefront OBJ file (polygons fanned into triangles)."""
    verts: list[list[float]] = []
    faces: list[list[int]] = []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        if line.startswith("v "):
            verts.append([float(v) for v in line.split()[1:4]])
        elif line.startswith("f "):
            idx = [int(tok.split("/")[0]) for tok in line.split()[1:]]
            idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
            faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    if not verts or not faces:
        raise ValueError(f"mesh: {path} has no vertices or faces")
    return np.array(verts, dtype=np.float32), np.array(faces, dtype=np.uint32)


def prism_mesh(polygon: NDArray[np.float64], z0: float, z1: float) -> tuple[
        NDArray[np.float32], NDArray[np.uint32]]:
    """(vertices, triangles) of a convex prism: ``polygon`` (N, 2) [m] counter-clockwise, z0 < z1 [m]."""
    n = len(polygon)
    v = np.vstack([np.column_stack([polygon, np.full(n, z)]) for z in (z0, z1)]).astype(np.float32)
    tri = [[0, k + 1, k] for k in range(1, n - 1)] + [[n, n + k, n + k + 1] for k in range(1, n - 1)]
    for i in range(n):
        j = (i + 1) % n
        tri += [[i, j, n + j], [i, n + j, n + i]]
    return v, np.array(tri, dtype=np.uint32)


def yaw_rotation(yaw: float) -> NDArray[np.float64]:
    """Rotation by ``yaw`` [rad] about world z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
