"""A step hook of the in-process trial that takes a :class:`SceneSample` every 1/rate s of sim time.

It only copies a few arrays into a list (append is atomic in CPython): the viewer's thread reads the list
at its own pace, so the control step never waits for the browser.
"""

from __future__ import annotations

import numpy as np

from eda_ros.controller.eda_controller import ControllerOutput, EdaController
from eda_ros.sequencer import Command, SequenceMachine
from eda_ros.visual.scene import SceneSample
from sim_bridge.world import SimWorld

# [Hz] of sim time. A sample costs ~0.3 ms in the control loop, mostly the simulator's contact wrench
# (PyBullet's contact points); a trial step ~0.1 ms: at 10 Hz the sampler adds ~3 % to the trial.
DEFAULT_RATE = 10.0


def step_sample(t: float, world: SimWorld, out: ControllerOutput, wrench: np.ndarray,
                state: str) -> SceneSample:
    """The scene at one step of the in-process trial (true wrench from the simulator's contacts)."""
    q = out.state.q if out.state is not None else world.joint_state()[0]
    return SceneSample(
        t=t, q=q.copy(), p=out.p.copy(), R=out.R.copy(), p0=out.p0.copy(), R0=out.R0.copy(),
        impedance=out.impedance, wrench=np.array(wrench, dtype=np.float64),
        true_wrench=world.contact_wrench(), state=state,
    )


class TrialSampler:
    """Step hook (see ``eda_ros.trial.runner.StepHook``): ``samples`` grows by one every 1/``rate_hz`` s of
    sim time and at every state change; ``timeline`` is the sequencer's [(t [s], state)]."""

    def __init__(self, rate_hz: float = DEFAULT_RATE) -> None:
        if not (np.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"rate_hz: expected a positive rate [Hz], got {rate_hz!r}")
        self.period = 1.0 / rate_hz
        self.samples: list[SceneSample] = []
        self.timeline: list[tuple[float, str]] = []
        self._next = 0.0
        self._state: object = None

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
        if t < self._next and seq.state is self._state:  # the path of nearly every step: two compares
            return
        self._next = t + self.period - 1e-9
        state = seq.state.value
        if seq.state is not self._state:
            self._state = seq.state
            self.timeline.append((t, state))
        self.samples.append(step_sample(t, world, out, wrench, state))
