"""Where the simulator puts the workpiece: the hole frame and the table of a trial (``sim_bridge.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from eda_ros.visual.scene import yaw_rotation
from sim_bridge.workpieces import Workpiece, load_workpieces
from sim_bridge.world import SimConfig


@dataclass(frozen=True)
class Fixture:
    """The workpiece, its hole entry frame (p [m], R) in the world, the table (centre, half extents [m])."""

    workpiece: Workpiece
    hole_p: NDArray[np.float64]
    hole_R: NDArray[np.float64]
    table: tuple[NDArray[np.float64], NDArray[np.float64]]


def fixture(shape: str, hole_p: NDArray[np.float64] | None = None, hole_yaw: float = 0.0,
            config: SimConfig | None = None) -> Fixture:
    """Workpiece ``shape`` with its hole entry at ``hole_p`` [m] (default: the configured nominal hole)
    turned by ``hole_yaw`` [rad] about z, the table below it as ``SimWorld.reset`` builds it; ValueError
    names an unknown shape."""
    cfg = config or SimConfig.from_yaml()
    workpieces = load_workpieces(cfg.resolve(cfg.workpieces_file))
    if shape not in workpieces:
        raise ValueError(f"workpiece: {shape!r} is not one of {', '.join(sorted(workpieces))}")
    wp = workpieces[shape]
    nominal = np.asarray(cfg.hole_position, dtype=np.float64)
    p = nominal if hole_p is None else np.asarray(hole_p, dtype=np.float64)
    half = np.asarray(cfg.table_half_extents, dtype=np.float64)
    table_top = p[2] - wp.fixture_height
    table = (np.array([nominal[0], nominal[1], table_top - half[2]]), half)
    return Fixture(wp, p.copy(), yaw_rotation(hole_yaw), table)


def displaced_fixture(shape: str, hole_dx: float = 0.0, hole_dy: float = 0.0,
                      hole_yaw: float = 0.0) -> Fixture:
    """The fixture of a trial whose hole is displaced by (``hole_dx``, ``hole_dy``) [m] and ``hole_yaw``
    [rad] from the configured nominal hole (what ``SimWorld.reset`` does)."""
    cfg = SimConfig.from_yaml()
    p = np.asarray(cfg.hole_position, dtype=np.float64) + np.array([hole_dx, hole_dy, 0.0])
    return fixture(shape, p, hole_yaw, cfg)
