"""The ``primitive_sequencer`` node over DDS, fed by a test-side node that plays the controller.

The probe publishes ``/eda/controller_state`` (TCP pose + clock) and ``/eda/external_wrench`` itself, so
the goal handling is tested without a simulator: a goal sent before any state waits for it (a trial
started right after the nodes must not fail), fails with a named reason when the inputs never come
(a state, or a controller subscribed to the commands), a goal starts from a state received after it
arrived (not from the last state of a controller that has died since), and a bad override is rejected
before anything moves.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
import rclpy
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import spin_until

from eda_ros.nodes.convert import seconds_to_stamp
from eda_ros_msgs.action import Assemble
from eda_ros_msgs.msg import Cancel, CartesianImpedance, ControllerState, Oscillation, Submovement

pytestmark = pytest.mark.slow

SEQ = ["-m", "eda_ros.nodes.primitive_sequencer", "--ros-args", "-p", "state_timeout:=2.0"]
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


class FakeController:
    """Publishes a controller state (TCP 10 cm above the hole) and a zero wrench at 100 Hz of its clock."""

    def __init__(self) -> None:
        self.node = Node("sequencer_test_probe")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.pub_state = self.node.create_publisher(ControllerState, "/eda/controller_state", 10)
        self.pub_wrench = self.node.create_publisher(WrenchStamped, "/eda/external_wrench", 10)
        self.submovements: list[Submovement] = []
        self.node.create_subscription(Submovement, "/eda/submovement", self.submovements.append, RELIABLE)
        self.command_subs = [
            self.node.create_subscription(msg, topic, lambda _: None, RELIABLE)
            for msg, topic in (
                (Oscillation, "/eda/oscillation"),
                (CartesianImpedance, "/eda/impedance"),
                (Cancel, "/eda/cancel"),
                (PoseStamped, "/eda/virtual_trajectory"),
            )
        ]
        self.client = ActionClient(self.node, Assemble, "/eda/assemble")
        self.t = 0.0
        self.publishing = False
        self.node.create_timer(0.01, self._tick)

    def _tick(self) -> None:
        if not self.publishing:
            return
        self.t += 0.01
        wrench = WrenchStamped()
        wrench.header.stamp = seconds_to_stamp(self.t)
        self.pub_wrench.publish(wrench)
        state = ControllerState()
        state.header.stamp = seconds_to_stamp(self.t)
        state.x.position.x, state.x.position.y, state.x.position.z = 0.58, 0.0, 0.25
        state.x.orientation.x, state.x.orientation.w = 1.0, 0.0  # tool z pointing down
        self.pub_state.publish(state)

    def spin_until(self, cond: Any, timeout: float) -> bool:
        return spin_until(self.executor, cond, timeout)

    def send(self, keys: list[str] | None = None, values: list[float] | None = None) -> Any:
        assert self.client.wait_for_server(timeout_sec=60.0), "/eda/assemble not available"
        future = self.client.send_goal_async(
            Assemble.Goal(override_keys=keys or [], override_values=values or [])
        )
        assert self.spin_until(future.done, 30.0), "goal not answered"
        return future.result()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def probe(ros_process: Any) -> Iterator[FakeController]:
    seq = ros_process(SEQ, name="primitive_sequencer")
    rclpy.init()
    fake = FakeController()
    try:
        yield fake
        assert seq.running(), "the sequencer died:\n" + seq.output()
    finally:
        fake.close()
        rclpy.try_shutdown()


def test_a_goal_without_controller_state_fails_naming_it(probe: FakeController) -> None:
    handle = probe.send()
    assert handle.accepted
    result = handle.get_result_async()
    assert probe.spin_until(result.done, 30.0)
    res = result.result()
    assert res.status == GoalStatus.STATUS_ABORTED
    assert not res.result.success
    assert res.result.reason == "no /eda/controller_state received within 2 s"
    assert probe.submovements == [], "nothing may move without a state"


def test_a_goal_without_a_controller_listening_fails_naming_the_topic(probe: FakeController) -> None:
    for sub in probe.command_subs:
        probe.node.destroy_subscription(sub)
    probe.publishing = True
    handle = probe.send()
    result = handle.get_result_async()
    assert probe.spin_until(result.done, 30.0)
    res = result.result()
    assert res.status == GoalStatus.STATUS_ABORTED
    assert res.result.reason.startswith("no subscriber on /eda/oscillation"), res.result.reason
    assert probe.submovements == [], "no command may go out to a controller that is not listening"


def test_a_goal_sent_before_the_first_state_waits_for_it(probe: FakeController) -> None:
    handle = probe.send()
    assert handle.accepted
    probe.spin_until(lambda: False, 0.5)
    assert probe.submovements == []
    probe.publishing = True
    assert probe.spin_until(lambda: len(probe.submovements) > 0, 30.0), "APPROACH never started"
    result = handle.get_result_async()
    cancel = handle.cancel_goal_async()
    assert probe.spin_until(cancel.done, 30.0)
    assert probe.spin_until(result.done, 30.0)
    res = result.result()
    assert res.status == GoalStatus.STATUS_CANCELED
    assert res.result.reason == "cancelled by the client"


def test_a_goal_after_the_controller_fell_silent_waits_for_a_new_state(probe: FakeController) -> None:
    """A controller killed and respawned: the sequencer has its last state, but a goal must start from
    a state of the controller that runs now, not from that one."""
    probe.publishing = True
    heard = probe.pub_state.get_subscription_count
    assert probe.spin_until(lambda: heard() > 0 and probe.client.server_is_ready(), 60.0)
    t_heard = probe.t
    assert probe.spin_until(lambda: probe.t > t_heard + 0.5, 30.0)
    probe.publishing = False  # the controller died; the sequencer keeps its last state and wrench
    probe.spin_until(lambda: False, 0.3)
    handle = probe.send()
    assert handle.accepted
    probe.spin_until(lambda: False, 1.0)
    assert probe.submovements == [], "a goal started from the state of a controller that is gone"
    probe.publishing = True  # the respawned controller's states
    assert probe.spin_until(lambda: len(probe.submovements) > 0, 30.0), "APPROACH never started"
    result = handle.get_result_async()
    cancel = handle.cancel_goal_async()
    assert probe.spin_until(cancel.done, 30.0)
    assert probe.spin_until(result.done, 30.0)
    assert result.result().result.reason == "cancelled by the client"


def test_a_bad_override_is_rejected_before_anything_moves(probe: FakeController) -> None:
    probe.publishing = True
    for keys, values in ((["no_such_key"], [1.0]), (["incline"], [float("nan")]), (["incline"], [])):
        handle = probe.send(keys, values)
        assert not handle.accepted, f"{keys}={values} accepted"
    probe.spin_until(lambda: False, 0.3)
    assert probe.submovements == []


LOADED_AFTER_A_GOAL_START = """
import sys
import numpy as np
import rclpy
from numba.core.registry import CPUDispatcher
from eda_ros.nodes import convert
from eda_ros.nodes.primitive_sequencer import PrimitiveSequencerNode
from eda_ros.sequencer import Algorithm1, Algorithm1Params, Observation, TaskFrame

def loaded():
    return sum(len(v.signatures) for name, m in list(sys.modules.items()) if name.startswith("eda_ros")
               for v in list(vars(m).values()) if isinstance(v, CPUDispatcher))

rclpy.init()
node = PrimitiveSequencerNode()
before = loaded()
R = np.array([[1.0, 0.0, 0.0], [0.0, -0.8, -0.6], [0.0, 0.6, -0.8]])
task = TaskFrame(np.array([0.58, 0.0, 0.15]), R)
seq = Algorithm1(Algorithm1Params.from_values({"incline_angle": 0.1}), task)
convert.command_messages(seq.start(Observation(2.5, np.array([0.5, 0.1, 0.3]), R, np.ones(6))), 0.0)
print(before, loaded())
"""


def test_the_node_loads_the_compiled_code_of_a_goal_start_before_it_offers_the_action() -> None:
    """A goal's first commands follow its observation at once: loading compiled code on the first goal
    (seconds on a busy machine) would start the approach late on a lockstep simulation's clock."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", LOADED_AFTER_A_GOAL_START], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    before, after = (int(x) for x in done.stdout.split())
    assert before > 0 and after == before, done.stdout
