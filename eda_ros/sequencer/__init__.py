"""Peg-in-hole sequences as explicit, ROS-free state machines: Algorithm 1 of the paper and the authors'
real-robot campaign protocol. :data:`SEQUENCES` names each with its machine and parameter class."""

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
]
