"""``--backend ros``: the campaign on a robot, one trial at a time through the running nodes.

The trials go to ``primitive_sequencer``'s ``/eda/assemble`` action, which commands
``impedance_controller``, which drives whatever robot stack answers (a real iiwa through kuka_drivers or
lbr_fri_ros2_stack, or ``sim_bridge`` under a robot profile). The robot is not reset between trials: the
protocol's LIFT and START bring it back. Before each trial the backend checks that the robot answers and
that the peg is out of the hole and the robot near the start pose (``start_check``); otherwise the
campaign pauses and says what it found.

A trial spoiled by a fault is returned with ``fault`` (its reason) instead of an outcome, so the driver
stores it as a fault and runs the key again: a goal the sequencer refuses or ends on lost inputs
(``Assemble.Result.faulted``), the controller's watchdog, lost ``/eda/controller_state`` (a controller
or driver restart), or no result in time.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections import deque
from pathlib import Path
from typing import TYPE_CHECKING, Any

from eda_ros.campaign.backend_base import OperatorStop, Outcome
from eda_ros.campaign.job import Job
from eda_ros.campaign.operator import Operator
from eda_ros.campaign.start_check import start_problem

if TYPE_CHECKING:
    from eda_ros.campaign.live_page import CampaignPage

ANSWER_TIMEOUT = 10.0  # [s] wall clock: the robot must answer within this, at start and before a trial
STATE_SILENCE = 2.0  # [s] wall clock without /eda/controller_state during a trial: a fault
TRIAL_TIMEOUT = 180.0  # [s] wall clock for one trial's result
RECOVERY_TIMEOUT = 60.0  # [s] wall clock after a fault for the robot to answer again (a respawn, a re-arm)
FINAL_STATES = ("", "IDLE", "SUCCEEDED", "FAILED")  # sequencer states in which no trial runs
OPERATOR_STOP = "stopped by the operator (Ctrl-C)"


class RobotNotAnswering(ValueError):
    """No ``/eda/assemble`` action server or no ``/eda/controller_state`` within the answer timeout."""


def goal_overrides(overrides: dict[str, Any], sequence: str = "protocol") -> tuple[list[str], list[float]]:
    """The Assemble goal's parallel arrays of ``sequence``'s overrides (``key[i]`` per list entry). The
    goal carries numbers only: a text value equal to the sequence's configured one (which the sequencer
    has) is left out; another is refused, ValueError naming its key."""
    from eda_ros.sequencer import SEQUENCES

    defaults = SEQUENCES[sequence][1].configured_defaults()
    keys: list[str] = []
    values: list[float] = []
    for key, value in overrides.items():
        items = list(value) if isinstance(value, list | tuple) else [value]
        if any(isinstance(v, str) for v in items):
            if value == defaults.get(key):
                continue
            raise ValueError(
                f"{key}: {value!r} cannot travel in an /eda/assemble goal (numbers only); set it in the "
                f"sequence's config file that primitive_sequencer reads"
            )
        if isinstance(value, list | tuple):
            keys += [f"{key}[{i}]" for i in range(len(value))]
            values += [float(v) for v in value]
        else:
            keys.append(key)
            values.append(float(value))
    return keys, values


class RosBackend:
    """Runs each job as an ``/eda/assemble`` goal on the robot the nodes drive; one at a time."""

    workers = 1

    def __init__(
        self,
        operator: Operator,
        sequence: str = "protocol",
        answer_timeout: float = ANSWER_TIMEOUT,
        trial_timeout: float = TRIAL_TIMEOUT,
        page: CampaignPage | None = None,
        namespace: str = "",
        robot_profile: Path | None = None,
    ) -> None:
        import rclpy
        from rclpy.action import ActionClient
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from eda_ros_msgs.action import Assemble
        from eda_ros_msgs.msg import ControllerState, SequencerState

        self.operator = operator
        self.page = page
        self.answer_timeout = answer_timeout
        self.trial_timeout = trial_timeout
        self.sequence = sequence
        self.hole_entry: list[float] = []  # [m] world, primitive_sequencer's hole_position
        self.resubmitted = 0
        self._faulted = False  # the last trial faulted: the robot gets RECOVERY_TIMEOUT to answer again
        self._jobs: deque[Job] = deque()
        self._ctx = Context()
        # no rclpy signal handlers: Ctrl-C is a KeyboardInterrupt here, which ends the trial held
        rclpy.init(context=self._ctx, signal_handler_options=SignalHandlerOptions.NO)
        # a KeyboardInterrupt raised inside rclpy's C++ (a message being converted) comes out as a
        # RuntimeError; inside spin_once the interrupt waits until spin_once has returned (_spin)
        self._in_rclpy = False
        self._interrupt_pending = False
        self._sigint_before: Any = None
        if threading.current_thread() is threading.main_thread():
            self._sigint_before = signal.signal(signal.SIGINT, self._on_sigint)
        # the nodes' topics, action and parameters are in ``namespace`` (robot.launch.py namespace:=NS)
        self.namespace = namespace
        self._node = rclpy.create_node("eda_ros_campaign", namespace=namespace or None, context=self._ctx)
        self._executor = SingleThreadedExecutor(context=self._ctx)
        self._executor.add_node(self._node)
        self._state: Any = None
        self._state_wall = -math.inf
        self._node.create_subscription(ControllerState, "eda/controller_state", self._on_state, 10)
        self._sequencer: tuple[str, float] = ("", -math.inf)  # newest /eda/sequencer/state, wall time
        self._node.create_subscription(SequencerState, "eda/sequencer/state", self._on_sequencer, 10)
        self._client = ActionClient(self._node, Assemble, "eda/assemble")
        self._assemble = Assemble
        self.operator.attach(self._node)
        try:
            missing = self._wait_until_answering(self.answer_timeout)
            if missing:
                where = f" in namespace {namespace}" if namespace else ""
                raise RobotNotAnswering(
                    f"--backend ros: no robot answering{where} within {answer_timeout:g} s: {missing}"
                )
            # an idle sequencer is silent: listen long enough to hear one running a trial a killed
            # campaign left on the robot (its state comes with every controller state)
            deadline = time.monotonic() + STATE_SILENCE
            while self._sequencer[1] == -math.inf and time.monotonic() < deadline:
                self._spin(0.05)
            self._check_controller_profile(robot_profile)
            running = self._sequencer_parameter("sequence")
            running = None if running is None else running.string_value
            if running is not None and running != sequence:
                raise ValueError(
                    f"--backend ros: primitive_sequencer runs sequence {running!r}, the campaign "
                    f"{sequence!r} (start it with -p sequence:={sequence})"
                )
            hole = self._sequencer_parameter("hole_position")
            self.hole_entry = list(hole.double_array_value) if hole is not None else []
            if len(self.hole_entry) != 3:
                raise RobotNotAnswering(
                    "--backend ros: primitive_sequencer's parameter hole_position did not answer within "
                    f"{answer_timeout:g} s: the campaign cannot check the peg's pose before a trial"
                )
            if page is not None:
                page.attach(self._node, self.hole_entry)
                self.operator.say(f"campaign page: {page.url}")
        except BaseException:
            self.close()
            raise

    def _check_controller_profile(self, campaign_profile: Path | None) -> None:
        """ValueError if impedance_controller runs another robot profile than the campaign's file
        ``campaign_profile`` (whose limits the campaign checked); nothing if either is unknown here."""
        from eda_ros.robot_profile import profile_path

        value = self._parameter("impedance_controller", "robot_profile")
        if campaign_profile is None or value is None or not value.string_value:
            return
        try:
            running = profile_path(value.string_value)
        except ValueError:  # a path on the controller's machine: not readable from here
            return
        if running.read_text(encoding="utf-8") != campaign_profile.read_text(encoding="utf-8"):
            raise ValueError(
                f"--robot-profile: impedance_controller runs the robot profile {value.string_value} "
                f"({running}), the campaign was given {campaign_profile}: give the campaign the profile "
                "the controller runs (the campaign checks its limits against the protocol's)"
            )

    def _sequencer_parameter(self, name: str) -> Any:
        """The running primitive_sequencer's parameter ``name``, a ParameterValue (None if it does not
        answer in time)."""
        return self._parameter("primitive_sequencer", name)

    def _parameter(self, node: str, name: str) -> Any:
        """The parameter ``name`` of the running ``node`` in the campaign's namespace, a ParameterValue
        (None if it does not answer in time)."""
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self._node, f"{self.namespace}/{node}" if self.namespace else node)
        if not client.wait_for_services(timeout_sec=self.answer_timeout):
            return None
        future = client.get_parameters([name])
        deadline = time.monotonic() + self.answer_timeout
        while not future.done() and time.monotonic() < deadline:
            self._spin(0.05)
        if not future.done() or future.result() is None or not future.result().values:
            return None
        return future.result().values[0]

    def _on_sequencer(self, msg: Any) -> None:
        self._sequencer = (str(msg.state), time.monotonic())

    def _trial_in_progress(self) -> bool:
        """primitive_sequencer is running a goal (one this campaign did not send: left by a campaign that
        was killed): its state is neither final nor silent."""
        state, wall = self._sequencer
        return state not in FINAL_STATES and time.monotonic() - wall < STATE_SILENCE

    def _on_state(self, msg: Any) -> None:
        self._state = msg
        self._state_wall = time.monotonic()

    def _on_sigint(self, signum: int, frame: Any) -> None:
        """Ctrl-C: a KeyboardInterrupt, raised by :meth:`_spin` once rclpy has returned if it came
        during a spin."""
        if not self._in_rclpy:
            raise KeyboardInterrupt
        self._interrupt_pending = True

    def _spin(self, seconds: float) -> None:
        self._in_rclpy = True
        try:
            self._executor.spin_once(timeout_sec=seconds)
        finally:
            self._in_rclpy = False
        if self._interrupt_pending:
            self._interrupt_pending = False
            raise KeyboardInterrupt

    def _missing(self) -> str:
        if not self._client.server_is_ready():
            return "no /eda/assemble action server (is primitive_sequencer running?)"
        if time.monotonic() - self._state_wall > STATE_SILENCE:
            return "no /eda/controller_state (is impedance_controller running and its robot answering?)"
        if self._state.watchdog_tripped:
            return "the controller's watchdog is tripped (joint states late or lost; it re-arms when steady)"
        return ""

    def _wait_until_answering(self, timeout: float) -> str:
        """'' once the action server and a fresh controller state are there, else what is missing."""
        deadline = time.monotonic() + timeout
        while (missing := self._missing()) and time.monotonic() < deadline:
            self._spin(0.05)
        return missing

    def submit(self, job: Job) -> None:
        self._jobs.append(job)

    def pending(self) -> int:
        return len(self._jobs)

    def _wait_for_trial_in_progress(self) -> None:
        """Wait (up to the trial timeout) for a trial this campaign did not send to end."""
        if self._trial_in_progress():
            self.operator.say("waiting for the trial in progress on the robot to end")
            deadline = time.monotonic() + self.trial_timeout
            while self._trial_in_progress() and time.monotonic() < deadline:
                self._spin(0.1)

    def _ready_for_a_trial(self, job: Job) -> None:
        """Wait (pausing the campaign, saying why) until the robot answers, the peg is out of the hole and
        the robot near the start pose of ``job``."""
        from eda_ros.sequencer import SEQUENCES

        start_offset = job.overrides.get(
            "start_offset", SEQUENCES[self.sequence][1].configured_defaults()["start_offset"])
        while True:
            self._wait_for_trial_in_progress()
            self.operator.wait_while_paused(self._spin)
            missing = self._wait_until_answering(RECOVERY_TIMEOUT if self._faulted else self.answer_timeout)
            self._faulted = False
            if not missing:
                x = self._state.x.position
                missing = start_problem([x.x, x.y, x.z], self.hole_entry, start_offset)
                if not missing or self.operator.take_confirmation():
                    return
                if self._trial_in_progress():
                    continue  # its LIFT brings the peg out
            self.operator.pause(f"before the next trial: {missing}")

    def wait(self) -> list[Outcome]:
        job = self._jobs.popleft()
        self._ready_for_a_trial(job)
        if self.page is not None:
            self.page.start_trial(f"cell {job.cell} sample {job.sample}")
        t0 = time.monotonic()
        interrupted = False
        try:
            result, fault = self._run_goal(job)
        except KeyboardInterrupt:  # the goal is cancelled, the robot held: a fault, then the campaign ends
            result, fault, interrupted = None, OPERATOR_STOP, True
        row: dict[str, Any] = {
            "shape": job.shape,
            "hole_dx_mm": job.hole_dx_mm,
            "hole_dy_mm": job.hole_dy_mm,
            "hole_yaw_deg": job.hole_yaw_deg,
            "seed": job.seed,
            "error": 0,
            "wall_time_s": time.monotonic() - t0,
            "finished_unix": time.time(),
        }
        if fault:
            row["fault"] = fault
            self._faulted = True
            self.operator.say(f"trial cell {job.cell} sample {job.sample} faulted: {fault}")
            if interrupted:
                raise OperatorStop([(job.cell, job.sample, row)])
        else:
            from eda_ros.recording import git_revision, package_version

            row.update(
                success=int(result.success),
                partial_success=int(result.partial_success),
                reason=result.reason,
                sim_time_s=float(result.duration),
                final_depth_mm=1e3 * float(result.final_depth),
                max_force_n=float(result.max_force),
                package_version=package_version(),
                git_revision=git_revision(),
            )
        return [(job.cell, job.sample, row)]

    def _run_goal(self, job: Job) -> tuple[Any, str]:
        """(the Assemble result, '') or (None, the fault's reason)."""
        keys, values = goal_overrides(job.overrides, job.sequence)
        goal = self._assemble.Goal(override_keys=keys, override_values=values)
        future = self._client.send_goal_async(goal)
        deadline = time.monotonic() + self.answer_timeout
        while not future.done():
            if time.monotonic() > deadline:
                return None, f"the goal was not answered within {self.answer_timeout:g} s"
            self._spin(0.02)
        handle = future.result()
        if handle is None or not handle.accepted:
            return None, "primitive_sequencer refused the goal (a trial running, or a bad parameter)"
        result_future = handle.get_result_async()
        deadline = time.monotonic() + self.trial_timeout
        try:
            while not result_future.done():
                fault = self._fault_during_trial(deadline)
                if fault:
                    self._cancel(handle)
                    return None, fault
                self._spin(0.02)
        except KeyboardInterrupt:
            self._cancel(handle)  # the sequencer ends the trial with the robot held
            raise
        res = result_future.result().result
        if getattr(res, "faulted", False):
            return None, res.reason
        return res, ""

    def _fault_during_trial(self, deadline: float) -> str:
        if time.monotonic() > deadline:
            return f"no result within {self.trial_timeout:g} s"
        silent = time.monotonic() - self._state_wall
        if silent > STATE_SILENCE:
            return f"no /eda/controller_state for {silent:.1f} s (the controller or its driver stopped)"
        st = self._state
        if st is not None and st.watchdog_tripped:
            return "the controller's watchdog tripped (joint states late or lost)"
        self.operator.poll_terminal()  # a pause typed now takes effect before the next trial
        return ""

    def _cancel(self, handle: Any) -> None:
        future = handle.cancel_goal_async()
        deadline = time.monotonic() + 2.0
        while not future.done() and time.monotonic() < deadline:
            self._spin(0.02)

    def close(self) -> None:
        self._jobs.clear()
        if self.page is not None:
            self.page.close()
            self.page = None
        self.operator.detach()
        if self._sigint_before is not None:
            signal.signal(signal.SIGINT, self._sigint_before)
            self._sigint_before = None
        try:
            self._executor.shutdown()
            self._node.destroy_node()
        finally:
            self._ctx.try_shutdown()
