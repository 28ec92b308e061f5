"""Peg-in-hole sequences as explicit, ROS-free state machines: Algorithm 1 of the paper and the authors'
real-robot campaign protocol. :data:`SEQUENCES` names each with its machine and parameter class."""

from collections.abc import Mapping
from typing import Any

from eda_ros.controller.config import ControllerConfig

from ._algorithm1 import (
    ALGORITHM1_SCHEMA,
    TRANSITIONS,
    Algorithm1,
    Algorithm1Params,
    State,
)
from ._commands import (
    Cancel,
    Command,
    HoldPose,
    Observation,
    SendOscillation,
    SendSubmovement,
    SetImpedance,
    TaskFrame,
)
from ._machine import SequenceMachine, SequenceParams
from ._protocol import PROTOCOL_SCHEMA, CampaignProtocol, ProtocolParams
from ._protocol import TRANSITIONS as PROTOCOL_TRANSITIONS
from ._protocol import State as ProtocolState

#: name -> (state machine, its parameter class); ``eda-ros trial/sweep/campaign --sequence NAME``
SEQUENCES: dict[str, tuple[type[SequenceMachine], type[SequenceParams]]] = {
    "algorithm1": (Algorithm1, Algorithm1Params),
    "protocol": (CampaignProtocol, ProtocolParams),
}


def controller_config(sequence: str, values: Mapping[str, Any] | None = None) -> ControllerConfig:
    """The controller config a trial of ``sequence`` runs with: the sequence's ``CONTROLLER_VALUES``
    (e.g. the protocol's looser path deviation) over the controller's defaults, then ``values``;
    ValueError naming a bad field. The in-process trial builds its controller from it, and
    primitive_sequencer sends its limits with every impedance."""
    machine = SEQUENCES[sequence][0] if sequence in SEQUENCES else SequenceMachine
    return ControllerConfig.from_values({**machine.CONTROLLER_VALUES, **(values or {})})

__all__ = [
    "ALGORITHM1_SCHEMA",
    "PROTOCOL_SCHEMA",
    "PROTOCOL_TRANSITIONS",
    "SEQUENCES",
    "TRANSITIONS",
    "Algorithm1",
    "Algorithm1Params",
    "CampaignProtocol",
    "Cancel",
    "Command",
    "HoldPose",
    "Observation",
    "ProtocolParams",
    "ProtocolState",
    "SendOscillation",
    "SendSubmovement",
    "SequenceMachine",
    "SequenceParams",
    "SetImpedance",
    "State",
    "TaskFrame",
    "controller_config",
]
