"""What a sequence sees (:class:`Observation`, the taught :class:`TaskFrame`) and the commands it returns.

The in-process trial carries the commands out on ``EdaController`` (``eda_ros.trial.runner``); the
``primitive_sequencer`` node publishes them (``eda_ros.nodes.convert.command_messages``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from eda_ros.core.impedance import CartesianImpedance
from eda_ros.primitives import BreakCondition


@dataclass(frozen=True)
class TaskFrame:
    """The nominal hole (taught, not measured): entry centre p [m] on the top surface, and R_final, the TCP
    orientation of a peg aligned with the nominal hole (tool z pointing into the hole)."""

    p: NDArray[np.float64]
    R_final: NDArray[np.float64]

    @property
    def axis_in(self) -> NDArray[np.float64]:
        """Unit vector pointing into the hole (tool z of the final pose), world."""
        return self.R_final[:, 2]


@dataclass
class Observation:
    """What the sequencer sees at time t [s]: TCP pose (p [m], R) and estimated external wrench (6,)
    [N, Nm] (world axes), the ids of the submovements the controller reports running (None: not
    reported; motions are then timed from the command times, exact when commands act at once) and of
    those it reports stopped by a break condition (None: not reported; the sequence then checks its
    force conditions on ``wrench`` itself and cancels), and the controller's count of limit stops with
    the last one's text (None: not reported; see :attr:`SequenceMachine.fault`)."""

    t: float
    p: NDArray[np.float64]
    R: NDArray[np.float64]
    wrench: NDArray[np.float64]
    active_submovements: frozenset[int] | None = None
    broken_submovements: frozenset[int] | None = None
    safety_stops: int | None = None
    safety_stop: str = ""


@dataclass(frozen=True)
class SetImpedance:
    """Change Z, blended over transition [s]."""

    impedance: CartesianImpedance
    transition: float


@dataclass(frozen=True)
class SendSubmovement:
    """A submovement: displacement (3,) [m] and rotation (3,) [rad] in ``frame``, or an absolute target;
    the controller stops it when one of ``break_conditions`` fires."""

    id: int
    duration: float
    displacement: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    rotation: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    frame: str = "tool"
    target: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
    break_conditions: tuple[BreakCondition, ...] = ()


@dataclass(frozen=True)
class SendOscillation:
    """A force-type oscillation: amplitude (6,) [N, Nm] in core order (tool frame), frequency [Hz]."""

    id: int
    amplitude: NDArray[np.float64]
    frequency: float
    rise_time: float


@dataclass(frozen=True)
class Cancel:
    """Stop primitives by id."""

    ids: tuple[int, ...]


@dataclass(frozen=True)
class HoldPose:
    """x0 jumps to the pose (p [m], R) (the measured one: the robot stops where it is), primitives dropped."""

    p: NDArray[np.float64]
    R: NDArray[np.float64]


Command = SetImpedance | SendSubmovement | SendOscillation | Cancel | HoldPose
