"""The live page of a campaign on a robot (``eda-ros campaign --backend ros --view``).

One viser page (:class:`~eda_ros.visual.viewer.TrialView`) shows the trial in progress in 3-D, drawn from
the robot's topics (:class:`RobotSampler`: the profile's joint states, ``/eda/controller_state``,
``/eda/sequencer/state``), and beside it the campaign so far: stored, succeeded, faulted, left, and the
success rate per bin of every parameter (the campaign's fingerprint) filling in as trials are stored,
next to a reference fingerprint when there is one. The store is read from the page's own thread, so
the campaign never waits for the page.
"""

from __future__ import annotations

import math
import sqlite3
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from eda_ros.learn.fingerprint import Fingerprint, fingerprint
from eda_ros.robot_profile import RobotProfile, state_index
from eda_ros.visual.scene import SceneSample
from eda_ros.visual.viewer import DEFAULT_PORT, TrialView

BAR_WIDTH = 20  # characters of a 100 % bar; each is 5 points
STORE_POLL = 2.0  # [s] wall clock between reads of the store
SAMPLE_RATE = 10.0  # [Hz] wall clock: samples of the trial in progress kept for the page
BIN_NAMES = ("low", "mid", "high")


def _bar(pct: float) -> str:
    if math.isnan(pct):
        return "·" * BAR_WIDTH
    full = min(BAR_WIDTH, round(pct / 100.0 * BAR_WIDTH))
    return "█" * full + "░" * (BAR_WIDTH - full)


def campaign_markdown(
    counts: dict[str, int], fp: Fingerprint | None, reference: Fingerprint | None, current: str
) -> str:
    """The campaign panel: ``counts`` (stored, succeeded, faulted, left), the trial in progress, and one
    bar [%] per bin of each parameter of ``fp`` (with the reference's rate where it has the parameter)."""
    stored, ok = counts["stored"], counts["succeeded"]
    rate = f" ({100.0 * ok / stored:.1f} %)" if stored else ""
    lines = [
        f"**Campaign**: {stored} stored, {ok} succeeded{rate}, {counts['faulted']} faulted attempts, "
        f"{counts['left']} left  ",
        f"now: {current or '-'}",
        "",
    ]
    if fp is None:
        lines.append("the success per bin appears with the first stored trial")
        return "\n".join(lines)
    ref_names = set(reference.names) if reference is not None else set()
    rows = ["```"]
    head = "success per bin [%], trials" + (f"; reference {reference.source}" if reference else "")
    rows.append(head)
    for p in fp.parameters:
        for i, pct in enumerate(p.success_pct):
            n = p.trials[i] if p.trials is not None else 0
            name = p.name if i == 0 else ""
            ref = ""
            if p.name in ref_names and reference is not None:
                r = reference[p.name].success_pct[i]
                ref = f"  ref {r:5.1f}" if not math.isnan(r) else ""
            shown = "  -  " if math.isnan(pct) else f"{pct:5.1f}"
            label = BIN_NAMES[i] if len(p.success_pct) == len(BIN_NAMES) else str(i)
            rows.append(f"{name:7s}{label:5s}{_bar(pct)} {shown} ({n}){ref}")
    rows.append("```")
    return "\n".join(lines + rows)


def store_counts(path: Path) -> tuple[int, int, int]:
    """(stored trials, succeeded, faulted attempts) of a campaign store, read-only; zeros before it exists."""
    if not path.is_file():
        return 0, 0, 0
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=1.0)
    try:
        stored, ok = con.execute("SELECT COUNT(*), COALESCE(SUM(success), 0) FROM trials").fetchone()
        try:
            faulted = con.execute("SELECT COUNT(*) FROM faults").fetchone()[0]
        except sqlite3.OperationalError:  # a store written before faults were kept
            faulted = 0
        return int(stored), int(ok), int(faulted)
    finally:
        con.close()


class RobotSampler:
    """:class:`SceneSample` s of the trial in progress from the robot's topics, at most ``rate_hz`` [Hz] of
    wall time, on ``node`` (spun by its owner): ``samples`` and ``timeline`` [(t [s], state)] start again
    with :meth:`new_trial`; t is the controller's stamp less the trial's first."""

    def __init__(self, node: Any, profile: RobotProfile, rate_hz: float = SAMPLE_RATE) -> None:
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import JointState

        from eda_ros_msgs.msg import ControllerState, SequencerState

        self.profile = profile
        self.period = 1.0 / rate_hz
        self.samples: list[SceneSample] = []
        self.timeline: list[tuple[float, str]] = []
        self._q: NDArray[np.float64] | None = None
        self._index: list[int] | None = None
        self._state = ""
        self._t0: float | None = None
        self._last = -math.inf
        node.create_subscription(JointState, profile.topic(profile.state_topic), self._on_joints,
                                 qos_profile_sensor_data)
        node.create_subscription(ControllerState, "eda/controller_state", self._on_controller, 10)
        node.create_subscription(SequencerState, "eda/sequencer/state", self._on_sequencer, 10)

    def new_trial(self) -> None:
        self.samples, self.timeline = [], []
        self._t0, self._state = None, ""

    def _on_joints(self, msg: Any) -> None:
        try:
            if self._index is None:
                self._index = state_index(list(msg.name), self.profile.joint_names, self.profile.name)
            q = np.asarray(msg.position, dtype=np.float64)[self._index]
        except (ValueError, IndexError):  # a state this profile cannot map: the page keeps the last
            return
        if np.all(np.isfinite(q)):
            self._q = q

    def _on_sequencer(self, msg: Any) -> None:
        state = str(msg.state)
        if state != self._state and self._t0 is not None:
            self._state = state
            from eda_ros.nodes.convert import stamp_to_seconds

            t = stamp_to_seconds(msg.header.stamp) - self._t0
            self.timeline.append((max(t, 0.0), state))

    def _on_controller(self, msg: Any) -> None:
        from eda_ros.nodes import convert

        now = time.monotonic()
        if self._q is None or now - self._last < self.period:
            return
        try:
            p, R = convert.pose_from_msg("x", msg.x)
            p0, R0 = convert.pose_from_msg("x0", msg.x0)
            impedance = convert.impedance_from_msg(msg.impedance)[0]
            wrench = convert.wrench_from_msg("wrench", msg.wrench)
        except ValueError:
            return
        self._last = now
        t = convert.stamp_to_seconds(msg.header.stamp)
        if self._t0 is None:
            self._t0 = t
        self.samples.append(SceneSample(t - self._t0, self._q.copy(), p, R, p0, R0, impedance, wrench,
                                        None, self._state))


class CampaignPage:
    """The page of the campaign whose store is at ``path`` (``total`` trials), served once
    :meth:`attach` knows the robot: ``view`` (the trial in 3-D) and the campaign panel."""

    def __init__(
        self,
        shape: str,
        path: Path,
        total: int,
        profile: RobotProfile,
        reference: Fingerprint | None = None,
        port: int = DEFAULT_PORT,
    ) -> None:
        self.shape, self.path, self.total, self.profile = shape, path, total, profile
        self.reference = reference
        self.port = port
        self.url = ""
        self.current = ""
        self.view: TrialView | None = None
        self.sampler: RobotSampler | None = None
        self._panel: Any = None
        self._stop = threading.Event()
        self._shown = ""
        self._fp: Fingerprint | None = None
        self._fp_stored = -1  # trials in the store when ``_fp`` was read
        self._thread: threading.Thread | None = None

    def attach(self, node: Any, hole_p: list[float] | None = None) -> None:
        """Serve the page, following the robot on ``node`` (its owner spins it); the workpiece drawn with
        its hole entry at ``hole_p`` [m] (the sequencer's ``hole_position``; default the simulator's)."""
        from eda_ros.visual.fixture import fixture

        fx = fixture(self.shape, None if hole_p is None else np.asarray(hole_p, dtype=np.float64))
        self.view = TrialView(fx.workpiece, fx.hole_p, fx.hole_R, fx.table, self.port)
        self.url = self.view.url
        self._panel = self.view.server.gui.add_markdown("")
        self.sampler = RobotSampler(node, self.profile)
        self.refresh()
        self._thread = threading.Thread(target=self._poll, name="campaign-page", daemon=True)
        self._thread.start()

    def start_trial(self, label: str) -> None:
        """The trial ``label`` starts: the 3-D view follows it from its first sample."""
        self.current = label
        if self.sampler is not None and self.view is not None:
            self.sampler.new_trial()
            self.view.follow(self.sampler.samples, self.sampler.timeline)
        self.refresh()

    def refresh(self) -> None:
        """Read the store and redraw the panel (when it changed)."""
        if self._panel is None:
            return
        try:
            stored, ok, faulted = store_counts(self.path)
            if stored != self._fp_stored:  # the whole store is read only when a trial was added
                self._fp = fingerprint(self.path) if stored else None
                self._fp_stored = stored
        except (ValueError, sqlite3.Error):  # being written: the next poll reads it
            return
        fp = self._fp
        counts = {"stored": stored, "succeeded": ok, "faulted": faulted, "left": max(self.total - stored, 0)}
        text = campaign_markdown(counts, fp, self.reference, self.current)
        if text != self._shown:
            self._panel.content = self._shown = text

    def _poll(self) -> None:
        while not self._stop.wait(STORE_POLL):
            self.refresh()

    def close(self) -> None:
        self._stop.set()
        if self.view is not None:
            self.view.close()
            self.view = None
