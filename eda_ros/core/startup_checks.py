"""Checks before a controller commands a real robot (as lbr_fri_ros2_stack and Sunrise make them).

Each returns "" when the check passes, else the reason, naming what was measured and the limit, so the
node can refuse to command and say why. ROS-free; SI units.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray


def state_period_error(
    stamps: Sequence[float], period: float, tolerance: float, counts: Sequence[int] | None = None
) -> str:
    """The joint-state stream's median period against ``period`` [s]: refused when |median / period - 1| >
    ``tolerance``. ``stamps`` [s] of the states looked at; ``counts``: how many states had arrived by each
    (default one each), so a reader that looks at every other state still measures the stream's period.
    Stamps that do not advance are skipped."""
    n = np.diff(np.asarray(counts if counts is not None else range(len(stamps)), dtype=np.float64))
    diffs = np.diff(np.asarray(stamps, dtype=np.float64))
    keep = (diffs > 0.0) & (n > 0.0)
    diffs = diffs[keep] / n[keep]
    if diffs.size == 0:
        return f"state period: the last {len(stamps)} joint states carry no advancing stamps"
    median = float(np.median(diffs))
    if abs(median / period - 1.0) > tolerance:
        return (f"state period: joint states come every {median * 1e3:.3f} ms (median of {diffs.size}), "
                f"the robot profile expects {period * 1e3:.3f} ms +- {tolerance * 100:.0f} %")
    return ""


def external_wrench_error(wrench: NDArray[np.float64], max_force: float, max_torque: float) -> str:
    """The external wrench (6,) [N, Nm] at activation against |F| <= ``max_force`` and |M| <=
    ``max_torque`` (0 = that part unchecked): someone or something touches the robot."""
    f = float(np.linalg.norm(wrench[:3]))
    m = float(np.linalg.norm(wrench[3:]))
    if (max_force > 0.0 and f > max_force) or (max_torque > 0.0 and m > max_torque):
        return (f"external wrench at activation: |F| = {f:.2f} N, |M| = {m:.2f} Nm exceeds the robot "
                f"profile's {max_force:g} N / {max_torque:g} Nm (is someone touching the robot?)")
    return ""


def first_command_error(
    tau: NDArray[np.float64], hold: NDArray[np.float64], rate_limit: NDArray[np.float64], period: float
) -> str:
    """The first torque command (n,) [Nm] against the hold torque: each joint may differ by at most
    ``rate_limit`` [Nm/s] x ``period`` [s]."""
    step = np.asarray(rate_limit, dtype=np.float64) * period
    excess = np.abs(tau - hold) - step * (1.0 + 1e-9)
    if np.any(excess > 0.0):
        i = int(np.argmax(excess))
        return (f"first command: joint {i + 1} would jump {abs(tau[i] - hold[i]):.3f} Nm from the hold "
                f"torque {hold[i]:.3f} Nm, the torque-rate limit allows {step[i]:.3f} Nm per cycle")
    return ""
