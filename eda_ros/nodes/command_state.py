"""What the impedance controller node does with the robot: its command states and, in one table, the
transitions allowed between them.

The ROS lifecycle (unconfigured, inactive, active) says whether the node may command; the command state
says whether it does. ``commanding`` states send torques (or, tripped, have sent the hold torque and
re-arm by themselves); ``pending`` states set x0 at the measured pose on the next (steady) joint state.
"""

from __future__ import annotations

from enum import Enum


class CommandState(Enum):
    """A command state of the impedance controller node; ``commanding`` and ``pending`` are plain
    attributes (read by the 1 kHz loop without a call)."""

    #: no model, no subscriptions
    UNCONFIGURED = ("unconfigured", False, False)
    #: configured, not commanding
    INACTIVE = ("inactive", False, False)
    #: activated: waiting for (a steady stream of) joint states and the start-up checks' inputs
    WAITING = ("waiting", False, True)
    #: a start-up check failed: quiet until deactivated and activated again
    REFUSED = ("refused", False, False)
    #: commanding from x0 at the measured pose; the first command is checked against the hold torque
    ARMED = ("armed", True, False)
    #: commanding
    COMMANDING = ("commanding", True, False)
    #: commanding; the joint states' clock went back: x0 is re-armed on the next steady joint state
    REARMING = ("rearming", True, True)
    #: the watchdog sent the hold torque; re-armed once joint states are steady again
    TRIPPED = ("tripped", True, False)
    #: the hold torque was sent (a failed step or loop, a signal, shutdown): quiet until deactivated
    HELD = ("held", False, False)

    def __init__(self, label: str, commanding: bool, pending: bool) -> None:
        self.label = label
        self.commanding = commanding
        self.pending = pending


S = CommandState
_STARTS = (S.ARMED, S.WAITING, S.REFUSED)  # where an attempt to start commanding ends
#: from -> the states it may go to (deactivation, to INACTIVE, is allowed from every configured state)
TRANSITIONS: dict[CommandState, frozenset[CommandState]] = {
    S.UNCONFIGURED: frozenset({S.INACTIVE}),
    S.INACTIVE: frozenset({S.UNCONFIGURED, *_STARTS}),
    S.WAITING: frozenset(_STARTS),
    S.REFUSED: frozenset(),
    S.ARMED: frozenset({S.COMMANDING, S.REARMING, S.TRIPPED, S.HELD, *_STARTS}),
    S.COMMANDING: frozenset({S.REARMING, S.TRIPPED, S.HELD, *_STARTS}),
    # a refusal seen before the re-arm keeps commanding from the old x0 (the refusal is reported)
    S.REARMING: frozenset({S.COMMANDING, S.TRIPPED, S.HELD, *_STARTS}),
    S.TRIPPED: frozenset({S.HELD, *_STARTS}),
    S.HELD: frozenset(),
}


def check_transition(current: CommandState, new: CommandState) -> None:
    """RuntimeError unless ``current`` may go to ``new`` (:data:`TRANSITIONS`; staying is allowed)."""
    if new is current or new in TRANSITIONS[current]:
        return
    if new is S.INACTIVE and current is not S.UNCONFIGURED:
        return
    raise RuntimeError(f"impedance_controller: no transition from {current.label} to {new.label}")
