"""KUKA's Cartesian DOF order at the user boundary.

Messages, YAML and the CLI give 6-vectors as X, Y, Z, A, B, C (KUKA: A, B, C are rotations about the
tool's Z, Y, X). The core uses [x, y, z, rx, ry, rz]; the permutation below maps one to the other and
is its own inverse.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

XYZABC = ("X", "Y", "Z", "A", "B", "C")
_PERM = np.array([0, 1, 2, 5, 4, 3])


def xyzabc_to_core(v: ArrayLike) -> NDArray[np.float64]:
    """(X, Y, Z, A, B, C) -> (x, y, z, rx, ry, rz)."""
    return np.asarray(v, dtype=np.float64)[_PERM]


def core_to_xyzabc(v: ArrayLike) -> NDArray[np.float64]:
    """(x, y, z, rx, ry, rz) -> (X, Y, Z, A, B, C)."""
    return np.asarray(v, dtype=np.float64)[_PERM]


def xyzabc_index_to_core(i: int) -> int:
    """Index of DOF ``i`` (0..5 in X, Y, Z, A, B, C) in the core order."""
    if not 0 <= i < 6:
        raise ValueError(f"DOF index must be in 0..5 (X, Y, Z, A, B, C), got {i}")
    return int(_PERM[i])
