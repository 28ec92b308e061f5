"""The tool's gravity that the controller's load data leave uncompensated.

The controller compensates gravity with its model of the tool (the URDF's ``peg`` link: mass m [kg], centre
of mass c [m] in the peg link frame). The real tool weighs m + dm with its centre of mass at c + dc
(``SimConfig.tool_mass_error``, ``tool_com_error``). The simulated robot carries the URDF's tool, so the
simulator adds the difference as two world-frame forces on the peg link: the real tool's weight
-(m + dm) g z at c + dc and the model's weight taken back, +m g z at c. Their sum is the net force -dm g z;
their moment about the flange is ((m + dm)(c + dc) - m c) x (-g z), which a rotational spring K [Nm/rad]
turns into a tilt of about |moment| / K. The inertia of the error is neglected (dm is grams to a few
hundred grams). ROS-free, no PyBullet: the world applies the forces.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: The URDF link that carries the tool (the peg and its adapter plate).
TOOL_LINK = "peg"


@dataclass(frozen=True)
class ToolLoad:
    """A tool's mass [kg] and centre of mass [m] in its link frame."""

    mass: float
    com: NDArray[np.float64]


def urdf_tool_load(urdf_text: str, link: str = TOOL_LINK) -> ToolLoad:
    """The mass and centre of mass of ``link`` in a URDF (its ``<inertial>``; no inertial: 0 kg at the
    origin), i.e. the load data the controller's model uses. ValueError if the link is missing."""
    root = ET.fromstring(urdf_text)
    node = next((el for el in root.iter("link") if el.get("name") == link), None)
    if node is None:
        raise ValueError(f"urdf: no link {link!r} (the tool's load data)")
    inertial = node.find("inertial")
    if inertial is None:
        return ToolLoad(0.0, np.zeros(3))
    mass_el = inertial.find("mass")
    origin = inertial.find("origin")
    mass = float(mass_el.get("value", "0")) if mass_el is not None else 0.0
    xyz = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
    return ToolLoad(mass, np.array([float(v) for v in xyz.split()], dtype=np.float64))


@dataclass(frozen=True)
class LoadError:
    """The uncompensated gravity of a tool whose load data ``model`` is off by ``mass_error`` [kg] and
    ``com_error`` [m, tool link frame]; ``gravity`` [m/s^2] along -z of the world."""

    model: ToolLoad
    mass_error: float
    com_error: NDArray[np.float64]
    gravity: float

    def __post_init__(self) -> None:
        if self.model.mass + self.mass_error < 0.0:
            raise ValueError(f"tool_mass_error: the real tool cannot weigh less than 0 kg (load data "
                             f"{self.model.mass:g} kg), got {self.mass_error:g} kg")

    @property
    def active(self) -> bool:
        """True if the load data differ from the tool (any force to apply)."""
        return self.mass_error != 0.0 or bool(np.any(self.com_error != 0.0))

    def forces(self, p_link: NDArray[np.float64],
               R_link: NDArray[np.float64]) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """(point [m], force [N]) pairs in the world to apply to the tool link at pose (``p_link`` [m],
        ``R_link``): the real tool's weight at its centre of mass and the model's weight taken back."""
        m = self.model.mass
        real = p_link + R_link @ (self.model.com + self.com_error)
        modelled = p_link + R_link @ self.model.com
        down = np.array([0.0, 0.0, -self.gravity])
        return [(real, (m + self.mass_error) * down), (modelled, -m * down)]

    def moment(self, R_link: NDArray[np.float64]) -> NDArray[np.float64]:
        """The error's moment about the tool link's origin [Nm], world axes, at orientation ``R_link``."""
        return sum((np.cross(pt, f) for pt, f in self.forces(np.zeros(3), R_link)), np.zeros(3))
