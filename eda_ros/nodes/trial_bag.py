"""The in-process trial written as a rosbag2 bag: every control step, the topics the nodes would publish.

Same messages (built by :mod:`eda_ros.nodes.convert`), same topic names and types as the ROS graph, so
``eda-ros report`` and standard tools read in-process and ``--ros`` bags alike. Stamps are sim time.
The visual topics of ``trial_visualizer`` are written at 50 Hz (:mod:`eda_ros.visual.bag_topics`).
:func:`record_trial` runs :func:`eda_ros.trial.run_trial` with the recorder as its step hook; it lives in
the ROS layer, beside the message codecs, so the trial itself stays ROS-free.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from eda_ros.controller.config import ControllerConfig
from eda_ros.controller.eda_controller import ControllerOutput, EdaController
from eda_ros.nodes import convert
from eda_ros.recording import TrialBagWriter
from eda_ros.sequencer import Command, SequenceMachine
from eda_ros.trial import TrialResult, TrialSpec, run_trial
from eda_ros.trial.runner import IN_PROCESS, StepHook, trial_parameters
from eda_ros.visual.bag_topics import VisualTopics
from eda_ros_msgs.msg import TrialResult as TrialResultMsg
from sim_bridge.world import SimWorld

STATE_RATE = 100.0  # [Hz] of /eda/controller_state and /eda/sequencer/state, as the nodes publish them


class InProcessRecorder:
    """A step hook for :func:`eda_ros.trial.run_trial` that writes every step into ``writer``."""

    def __init__(self, writer: TrialBagWriter, joint_names: list[str], limits: ControllerConfig) -> None:
        self.writer = writer
        self.joint_names = joint_names
        self.limits = limits  # the trial's controller limits, carried by the impedance messages
        self._last_state = -1e9
        self.visual = VisualTopics()  # /tf, markers, robot_description at 50 Hz: the bag shows in 3-D

    def _w(self, topic: str, msg: object, t_ns: int) -> None:
        self.writer.write(topic, None, msg, t_ns)

    def __call__(
        self,
        t: float,
        world: SimWorld,
        ctrl: EdaController,
        seq: SequenceMachine,
        wrench: np.ndarray,
        out: ControllerOutput,
        cmds: list[Command],
    ) -> None:
        t_ns = int(round(t * 1e9))
        stamp = convert.seconds_to_stamp(t)
        q, dq, tau_meas = world.joint_state()
        js = JointState(
            name=self.joint_names, position=q.tolist(), velocity=dq.tolist(), effort=tau_meas.tolist()
        )
        js.header.stamp = stamp
        self._w("/clock", Clock(clock=stamp), t_ns)
        self._w("/joint_states", js, t_ns)
        self._w("/eda/joint_torque_command", Float64MultiArray(data=out.law.tau.tolist()), t_ns)
        for topic, w in (("/eda/external_wrench", wrench), ("/sim/contact_wrench", world.contact_wrench())):
            ws = WrenchStamped(wrench=convert.wrench_to_msg(w))
            ws.header.stamp, ws.header.frame_id = stamp, "world"
            self._w(topic, ws, t_ns)
        p, quat = world.peg_pose()
        ps = PoseStamped()
        ps.header.stamp, ps.header.frame_id = stamp, "world"
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in p)
        ps.pose.orientation.x, ps.pose.orientation.y, ps.pose.orientation.z, ps.pose.orientation.w = (
            float(v) for v in quat
        )
        self._w("/sim/peg_pose", ps, t_ns)
        self._w("/sim/insertion_depth", Float64(data=world.insertion_depth()), t_ns)
        for topic, msg in convert.command_messages(cmds, t, self.limits):
            self._w(topic, msg, t_ns)
        for topic, msg in self.visual.messages(t, stamp, world, out, wrench, seq.state.value):
            self._w(topic, msg, t_ns)
        if cmds or t - self._last_state >= 1.0 / STATE_RATE - 1e-9:
            self._last_state = t
            self._w("/eda/controller_state", convert.controller_state_msg(out, t, ctrl), t_ns)
            force = float(np.linalg.norm(wrench[:3]))
            self._w("/eda/sequencer/state", convert.sequencer_state_msg(seq, t, force), t_ns)

    def finish(self, result: TrialResult, trial_id: str) -> None:
        """Write the TrialResult message and the result into the bag's metadata, then close it."""
        t = result.sim_time_s
        msg = TrialResultMsg(
            trial_id=trial_id,
            shape=result.shape,
            hole_offset=[1e-3 * result.hole_offset_mm[0], 1e-3 * result.hole_offset_mm[1]],
            hole_yaw=float(np.radians(result.hole_yaw_deg)),
            success=result.success,
            partial_success=result.partial_success,
            reason=result.reason,
            duration=t,
            final_depth=1e-3 * result.final_depth_mm,
            max_force=result.max_force_n,
            parameters_json=json.dumps(result.parameters),
        )
        msg.header.stamp = convert.seconds_to_stamp(t)
        self._w("/eda/trial_result", msg, int(round(t * 1e9)))
        # the TrialResult message's field names too, as trial_recorder stores them for ROS trials
        self.writer.set_result(
            {
                **result.to_dict(),
                "trial_id": trial_id,
                "max_force": result.max_force_n,
                "final_depth": 1e-3 * result.final_depth_mm,
                "duration": t,
            }
        )
        self.writer.close()


def record_trial(
    spec: TrialSpec,
    bag: Path | None,
    world: SimWorld | None = None,
    controller_values: dict[str, Any] | None = None,
    on_step: StepHook | None = None,
) -> TrialResult:
    """:func:`eda_ros.trial.run_trial` whose every step is also written into the rosbag2 bag directory
    ``bag`` (it must not exist); ``bag`` None runs the trial unrecorded. The bag is closed when the trial
    raises; it then has no result."""
    if bag is None:
        return run_trial(spec, world, controller_values, on_step)
    config, params = trial_parameters(spec, controller_values)
    meta = {
        "trial_id": bag.name,
        "shape": spec.shape,
        "hole_offset": [spec.hole_dx, spec.hole_dy],
        "hole_yaw": spec.hole_yaw,
        "seed": spec.seed,
        "parameters": params.values,
        "sequence": spec.sequence,
        "runner": IN_PROCESS,
    }
    recorder = InProcessRecorder(TrialBagWriter(bag, meta), [f"lbr_iiwa_joint_{i}" for i in range(1, 8)],
                                 config)

    def both(*a: Any) -> None:
        recorder(*a)
        if on_step is not None:
            on_step(*a)

    try:
        result = run_trial(spec, world, controller_values, both)
    except BaseException:
        recorder.writer.close()
        raise
    recorder.finish(result, bag.name)
    return result
