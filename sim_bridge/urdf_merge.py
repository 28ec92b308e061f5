"""Collapse the fixed joints of a URDF: each link hanging on a fixed joint merges into its parent.

PyBullet's multibody then has one link per movable joint (the iiwa's flange, peg and tip frames ride on
link 7), which makes every contact row cheaper: the solver's Jacobian and acceleration updates run over
all links. PyBullet's own ``URDF_MERGE_FIXED_LINKS`` gets the merged centre of mass wrong (link 7 with
the peg: 0.018 m from the link origin instead of 0.044 m), so the merge is done here, exactly: masses
add, the centre of mass is the mass-weighted mean, inertias move to it by the parallel-axis theorem.
Collision and visual elements keep their place (origins composed with the fixed joint's), and each
merged link's frame is reported relative to the link that now carries it. Units SI.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

#: Off-diagonal inertia below this share of the trace is written as a diagonal tensor.
DIAGONAL_TOL = 1e-12


@dataclass(frozen=True)
class MergedFrame:
    """Where a merged link's frame sits: on ``host`` (a link of the merged URDF), at ``position`` [m] and
    ``rotation`` (3x3) in the host's frame."""

    host: str
    position: NDArray[np.float64]
    rotation: NDArray[np.float64]


def rpy_to_matrix(rpy: NDArray[np.float64]) -> NDArray[np.float64]:
    """URDF roll-pitch-yaw [rad] (fixed axes X, then Y, then Z) as a rotation matrix Rz Ry Rx."""
    return np.asarray(pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=np.float64)))


def matrix_to_rpy(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse of :func:`rpy_to_matrix` (pitch in [-pi/2, pi/2]) [rad]."""
    return np.asarray(pin.rpy.matrixToRpy(np.asarray(R, dtype=np.float64)))


def _floats(text: str | None, n: int, what: str) -> NDArray[np.float64]:
    """``n`` finite numbers from an attribute (zeros if it is absent); ValueError naming ``what``."""
    try:
        values = np.array([float(v) for v in (text or " ".join(["0"] * n)).split()])
    except ValueError:
        values = np.array([np.nan])
    if values.shape != (n,) or not np.all(np.isfinite(values)):
        raise ValueError(f"urdf: {what}: expected {n} finite numbers, got {text!r}")
    return values


def _origin(elem: ET.Element, what: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(position [m], rotation 3x3) of ``elem``'s <origin> child (identity if absent)."""
    o = elem.find("origin")
    if o is None:
        return np.zeros(3), np.eye(3)
    xyz = _floats(o.get("xyz"), 3, f"{what} origin xyz")
    return xyz, rpy_to_matrix(_floats(o.get("rpy"), 3, f"{what} origin rpy"))


def _set_origin(elem: ET.Element, p: NDArray[np.float64], R: NDArray[np.float64]) -> None:
    o = elem.find("origin")
    if o is None:
        o = ET.Element("origin")
        elem.insert(0, o)
    o.set("xyz", " ".join(f"{v:.12g}" for v in p))
    o.set("rpy", " ".join(f"{v:.12g}" for v in matrix_to_rpy(R)))


def _inertial(link: ET.Element) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """(mass [kg], centre of mass [m], inertia about it [kg m^2] in link axes) of ``link`` (zero if none)."""
    name = link.get("name")
    el = link.find("inertial")
    if el is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    m_el, i_el = el.find("mass"), el.find("inertia")
    if m_el is None or i_el is None:
        raise ValueError(f"urdf: link {name}: <inertial> needs <mass> and <inertia>")
    m = float(_floats(m_el.get("value"), 1, f"link {name} mass")[0])
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    ixx, ixy, ixz, iyy, iyz, izz = (float(_floats(i_el.get(k, "0"), 1, f"link {name} {k}")[0]) for k in keys)
    c, R = _origin(el, f"link {name} inertial")
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return m, c, R @ inertia @ R.T


def _write_inertial(link: ET.Element, m: float, c: NDArray[np.float64], inertia: NDArray[np.float64]) -> None:
    """Replace ``link``'s <inertial>: mass ``m`` [kg] at ``c`` [m], ``inertia`` [kg m^2] (link axes; written
    in its principal axes unless diagonal)."""
    old = link.find("inertial")
    if old is not None:
        link.remove(old)
    R = np.eye(3)
    off = abs(inertia[0, 1]) + abs(inertia[0, 2]) + abs(inertia[1, 2])
    if off > DIAGONAL_TOL * max(float(np.trace(inertia)), 1e-300):
        principal, R = np.linalg.eigh(inertia)
        if np.linalg.det(R) < 0:
            R[:, 0] = -R[:, 0]
        inertia = np.diag(principal)
    el = ET.Element("inertial")
    _set_origin(el, c, R)
    ET.SubElement(el, "mass", value=f"{m:.12g}")
    ET.SubElement(el, "inertia", ixx=f"{inertia[0, 0]:.12g}", ixy="0", ixz="0", iyy=f"{inertia[1, 1]:.12g}",
                  iyz="0", izz=f"{inertia[2, 2]:.12g}")
    link.insert(0, el)


def _merge_inertia(parent: ET.Element, child: ET.Element, p: NDArray[np.float64],
                   R: NDArray[np.float64]) -> None:
    """Add ``child``'s inertia (its frame at ``p``, ``R`` in ``parent``'s) to ``parent``'s."""
    m1, c1, i1 = _inertial(parent)
    m2, c2, i2 = _inertial(child)
    if m2 == 0.0:
        return
    c2, i2 = p + R @ c2, R @ i2 @ R.T
    m = m1 + m2
    c = (m1 * c1 + m2 * c2) / m
    inertia = np.zeros((3, 3))
    for mi, ci, ii in ((m1, c1, i1), (m2, c2, i2)):
        d = ci - c
        inertia += ii + mi * (float(d @ d) * np.eye(3) - np.outer(d, d))
    _write_inertial(parent, m, c, inertia)


def merge_fixed_links(xml: str) -> tuple[str, dict[str, MergedFrame]]:
    """The URDF ``xml`` with every fixed joint collapsed (its child link merged into the parent link),
    and the frame of each merged link relative to the link that carries it now."""
    root = ET.fromstring(xml)
    links = {link.get("name", ""): link for link in root.findall("link")}
    frames: dict[str, MergedFrame] = {}
    while True:
        joint = next((j for j in root.findall("joint") if j.get("type") == "fixed"), None)
        if joint is None:
            break
        name = joint.get("name")
        parent_el, child_el = joint.find("parent"), joint.find("child")
        if parent_el is None or child_el is None:
            raise ValueError(f"urdf: joint {name}: needs <parent> and <child>")
        pname, cname = parent_el.get("link", ""), child_el.get("link", "")
        if pname not in links or cname not in links:
            raise ValueError(f"urdf: joint {name}: links {pname!r} / {cname!r} not both defined")
        parent, child = links[pname], links[cname]
        p, R = _origin(joint, f"joint {name}")
        _merge_inertia(parent, child, p, R)
        for tag in ("collision", "visual"):
            for el in child.findall(tag):
                cp, cR = _origin(el, f"link {cname} {tag}")
                _set_origin(el, p + R @ cp, R @ cR)
                parent.append(el)
        for j in root.findall("joint"):
            jp = j.find("parent")
            if j is not joint and jp is not None and jp.get("link") == cname:
                jpos, jR = _origin(j, f"joint {j.get('name')}")
                jp.set("link", pname)
                _set_origin(j, p + R @ jpos, R @ jR)
        for f, fr in list(frames.items()):
            if fr.host == cname:
                frames[f] = MergedFrame(pname, p + R @ fr.position, R @ fr.rotation)
        frames[cname] = MergedFrame(pname, p, R)
        root.remove(joint)
        root.remove(child)
        del links[cname]
    return ET.tostring(root, encoding="unicode"), frames
