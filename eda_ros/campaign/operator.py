"""The operator of a campaign on a robot: pause and resume between trials, confirm the first one.

Pause and resume come from the ``/eda/campaign/pause`` service (std_srvs/SetBool: true pauses after the
trial in progress, false resumes; ``eda-ros campaign --pause`` / ``--resume`` call it) or, when the
campaign runs in a terminal, from a line typed there (``p`` pauses, ``r`` or an empty line resumes).
Ctrl-C is not handled here: it ends the trial in progress with the robot held (the backend cancels the
goal) and the campaign with it.
"""

from __future__ import annotations

import select
import sys
from collections.abc import Callable
from typing import Any, TextIO

PAUSE_SERVICE = "eda/campaign/pause"  # in the campaign's namespace (--namespace); /eda/campaign/pause


class Operator:
    """What the person beside the robot decides; messages go to ``out``."""

    def __init__(
        self, interactive: bool = False, confirm_first: bool = False, out: TextIO = sys.stderr
    ) -> None:
        self.interactive = interactive
        self.out = out
        self.paused = False
        self.confirmed = False
        self._reason = ""
        self._service: Any = None
        self._node: Any = None
        if confirm_first:
            self.pause("confirm the first trial")

    def say(self, text: str) -> None:
        self.out.write(f"\n{text}\n")
        self.out.flush()

    def pause(self, reason: str) -> None:
        """Pause before the next trial, saying why and how to resume."""
        if not self.paused:
            self.paused, self._reason = True, reason
            how = "type r and Enter here, or " if self.interactive else ""
            self.say(f"campaign paused: {reason}; to resume, {how}run eda-ros campaign --resume")

    def resume(self) -> None:
        """Resume; the operator has seen what paused the campaign, so the next trial starts without
        checking the robot's pose again (it still waits for the robot to answer)."""
        if self.paused:
            self.paused = False
            self.confirmed = True
            self.say("campaign resumed")

    def take_confirmation(self) -> bool:
        """True once after a resume: the operator vouches for the robot's pose."""
        confirmed, self.confirmed = self.confirmed, False
        return confirmed

    def attach(self, node: Any) -> None:
        """Serve ``/eda/campaign/pause`` on ``node``."""
        from std_srvs.srv import SetBool

        self._node = node
        self._service = node.create_service(SetBool, PAUSE_SERVICE, self._on_pause)

    def detach(self) -> None:
        if self._service is not None and self._node is not None:
            self._node.destroy_service(self._service)
        self._service = self._node = None

    def _on_pause(self, request: Any, response: Any) -> Any:
        if request.data:
            self.pause("requested on " + self._node.resolve_service_name(PAUSE_SERVICE))
            response.message = "paused: the campaign stops before its next trial"
        else:
            self.resume()
            response.message = "resumed"
        response.success = True
        return response

    def poll_terminal(self) -> None:
        """Read what was typed in the campaign's terminal, if anything (never blocks)."""
        if not self.interactive:
            return
        while select.select([sys.stdin], [], [], 0.0)[0]:
            line = sys.stdin.readline()
            if not line:  # end of input: nothing more will come from the terminal
                self.interactive = False
                return
            word = line.strip().lower()
            if word == "p":
                self.pause("requested in the terminal")
            elif word in ("", "r"):
                self.resume()

    def wait_while_paused(self, spin: Callable[[float], None]) -> None:
        """Return once the campaign is not paused; ``spin(seconds)`` serves the pause service meanwhile."""
        self.poll_terminal()
        while self.paused:
            spin(0.1)
            self.poll_terminal()


def request_pause(pause: bool, timeout: float = 5.0, namespace: str = "") -> str:
    """Call ``eda/campaign/pause`` of the campaign running in ``namespace``; its answer, or ValueError when
    none runs."""
    import time

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_srvs.srv import SetBool

    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("eda_ros_campaign_operator", namespace=namespace or None, context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        client = node.create_client(SetBool, PAUSE_SERVICE)
        name = node.resolve_service_name(PAUSE_SERVICE)
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                raise ValueError(
                    f"--{'pause' if pause else 'resume'}: no campaign is running ({name} did not "
                    f"answer within {timeout:g} s)"
                )
            executor.spin_once(timeout_sec=0.05)
        future = client.call_async(SetBool.Request(data=pause))
        while not future.done():
            if time.monotonic() > deadline + timeout:
                raise ValueError(f"{name}: no answer within {timeout:g} s")
            executor.spin_once(timeout_sec=0.05)
        return str(future.result().message)
    finally:
        executor.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
