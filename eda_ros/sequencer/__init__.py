"""Algorithm 1 (peg-in-hole without vision) as an explicit, ROS-free state machine."""

from ._algorithm1 import (
    ALGORITHM1_SCHEMA,
    TRANSITIONS,
    Algorithm1,
    Algorithm1Params,
    Cancel,
    Observation,
    SendOscillation,
    SendSubmovement,
    SetImpedance,
    State,
    TaskFrame,
)

__all__ = [
    "ALGORITHM1_SCHEMA",
    "TRANSITIONS",
    "Algorithm1",
    "Algorithm1Params",
    "Cancel",
    "Observation",
    "SendOscillation",
    "SendSubmovement",
    "SetImpedance",
    "State",
    "TaskFrame",
]
