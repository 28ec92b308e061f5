"""A recorded trial bag as :class:`~eda_ros.visual.scene.SceneSample` s, for replay in the viewer.

The samples follow ``/eda/controller_state`` (x, x0 and the impedance, 100 Hz), thinned to ``rate_hz``;
each takes the latest ``/joint_states``, ``/eda/external_wrench``, ``/sim/contact_wrench`` and
``/eda/sequencer/state`` at or before its time. Every message is validated by the converters of
:mod:`eda_ros.nodes.convert`; a bag without joint states or controller states raises ValueError.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from eda_ros.nodes import convert
from eda_ros.recording import TrialBag
from eda_ros.visual.scene import SceneSample

DEFAULT_RATE = 50.0  # [Hz] of the replayed samples


@dataclass(frozen=True)
class BagTrial:
    """What the viewer needs from a bag: samples, workpiece, hole offset (dx, dy) [m] and yaw [rad],
    and the state timeline [(t [s], state)] (from the result, else from the sequencer states)."""

    samples: list[SceneSample]
    shape: str
    hole_offset: tuple[float, float]
    hole_yaw: float
    timeline: list[tuple[float, str]]


def _latest(times: list[int], items: list[Any], t_ns: int) -> Any:
    i = bisect.bisect_right(times, t_ns) - 1
    return items[i] if i >= 0 else None


def _wrenches(bag: TrialBag, topic: str) -> tuple[list[int], list[NDArray[np.float64]]]:
    msgs = bag.messages(topic)
    return [t for t, _ in msgs], [convert.wrench_from_msg(topic, m.wrench) for _, m in msgs]


def read_bag_trial(bag: TrialBag, rate_hz: float = DEFAULT_RATE) -> BagTrial:
    """The bag's trial as samples at ``rate_hz`` [Hz] (> 0) of bag time; ValueError names what is missing."""
    if not (np.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f"rate_hz: expected a positive rate [Hz], got {rate_hz!r}")
    joints = bag.messages("/joint_states")
    states = bag.messages("/eda/controller_state")
    for topic, msgs in (("/joint_states", joints), ("/eda/controller_state", states)):
        if not msgs:
            raise ValueError(f"bag {bag.path}: no {topic} messages; nothing to show")
    j_times = [t for t, _ in joints]
    est_times, est = _wrenches(bag, "/eda/external_wrench")
    true_times, true = _wrenches(bag, "/sim/contact_wrench")
    seq = bag.messages("/eda/sequencer/state")
    seq_times = [t for t, _ in seq]
    period_ns = int(round(1e9 / rate_hz))
    t0 = min(j_times[0], states[0][0])
    samples: list[SceneSample] = []
    next_ns = states[0][0]
    for t_ns, cs in states:
        if t_ns < next_ns:
            continue
        next_ns = t_ns + period_ns
        js = _latest(j_times, joints, t_ns)
        if js is None:
            continue
        p, R = convert.pose_from_msg("controller_state.x", cs.x)
        p0, R0 = convert.pose_from_msg("controller_state.x0", cs.x0)
        impedance = convert.impedance_from_msg(cs.impedance)[0]
        w = _latest(est_times, est, t_ns)
        s = _latest(seq_times, seq, t_ns)
        samples.append(SceneSample(
            t=1e-9 * (t_ns - t0),
            q=np.asarray(js[1].position, dtype=np.float64),
            p=p, R=R, p0=p0, R0=R0,
            impedance=impedance,
            wrench=np.zeros(6) if w is None else w,
            true_wrench=_latest(true_times, true, t_ns),
            state="" if s is None else s[1].state,
        ))
    meta = bag.custom_data
    result = bag.result or {}
    timeline = [(float(t), str(name)) for t, name in result.get("timeline") or []]
    if not timeline:
        last = None
        for t_ns, m in seq:
            if m.state != last:
                timeline.append((1e-9 * (t_ns - t0), m.state))
                last = m.state
    offset = meta.get("hole_offset") or [0.0, 0.0]
    return BagTrial(samples, str(meta.get("shape", "square")), (float(offset[0]), float(offset[1])),
                    float(meta.get("hole_yaw", 0.0)), timeline)
