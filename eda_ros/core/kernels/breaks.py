"""Break-condition kernels: Sunrise's ``breakWhen`` of a motion, evaluated at every control step on the
estimated external wrench at the TCP."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .codes import BREAK_JOINT_TORQUE, BREAK_TORQUE

# Columns of a break-condition row: the condition's constants (BreakCondition.kernel_constants), then the
# state the kernel keeps between steps (VirtualTrajectory.condition_rows builds the rows).
BRK_TYPE = 0  # codes.BREAK_* code
BRK_FRAME = 1  # 1 tool (the measured TCP frame), 0 world
BRK_USE_AXIS = 2  # 1 on the component along the axis, 0 on the magnitude
BRK_AXIS = 3  # 3 columns: unit axis in the frame [-]
BRK_THRESHOLD = 6  # [N] or [Nm]
BRK_MIN_DURATION = 7  # [s]
BRK_JOINT = 8  # joint index (BREAK_JOINT_TORQUE)
BRK_CONSTANTS = 9  # the columns above
BRK_START = 9  # [s] the motion's start time: evaluated from then on
BRK_SINCE = 10  # [s] since when the condition holds without a break; -1: it does not hold
BRK_VALUE = 11  # the value at the last evaluation [N] or [Nm]
BRK_FIRED = 12  # 1 once it fired
BRK_COLUMNS = 13

DURATION_TOLERANCE = 1e-9  # [s]: a held time this close to min_duration counts as reached


@njit(cache=True, inline="always")
def evaluate_breaks(rows: np.ndarray, t: float, wrench: np.ndarray, R: np.ndarray, J: np.ndarray) -> int:
    """Every condition row (k, BRK_COLUMNS) at time ``t`` [s] whose motion has started and that has not
    fired: its value into BRK_VALUE; while it is >= the threshold, BRK_SINCE holds the time it began to;
    once it has held for min_duration, BRK_FIRED is set. Returns how many rows fired in this call.

    The value: |f| or |f . a| of the force (BREAK_FORCE) or torque (BREAK_TORQUE) f of ``wrench`` (6,)
    [N, Nm] (world axes at the TCP), the axis a in world axes or in the measured TCP frame ``R`` (3, 3);
    BREAK_JOINT_TORQUE: |(J^T wrench)[joint]| [Nm] with ``J`` (6, n) LOCAL_WORLD_ALIGNED at the TCP. A NaN
    value (a wrench not finite) never holds. One function, indexing the rows: a helper call per row costs
    about 50 ns, the arithmetic a few."""
    fired = 0
    for i in range(rows.shape[0]):
        if t < rows[i, BRK_START] or rows[i, BRK_FIRED] != 0.0:
            continue
        kind = int(rows[i, BRK_TYPE])
        if kind == BREAK_JOINT_TORQUE:
            j = int(rows[i, BRK_JOINT])
            v = 0.0
            for r in range(6):
                v += J[r, j] * wrench[r]
            v = abs(v)
        else:
            b = 3 if kind == BREAK_TORQUE else 0
            fx, fy, fz = wrench[b], wrench[b + 1], wrench[b + 2]
            if rows[i, BRK_USE_AXIS] == 0.0:
                v = math.sqrt(fx * fx + fy * fy + fz * fz)
            else:
                ax, ay, az = rows[i, BRK_AXIS], rows[i, BRK_AXIS + 1], rows[i, BRK_AXIS + 2]
                if rows[i, BRK_FRAME] != 0.0:  # tool axis in world axes: R a
                    ax, ay, az = (
                        R[0, 0] * ax + R[0, 1] * ay + R[0, 2] * az,
                        R[1, 0] * ax + R[1, 1] * ay + R[1, 2] * az,
                        R[2, 0] * ax + R[2, 1] * ay + R[2, 2] * az,
                    )
                v = abs(fx * ax + fy * ay + fz * az)
        rows[i, BRK_VALUE] = v
        if not v >= rows[i, BRK_THRESHOLD]:
            rows[i, BRK_SINCE] = -1.0
            continue
        if rows[i, BRK_SINCE] < 0.0:
            rows[i, BRK_SINCE] = t
        if t - rows[i, BRK_SINCE] >= rows[i, BRK_MIN_DURATION] - DURATION_TOLERANCE:
            rows[i, BRK_FIRED] = 1.0
            fired += 1
    return fired
