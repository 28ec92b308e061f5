"""The impedance controller node's command states: one table of transitions, checked on every change."""

from __future__ import annotations

import pytest

from eda_ros.nodes.command_state import TRANSITIONS, CommandState, check_transition

S = CommandState


def test_every_state_has_a_row_and_is_reached_from_unconfigured() -> None:
    assert set(TRANSITIONS) == set(S)
    reached, todo = {S.UNCONFIGURED}, [S.UNCONFIGURED]
    while todo:
        for new in TRANSITIONS[todo.pop()] | {S.INACTIVE}:
            if new not in reached:
                reached.add(new)
                todo.append(new)
    assert reached == set(S)


def test_only_commanding_states_send_torques_and_pending_ones_arm_on_the_next_state() -> None:
    assert {s for s in S if s.commanding} == {S.ARMED, S.COMMANDING, S.REARMING, S.TRIPPED}
    assert {s for s in S if s.pending} == {S.WAITING, S.REARMING}


@pytest.mark.parametrize("current", [s for s in S if s is not S.UNCONFIGURED])
def test_deactivation_is_allowed_from_every_configured_state(current: CommandState) -> None:
    check_transition(current, S.INACTIVE)


@pytest.mark.parametrize(
    ("current", "new"),
    [
        (S.UNCONFIGURED, S.ARMED),  # activation needs a configured node
        (S.REFUSED, S.ARMED),  # a refusal holds until deactivated
        (S.HELD, S.COMMANDING),  # the hold torque is the last command
        (S.TRIPPED, S.COMMANDING),  # a trip re-arms x0 (ARMED) before commanding again
        (S.WAITING, S.COMMANDING),  # the first command is checked (ARMED) first
    ],
)
def test_a_transition_outside_the_table_raises_naming_both_states(
    current: CommandState, new: CommandState
) -> None:
    with pytest.raises(RuntimeError, match=f"no transition from {current.label} to {new.label}"):
        check_transition(current, new)
