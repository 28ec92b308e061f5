"""The virtual trajectory x0(t) = base pose (+) sum of submovements (+) sum of oscillations."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from eda_ros.core import so3
from eda_ros.core.kernels.breaks import (
    BRK_COLUMNS,
    BRK_CONSTANTS,
    BRK_FIRED,
    BRK_SINCE,
    BRK_START,
    BRK_VALUE,
)
from eda_ros.core.kernels.trajectory import OSC_COLUMNS, TrajectoryPoint, TrajectoryRows, compose_trajectory
from eda_ros.core.validation import finite_array

from ._oscillation import Oscillation
from ._submovement import Submovement

_NO_SUBMOVEMENT = np.zeros((0, 9))
_NO_OSCILLATION = np.zeros((0, OSC_COLUMNS))
_NO_CONDITION = np.zeros((0, BRK_COLUMNS))
_STATE = slice(BRK_SINCE, BRK_COLUMNS)  # the columns the kernel keeps between steps
_FRESH = np.zeros(BRK_COLUMNS - BRK_SINCE)  # their values before the first evaluation: does not hold
_FRESH[0] = -1.0

#: a row of :meth:`VirtualTrajectory.condition_rows`: the motion and the index of its condition
ConditionOwner = tuple[Submovement | Oscillation, int]


class VirtualTrajectory:
    """x0(t): a base pose, submovements that superpose, and oscillations overlaid on top.

    Translations superpose by addition. Rotations compose in start-time order,
    R = exp(s_n w_n) ... exp(s_1 w_1) R_base, so each submovement keeps its unimodal angular speed
    and the whole composition is exact on SO(3); finished submovements are folded into the base once
    every earlier-started one has finished, so the lists stay short. Oscillation offsets o(t) are then
    applied: p += o_lin, R = exp(o_rot) R (tool-frame offsets are rotated by the submovement pose).

    Evaluate with non-decreasing times after a submovement has finished (folding assumes it).
    The break conditions of the primitives still running (not cancelled) are the rows of
    :meth:`condition_rows`, evaluated by the controller's step.
    """

    def __init__(self, p_base: ArrayLike, R_base: ArrayLike) -> None:
        self.reset(p_base, R_base)

    def reset(self, p_base: ArrayLike, R_base: ArrayLike) -> None:
        """Set the base pose and drop every primitive (x0 holds still at the base)."""
        self.p_base = finite_array("trajectory.base.position", p_base, (3,))
        R = finite_array("trajectory.base.orientation", R_base, (3, 3))
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0.0:
            raise ValueError("trajectory.base.orientation: not a rotation matrix")
        self.R_base = R
        self.submovements: list[Submovement] = []
        self.oscillations: list[Oscillation] = []
        # the rows of kernel_inputs, constants filled in, built again whenever a list changes
        self._sub_table: NDArray[np.float64] | None = None
        self._osc_table: NDArray[np.float64] | None = None
        self._cond_table: NDArray[np.float64] | None = None
        self._cond_rows_kept = _NO_CONDITION  # the last rows built, whose state carries over
        self.condition_owners: list[ConditionOwner] = []
        self._next_drop = -math.inf  # [s] kernel_inputs folds or drops nothing before it

    def add_submovement(self, sm: Submovement, t_now: float) -> Submovement:
        """Add ``sm`` (a tool-frame one in x0 axes at max(t_now, start)); returns it in world axes."""
        if sm.frame == "tool":
            sm = sm.in_world(self._sub_pose(max(t_now, sm.start_time))[1])
        self.submovements.append(sm)
        self.submovements.sort(key=lambda m: m.start_time)
        self._sub_table = None
        self._next_drop = -math.inf
        if sm.break_conditions:
            self._cond_table = None
        return sm

    def add_oscillation(self, osc: Oscillation) -> None:
        """Overlay ``osc``."""
        self.oscillations.append(osc)
        self._osc_table = None
        self._next_drop = -math.inf
        if osc.break_conditions:
            self._cond_table = None

    def cancel(self, ids: set[int] | None, t: float) -> list[int]:
        """Stop primitives whose id is in ``ids`` (None = all) at ``t`` [s]; returns the ids stopped."""
        stopped = []
        prims: list[Submovement | Oscillation] = [*self.submovements, *self.oscillations]
        for prim in prims:
            if (ids is None or prim.id in ids) and not prim.finished(t):
                prim.cancel(t)
                stopped.append(prim.id)
                if prim.break_conditions:
                    self._cond_table = None
        self._next_drop = -math.inf
        return stopped

    def stop(self, prim: Submovement | Oscillation, t: float) -> None:
        """Stop the one primitive ``prim`` at ``t`` [s] (as :meth:`cancel` does)."""
        prim.cancel(t)
        self._cond_table = None
        self._next_drop = -math.inf

    def condition_rows(self) -> NDArray[np.float64]:
        """The rows of ``kernels.breaks.evaluate_breaks`` (k, BRK_COLUMNS), one per condition of the
        primitives not cancelled, in :attr:`condition_owners` order; the kernel's state of a condition
        carries over when the rows are built again. The array is this trajectory's own."""
        table = self._cond_table
        if table is None:
            old = {(id(prim), i): row for (prim, i), row in
                   zip(self.condition_owners, self._cond_rows_kept, strict=True)}
            prims: list[Submovement | Oscillation] = [*self.submovements, *self.oscillations]
            owners = [(prim, i) for prim in prims if prim.cancel_time is None
                      for i in range(len(prim.break_conditions))]
            table = np.zeros((len(owners), BRK_COLUMNS)) if owners else _NO_CONDITION
            for k, (prim, i) in enumerate(owners):
                table[k, :BRK_CONSTANTS] = prim.break_conditions[i].kernel_constants
                table[k, BRK_START] = prim.start_time
                kept = old.get((id(prim), i))
                table[k, _STATE] = kept[_STATE] if kept is not None else _FRESH
            self._cond_table = table
            self.condition_owners = owners
            self._cond_rows_kept = table
        return table

    def fired_conditions(self) -> list[tuple[Submovement | Oscillation, int, float]]:
        """(primitive, index of its condition, value [N or Nm]) of every condition row that fired."""
        table = self.condition_rows()
        return [(prim, i, float(table[k, BRK_VALUE]))
                for k, (prim, i) in enumerate(self.condition_owners) if table[k, BRK_FIRED] != 0.0]

    def active_ids(self, t: float) -> tuple[list[int], list[int]]:
        """Ids of the submovements and oscillations still changing x0 at ``t``."""
        return (
            [m.id for m in self.submovements if not m.finished(t)],
            [o.id for o in self.oscillations if not o.finished(t)],
        )

    def pose_at(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(p, R) of x0 from the base and submovements only, at ``t`` (used to resolve targets)."""
        p, R, _, _ = self._sub_pose(t)
        return p, R

    def evaluate(self, t: float) -> TrajectoryPoint:
        """x0, its twist and acceleration at ``t`` [s], all exact (analytic derivatives)."""
        p_base, R_base, subs, oscs = rows = self.kernel_inputs(t)
        if not subs.shape[0] and not oscs.shape[0]:
            # x0 holds still at the base: nothing to compose
            return TrajectoryPoint(p_base.copy(), R_base.copy(), np.zeros(6), np.zeros(6))
        point = TrajectoryPoint(np.empty(3), np.empty((3, 3)), np.empty(6), np.empty(6))
        compose_trajectory(*rows, *point.buffers())
        return point

    def kernel_inputs(self, t: float) -> TrajectoryRows:
        """What ``compose_trajectory`` needs for x0 at ``t`` [s] (finished primitives folded into the
        base or dropped first; the same non-decreasing times as :meth:`evaluate`). The row arrays are this
        trajectory's own: the next call overwrites them."""
        if t >= self._next_drop:
            self._drop_finished(t)
        return self.p_base, self.R_base, self._sub_rows(t), self._osc_rows(t)

    def _drop_finished(self, t: float) -> None:
        """Fold the submovements finished by ``t`` [s], drop the finished oscillations, and note when the
        next one finishes (a change of the lists notes it anew)."""
        if self.submovements:
            self._fold(t)
        for osc in self.oscillations:
            if osc.finished(t):
                self.oscillations = [o for o in self.oscillations if not o.finished(t)]
                self._osc_table = None
                self._cond_table = None
                break
        # _fold waits for the first submovement (start order), then folds every finished one after it
        ends = [o.end_time for o in self.oscillations]
        if self.submovements:
            first = self.submovements[0]
            cancel = first.cancel_time
            ends.append(first.end_time if cancel is None else min(first.end_time, cancel))
        self._next_drop = min(ends, default=math.inf)

    def _sub_rows(self, t: float) -> NDArray[np.float64]:
        """The submovement rows of ``compose_trajectory`` at ``t`` [s]."""
        subs = self.submovements
        if not subs:
            return _NO_SUBMOVEMENT
        table = self._sub_table
        if table is None:
            table = self._sub_table = np.array([[0.0, 0.0, 0.0, *sm.kernel_constants] for sm in subs])
        for i, sm in enumerate(subs):
            table[i, 0], table[i, 1], table[i, 2] = sm.profile(t)
        return table

    def _osc_rows(self, t: float) -> NDArray[np.float64]:
        """The oscillation rows of ``compose_trajectory`` at ``t`` [s]: one per oscillation whose
        envelope is not zero there."""
        oscs = self.oscillations
        if not oscs:
            return _NO_OSCILLATION
        table = self._osc_table
        if table is None:
            table = self._osc_table = np.array([[0.0] * 4 + osc.kernel_constants for osc in oscs])
        for i, osc in enumerate(oscs):
            e, de, dde = osc.envelope(t)
            if e == 0.0 and de == 0.0 and dde == 0.0:  # one has not started (or has just ended): the others
                rows = [row for row in (o.kernel_row(t) for o in oscs) if row is not None]
                return np.array(rows) if rows else _NO_OSCILLATION
            table[i, 0], table[i, 1], table[i, 2], table[i, 3] = e, de, dde, t - osc.start_time
        return table

    def _sub_pose(
        self, t: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(p, R, twist, accel) of x0 from the base and submovements only, at ``t`` [s]."""
        p, R, twist, accel = np.empty(3), np.empty((3, 3)), np.empty(6), np.empty(6)
        subs = self._sub_rows(t)
        compose_trajectory(self.p_base, self.R_base, subs, _NO_OSCILLATION, p, R, twist, accel)
        return p, R, twist, accel

    def _fold(self, t: float) -> None:
        while self.submovements and self.submovements[0].finished(t):
            sm = self.submovements.pop(0)
            self._sub_table = None
            if sm.break_conditions:
                self._cond_table = None
            s = sm.profile(t)[0]
            self.p_base = self.p_base + s * sm.displacement
            self.R_base = so3.exp3(s * sm.rotation) @ self.R_base
