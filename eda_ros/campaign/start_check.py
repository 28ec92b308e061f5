"""Before a trial on the robot: is the peg out of the hole and the robot near the protocol's start pose?

The protocol's LIFT and START bring the robot back between trials; START moves position controlled in a
straight line to the start pose, ``start_offset`` [m] from the taught hole entry. From a pose far from it
(the robot jogged elsewhere, a driver restarted at another pose) that line would sweep the peg across the
cell, and with the peg still in the hole it would drag it through the wall: the campaign pauses instead.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

PEG_CLEARANCE = 0.001  # [m] the peg's tip must be this far above the hole entry before a trial
# [m] the TCP's farthest distance from the start pose: the end of LIFT is 0.12 m from it (0.175 m above
# the final pose), the simulator's home pose 0.03 m
START_TOLERANCE = 0.25


def start_problem(tcp: ArrayLike, hole_entry: ArrayLike, start_offset: ArrayLike,
                  tolerance: float = START_TOLERANCE) -> str:
    """'' if the TCP (3,) [m, world] is ``PEG_CLEARANCE`` above the hole entry (3,) [m] and within
    ``tolerance`` [m] of the start position (hole entry + ``start_offset``); otherwise what was found and
    what to do."""
    p = np.asarray(tcp, dtype=np.float64)
    hole = np.asarray(hole_entry, dtype=np.float64)
    low = hole[2] + PEG_CLEARANCE - p[2]
    if low > 0.0:
        return f"the TCP is at z {1e3 * p[2]:.1f} mm, {1e3 * low:.1f} mm too low: lift the peg out"
    start = hole + np.asarray(start_offset, dtype=np.float64)
    far = float(np.linalg.norm(p - start))
    if far > tolerance:
        where = ", ".join(f"{1e3 * v:.0f}" for v in start)
        return (f"the TCP is {1e3 * far:.0f} mm from the start position ({where}) mm, more than "
                f"{1e3 * tolerance:.0f} mm: jog the robot near it")
    return ""
