"""A controller limit that stops a trial's motion before its judgement makes the trial a fault, never a
failure: in the sequence machine, the in-process trial, a campaign's stored row, and the robot profile
check of ``eda-ros campaign --backend ros`` (real PyBullet contact, the packaged campaign physics)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from eda_ros.campaign import job as job_module
from eda_ros.campaign.job import make_job
from eda_ros.cli import main
from eda_ros.commands.campaign import effective_config
from eda_ros.learn.space import CampaignConfig
from eda_ros.robot_profile import CAMPAIGN_LIMITS, caps_below, load_profile
from eda_ros.sequencer import SEQUENCES, Observation, TaskFrame, controller_config
from eda_ros.trial import TrialSpec
from eda_ros.trial import runner as runner_module
from eda_ros.trial.runner import run_trial
from sim_bridge.world import SimConfig, SimWorld

KUKA_DRIVERS_DEVIATION = [0.03, 0.03, 0.03, 0.3, 0.3, 0.3]  # [m, rad] the kuka_drivers profile's cap


def _campaign_world() -> SimWorld:
    cfg = effective_config(CampaignConfig.from_yaml(), {}, "grid", None)
    return SimWorld(SimConfig.from_yaml().replaced(cfg.simulator))


def _counting(stops: list[int]) -> Any:
    def hook(t: float, world: Any, ctrl: Any, *rest: Any) -> None:
        stops.append(ctrl.safety_stops)
    return hook


@pytest.mark.timeout(300)
def test_a_path_deviation_stop_in_align_is_a_fault_and_without_it_the_trial_is_an_outcome() -> None:
    world = _campaign_world()
    try:
        stops: list[int] = []
        spec = TrialSpec("square", sequence="protocol")
        # ALIGN leads x0 41 mm ahead of a peg on the hole's edge: a 30 mm cap stops it there
        r = run_trial(spec, world, {"max_path_deviation": KUKA_DRIVERS_DEVIATION}, _counting(stops))
        assert stops[-1] >= 1 and not r.success
        assert r.fault.startswith("the controller stopped the motion in ALIGN at "), r.fault
        assert "path deviation stop: DOF 2 deviates" in r.fault, r.fault
        stops.clear()
        free = run_trial(spec, world, on_step=_counting(stops))  # the protocol's own 0.2 m
        assert stops[-1] == 0 and free.fault == ""
    finally:
        world.close()


@pytest.mark.timeout(300)
def test_a_stop_with_the_peg_at_full_depth_leaves_the_success() -> None:
    """Ideal drives: the peg drops in, and x0 running on past the floor meets the 30 mm cap at depth."""
    stops: list[int] = []
    r = run_trial(TrialSpec("square", sequence="protocol"), None,
                  {"max_path_deviation": KUKA_DRIVERS_DEVIATION}, _counting(stops))
    assert stops[-1] >= 1
    assert r.success and r.fault == "", (r.reason, r.fault)


def test_a_stop_after_the_judgement_is_no_fault() -> None:
    machine, params = SEQUENCES["protocol"]
    R = np.diag([1.0, -1.0, -1.0])
    seq = machine(params.from_values({}), TaskFrame(np.array([0.6, 0.0, 0.15]), R))
    p = np.array([0.6, 0.0, 0.2])
    seq.start(Observation(0.0, p, R, np.zeros(6), safety_stops=4))
    seq.update(Observation(0.001, p, R, np.zeros(6), safety_stops=4, safety_stop=""))
    assert seq.fault == ""
    seq.judge(p)  # as HOLD's end does; the peg is above the hole: a failure
    seq.update(Observation(0.002, p, R, np.zeros(6), safety_stops=5, safety_stop="Cartesian velocity limit"))
    assert seq.fault == "" and not seq.success
    before = machine(params.from_values({}), TaskFrame(np.array([0.6, 0.0, 0.15]), R))
    before.start(Observation(0.0, p, R, np.zeros(6), safety_stops=4))
    before.update(Observation(0.001, p, R, np.zeros(6), safety_stops=5,
                              safety_stop="Cartesian velocity limit"))
    assert "in START" in before.fault and "Cartesian velocity limit" in before.fault, before.fault
    assert before.done and before.reason == before.fault  # above the hole: ended at once, held


@pytest.mark.timeout(300)
def test_a_campaign_stores_a_stopped_trial_as_a_fault(monkeypatch: pytest.MonkeyPatch) -> None:
    """run_job's row carries the fault, which the driver stores as a fault and runs again."""
    real = controller_config

    def capped(sequence: str, values: dict[str, Any] | None = None) -> Any:
        return real(sequence, {**(values or {}), "max_path_deviation": KUKA_DRIVERS_DEVIATION})

    monkeypatch.setattr(runner_module, "controller_config", capped)
    monkeypatch.setattr(job_module, "_WORLD", None)
    cfg = effective_config(CampaignConfig.from_yaml(), {}, "grid", None)
    _, _, row = job_module.run_job(make_job(cfg, "square", dict(cfg.overrides), 0, 0))
    assert row["fault"].startswith("the controller stopped the motion in "), row
    assert row["error"] == 0


def test_the_shipped_robot_profiles_would_stop_the_protocol_and_their_written_copy_does_not(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    needs = dataclasses.asdict(controller_config("protocol"))
    for name in ("kuka_drivers", "lbr_fri_ros2_stack"):
        cut = caps_below(load_profile(name), needs)
        assert any(c.startswith("limits.max_path_deviation caps") for c in cut), cut
        copy = tmp_path / f"{name}.yaml"
        assert main(["campaign", "--robot-profile", name, "--write-profile", str(copy)]) == 0
        raised = load_profile(str(copy))
        assert caps_below(raised, needs) == []
        shipped = load_profile(name)
        for key in set(shipped.limits) - set(CAMPAIGN_LIMITS):  # the others stay as shipped
            assert raised.limits[key] == shipped.limits[key], key
        text = copy.read_text()
        raised_line = ("max_path_deviation: [0.2, 0.2, 0.2, 0.5, 0.5, 0.5]  # raised for a campaign from "
                       "[0.03, 0.03, 0.03, 0.3, 0.3, 0.3]")
        assert raised_line in text, text
    assert caps_below(load_profile("sim"), needs) == []  # no caps
    assert main(["campaign", "--robot-profile", "kuka_drivers", "--write-profile", str(copy)]) == 2
    assert "exists (not overwritten)" in capsys.readouterr().err
