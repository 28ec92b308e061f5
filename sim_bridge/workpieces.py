"""Peg-and-hole workpieces: dimensions, validation and the box/mesh geometry the simulator builds.

Every workpiece is a regular N-gon prism peg in a regular N-gon hole of the same orientation
(square N=4, hexagon N=6, triangle N=3, "circle" = N-gon with N configurable). Sizes are given by the
inscribed diameter (2 x apothem; equals the width across flats for even N). The total clearance is
``hole inscribed diameter - peg inscribed diameter``, so a centred peg has ``clearance / 2`` of gap
normal to every face.

Frames (all lengths in m, angles in rad):
- hole frame: origin at the centre of the hole entry on the top surface, +z out of the hole (up),
  face normals of the polygon at angles ``2 pi k / N`` about +z (first face normal along +x);
- peg frame: the URDF ``peg`` link (origin at the flange, +z along the peg towards the tip); the peg
  occupies ``0 <= z <= peg_length`` and has its face normals at ``pi + 2 pi k / N`` about +z, so in the
  home orientation (peg rotated pi about world y: z down, x along world -x) its faces match a hole of
  yaw 0 (for even N the offset pi changes nothing).

PyBullet-free: only numpy and the core validation helpers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from eda_ros.core.validation import finite_scalar, non_negative, positive

#: The URDF fixes the peg length: flange to ``peg_tip`` [m].
PEG_LENGTH_URDF = 0.07


@dataclass(frozen=True)
class Box:
    """A box in the hole frame: centre [m], rotation matrix (box axes as columns), half extents [m]."""

    centre: NDArray[np.float64]
    rotation: NDArray[np.float64]
    half_extents: NDArray[np.float64]
    role: str
    side: int

    def quaternion_xyzw(self) -> NDArray[np.float64]:
        """Rotation as a unit quaternion (x, y, z, w)."""
        return rotation_to_quat_xyzw(self.rotation)


@dataclass(frozen=True)
class Workpiece:
    """One peg/hole pair. All lengths in m; see the module docstring for the frames.

    Attributes:
        name: workpiece name (key in ``config/workpieces.yaml``).
        sides: number of polygon sides N (>= 3).
        peg_inscribed_diameter: 2 x apothem of the peg cross-section [m].
        clearance: total clearance, hole minus peg inscribed diameter [m] (> 0).
        hole_depth: top surface to hole floor [m]; must be < peg_length.
        chamfer: leg of the 45 deg entry chamfer [m] (0 = sharp edge); horizontal leg = vertical leg.
        wall_thickness: radial width of the material around the hole beyond the chamfer [m]; also the
            width of the flat top surface around the chamfered entry.
        floor_thickness: thickness of the hole floor below the hole [m].
        peg_length: flange to tip [m]; fixed by the URDF at 0.07.
        peg_edge_radius: PyBullet collision margin of a mesh peg [m] (PyBullet fixes it at 0.001 for URDF
            links; ``SimWorld`` checks); the mesh is inset by it, so the faces are exact and the edges
            are rounded with this radius (ignored for the box peg, N=4: box-box contact is exact).
        max_children_per_body: boxes per PyBullet fixture body (compounds keep at most 16 children).
    """

    name: str
    sides: int
    peg_inscribed_diameter: float
    clearance: float
    hole_depth: float
    chamfer: float
    wall_thickness: float
    floor_thickness: float
    peg_length: float = PEG_LENGTH_URDF
    peg_edge_radius: float = 0.001
    max_children_per_body: int = 15
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name: expected a non-empty string, got {self.name!r}")
        if isinstance(self.sides, bool) or not isinstance(self.sides, int) or self.sides < 3:
            raise ValueError(f"{self.name}.sides: expected an integer >= 3, got {self.sides!r}")
        if self.sides > 64:
            raise ValueError(f"{self.name}.sides: at most 64 (cost grows with N), got {self.sides!r}")
        for fname in ("peg_inscribed_diameter", "clearance", "hole_depth", "wall_thickness",
                      "floor_thickness", "peg_length"):
            object.__setattr__(self, fname, positive(f"{self.name}.{fname}", getattr(self, fname)))
        for fname in ("chamfer", "peg_edge_radius"):
            object.__setattr__(self, fname, non_negative(f"{self.name}.{fname}", getattr(self, fname)))
        if not 0.005 <= self.peg_inscribed_diameter <= 0.2:
            raise ValueError(f"{self.name}.peg_inscribed_diameter: must be in [0.005, 0.2] m, "
                             f"got {self.peg_inscribed_diameter!r}")
        if self.clearance >= 0.1 * self.peg_inscribed_diameter:
            raise ValueError(f"{self.name}.clearance: must be < 10 % of the peg size, got {self.clearance!r}")
        if abs(self.peg_length - PEG_LENGTH_URDF) > 1e-12:
            raise ValueError(f"{self.name}.peg_length: fixed by the URDF at {PEG_LENGTH_URDF} m, "
                             f"got {self.peg_length!r}")
        if self.hole_depth >= self.peg_length:
            raise ValueError(f"{self.name}.hole_depth: must be < peg_length {self.peg_length} m, "
                             f"got {self.hole_depth!r}")
        if self.chamfer >= self.hole_depth:
            raise ValueError(f"{self.name}.chamfer: must be < hole_depth, got {self.chamfer!r}")
        if self.peg_edge_radius >= 0.25 * self.peg_apothem:
            raise ValueError(f"{self.name}.peg_edge_radius: must be < a quarter of the peg apothem, "
                             f"got {self.peg_edge_radius!r}")
        if (isinstance(self.max_children_per_body, bool) or not isinstance(self.max_children_per_body, int)
                or not 3 <= self.max_children_per_body <= 16):
            raise ValueError(f"{self.name}.max_children_per_body: expected an integer in [3, 16], "
                             f"got {self.max_children_per_body!r}")

    @property
    def peg_apothem(self) -> float:
        """Centre-to-face distance of the peg [m]."""
        return 0.5 * self.peg_inscribed_diameter

    @property
    def hole_apothem(self) -> float:
        """Centre-to-face distance of the hole below the chamfer [m]."""
        return 0.5 * (self.peg_inscribed_diameter + self.clearance)

    @property
    def hole_inscribed_diameter(self) -> float:
        """Hole opening across flats (2 x apothem) below the chamfer [m]."""
        return self.peg_inscribed_diameter + self.clearance

    @property
    def face_normal_angles(self) -> NDArray[np.float64]:
        """Angles of the outward face normals about +z [rad], ``2 pi k / N``."""
        return 2.0 * np.pi * np.arange(self.sides) / self.sides

    @property
    def peg_face_normal_angles(self) -> NDArray[np.float64]:
        """Angles of the peg's outward face normals about the peg z axis [rad], ``pi + 2 pi k / N``."""
        return np.pi + self.face_normal_angles

    @property
    def uses_box_peg(self) -> bool:
        """True when the peg collision is a single box primitive (square)."""
        return self.sides == 4

    def peg_polygon(self, inset: float = 0.0) -> NDArray[np.float64]:
        """Peg cross-section vertices (N, 2) [m] in the peg frame, faces moved inwards by ``inset``."""
        circ = (self.peg_apothem - inset) / math.cos(math.pi / self.sides)
        ang = self.peg_face_normal_angles + math.pi / self.sides
        return np.stack([circ * np.cos(ang), circ * np.sin(ang)], axis=1)

    def peg_mesh_obj(self) -> str:
        """Wavefront OBJ text of the peg prism, inset by ``peg_edge_radius`` (faces exact after margin)."""
        m = self.peg_edge_radius
        poly = self.peg_polygon(inset=m)
        n = self.sides
        lines = [f"# eda_ros sim_bridge peg '{self.name}': {n}-gon prism, inscribed diameter "
                 f"{self.peg_inscribed_diameter} m inset by {m} m, z in [{m}, {self.peg_length - m}] m"]
        for z in (m, self.peg_length - m):
            lines += [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y in poly]
        lines.append("f " + " ".join(str(i + 1) for i in reversed(range(n))))
        lines.append("f " + " ".join(str(n + i + 1) for i in range(n)))
        for i in range(n):
            j = (i + 1) % n
            lines.append(f"f {i + 1} {j + 1} {n + j + 1} {n + i + 1}")
        return "\n".join(lines) + "\n"

    def hole_boxes(self) -> list[Box]:
        """Collision boxes of the fixture in the hole frame.

        Per side k (outward normal n_k, tangent t_k): a wall below the chamfer whose inner face is the
        hole polygon edge, a top block whose inner face is the chamfer's upper edge, and a chamfer box
        rotated 45 deg whose inner face spans exactly the chamfer. Boxes are long enough along t_k to
        overlap their neighbours (a convex polygon's edge extended past a vertex stays outside it).
        Plus one floor box. The flat top surface is at z = 0.
        """
        n = self.sides
        a = self.hole_apothem
        c = self.chamfer
        w = self.wall_thickness
        d = self.hole_depth
        tan_half = math.tan(math.pi / n)
        outer = a + c + w
        half_len = outer * tan_half + 1e-3
        boxes: list[Box] = []
        s2 = math.sqrt(0.5)
        for k, th in enumerate(self.face_normal_angles):
            nk = np.array([math.cos(th), math.sin(th), 0.0])
            tk = np.array([-math.sin(th), math.cos(th), 0.0])
            ez = np.array([0.0, 0.0, 1.0])
            yaw = np.stack([nk, tk, ez], axis=1)
            lw = d - c
            boxes.append(Box(nk * (a + 0.5 * (c + w)) + ez * (-c - 0.5 * lw), yaw,
                             np.array([0.5 * (c + w), half_len, 0.5 * lw]), "wall", k))
            if c > 0.0:
                boxes.append(Box(nk * (a + c + 0.5 * w) + ez * (-0.5 * c), yaw,
                                 np.array([0.5 * w, half_len, 0.5 * c]), "top", k))
                u = s2 * nk - s2 * ez
                rot = np.stack([u, tk, np.cross(u, tk)], axis=1)
                mid = nk * (a + 0.5 * c) + ez * (-0.5 * c)
                thick = c
                boxes.append(Box(mid + 0.5 * thick * u, rot,
                                 np.array([0.5 * thick, half_len, 0.5 * c * math.sqrt(2.0)]), "chamfer", k))
        half_floor = outer / math.cos(math.pi / n) + 1e-3
        boxes.append(Box(np.array([0.0, 0.0, -d - 0.5 * self.floor_thickness]), np.eye(3),
                         np.array([half_floor, half_floor, 0.5 * self.floor_thickness]), "floor", -1))
        return boxes

    def side_prisms(self, inset: float = 0.0) -> list[NDArray[np.float64]]:
        """One convex prism per hole side, vertices (10, 3) [m] in the hole frame.

        Cross-section in (r along the outward normal, z): (a, -d), (a, -c), (a + c, 0), (a + c + w, 0),
        (a + c + w, -d): wall face, 45 deg chamfer and flat top in one convex body, extruded along the
        side's tangent far enough to overlap its neighbours (as in ``hole_boxes``). ``inset`` [m] moves
        every face of the cross-section inwards (to compensate a collision margin that inflates hulls).
        """
        a, c, w, d = self.hole_apothem, self.chamfer, self.wall_thickness, self.hole_depth
        half_len = (a + c + w) * math.tan(math.pi / self.sides) + 1e-3
        section = [(a, -d), (a, -c), (a + c, 0.0), (a + c + w, 0.0), (a + c + w, -d)]
        if c == 0.0:
            section = [section[0], section[2], section[3], section[4]]
        if inset > 0.0:
            section = [tuple(p) for p in offset_convex_polygon(np.array(section), inset)]
        out = []
        for th in self.face_normal_angles:
            nk = np.array([math.cos(th), math.sin(th), 0.0])
            tk = np.array([-math.sin(th), math.cos(th), 0.0])
            verts = [r * nk + s * half_len * tk + np.array([0.0, 0.0, z])
                     for s in (-1.0, 1.0) for r, z in section]
            out.append(np.array(verts))
        return out

    def floor_box(self) -> Box:
        """The floor box of the hole (last entry of ``hole_boxes``)."""
        return self.hole_boxes()[-1]

    def box_groups(self) -> list[list[Box]]:
        """``hole_boxes()`` split into groups of at most ``max_children_per_body`` (one body each)."""
        boxes = self.hole_boxes()
        m = self.max_children_per_body
        return [boxes[i:i + m] for i in range(0, len(boxes), m)]

    @property
    def fixture_height(self) -> float:
        """Bottom of the floor to the top surface [m]."""
        return self.hole_depth + self.floor_thickness

    @property
    def fixture_radius(self) -> float:
        """Circumradius of the fixture's outer polygon [m]."""
        return (self.hole_apothem + self.chamfer + self.wall_thickness) / math.cos(math.pi / self.sides)


def rotation_to_quat_xyzw(rot: NDArray[np.float64]) -> NDArray[np.float64]:
    """3x3 rotation matrix -> unit quaternion (x, y, z, w), w >= 0."""
    r = np.asarray(rot, dtype=np.float64)
    tr = float(np.trace(r))
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array([(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
        q[3] = (r[k, j] - r[j, k]) / s
    q /= np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


def offset_convex_polygon(points: NDArray[np.float64], inset: float) -> NDArray[np.float64]:
    """Move every edge of a convex 2-D polygon (M, 2), either winding, inwards by ``inset`` [m]."""
    pts = np.asarray(points, dtype=np.float64)
    m = len(pts)
    area2 = sum(pts[i, 0] * pts[(i + 1) % m, 1] - pts[(i + 1) % m, 0] * pts[i, 1] for i in range(m))
    sign = 1.0 if area2 > 0 else -1.0
    lines = []
    for i in range(m):
        e = pts[(i + 1) % m] - pts[i]
        n_in = sign * np.array([-e[1], e[0]]) / np.linalg.norm(e)
        lines.append((n_in, float(n_in @ pts[i]) + inset))
    out = []
    for i in range(m):
        (n1, c1), (n2, c2) = lines[i - 1], lines[i]
        out.append(np.linalg.solve(np.stack([n1, n2]), np.array([c1, c2])))
    return np.array(out)


_REQUIRED = ("sides", "peg_inscribed_diameter", "clearance")


def workpieces_from_dict(data: dict[str, Any]) -> dict[str, Workpiece]:
    """Build validated workpieces from the parsed ``config/workpieces.yaml`` mapping.

    ``data["defaults"]`` supplies fields missing from each entry of ``data["workpieces"]``.
    """
    if not isinstance(data, dict) or not isinstance(data.get("workpieces"), dict) or not data["workpieces"]:
        raise ValueError(f"workpieces: expected a mapping with a non-empty 'workpieces' table, got {data!r}")
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, dict):
        raise ValueError(f"defaults: expected a mapping, got {defaults!r}")
    allowed = {f for f in Workpiece.__dataclass_fields__ if f != "name"}
    out: dict[str, Workpiece] = {}
    for name, entry in data["workpieces"].items():
        if not isinstance(entry, dict):
            raise ValueError(f"workpieces.{name}: expected a mapping, got {entry!r}")
        merged = {**defaults, **entry}
        unknown = set(merged) - allowed
        if unknown:
            raise ValueError(f"workpieces.{name}: unknown field(s) {sorted(unknown)}")
        missing = [f for f in _REQUIRED + ("hole_depth", "chamfer", "wall_thickness", "floor_thickness")
                   if f not in merged]
        if missing:
            raise ValueError(f"workpieces.{name}: missing field(s) {missing}")
        for key in ("sides", "max_children_per_body"):
            if key in merged and isinstance(merged[key], float) and merged[key].is_integer():
                merged[key] = int(merged[key])
        for key, val in merged.items():
            if key not in ("sides", "max_children_per_body", "description"):
                merged[key] = finite_scalar(f"{name}.{key}", val)
        out[str(name)] = Workpiece(name=str(name), **merged)
    return out


def default_workpieces_path() -> Path:
    """``config/workpieces.yaml`` of this source tree."""
    return Path(__file__).resolve().parent.parent / "config" / "workpieces.yaml"


def load_workpieces(path: str | Path | None = None) -> dict[str, Workpiece]:
    """Read and validate a workpieces YAML file (default: ``config/workpieces.yaml``)."""
    from eda_ros import yaml_numbers

    p = Path(path) if path is not None else default_workpieces_path()
    with p.open("r", encoding="utf-8") as fh:
        data = yaml_numbers.safe_load(fh)
    return workpieces_from_dict(data)
