"""The shared prefix of a campaign's trials (eda_ros.trial.runner.TrialPrefix, SimWorld.save_state):
a trial started from the recorded start gives the result of the same trial run in full."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from eda_ros.campaign.job import make_job
from eda_ros.commands.campaign import effective_config
from eda_ros.learn.space import CampaignConfig
from eda_ros.trial.runner import TrialPrefix, TrialSpec, run_trial
from sim_bridge.world import SimConfig, SimWorld


def campaign_specs(n: int, sequence: str | None = None, max_sim_time: float | None = None,
                   shape: str = "square") -> tuple[CampaignConfig, list[TrialSpec]]:
    """The first ``n`` grid cells of the packaged campaign as trial specs (as a worker runs them)."""
    cfg = effective_config(CampaignConfig.from_yaml(), {}, "grid", sequence)
    specs = []
    for cell in range(n):
        job = make_job(cfg, shape, dict(cfg.overrides), cell, 0)
        specs.append(TrialSpec(job.shape, job.hole_dx_mm * 1e-3, job.hole_dy_mm * 1e-3,
                               math.radians(job.hole_yaw_deg), seed=job.seed, overrides=job.overrides,
                               sequence=job.sequence, max_sim_time=max_sim_time))
    return cfg, specs


def outcome(r: Any) -> dict[str, Any]:
    """Everything a trial reports but its wall time."""
    d = r.to_dict()
    d.pop("wall_time_s")
    return dict(d)


def compare(cfg: CampaignConfig, specs: list[TrialSpec], sim: dict[str, Any] | None = None) -> TrialPrefix:
    """Run every spec in full on one world and from the prefix on another; assert equal outcomes."""
    config = SimConfig.from_yaml().replaced({**cfg.simulator, **(sim or {})})
    prefix = TrialPrefix()
    with SimWorld(config) as full_world, SimWorld(config) as prefix_world:
        seen = set()
        for spec in specs:
            full = outcome(run_trial(spec, full_world))
            fast = outcome(run_trial(spec, prefix_world, prefix=prefix))
            assert fast == full, spec
            seen.add((full["true_depth_mm"], full["max_force_n"]))
    assert len(seen) > len(specs) // 5  # the trials' Z made them differ: the comparison is not vacuous
    return prefix


def test_world_restore_continues_bit_identically() -> None:
    """Stepping on from a restored state gives what stepping on from the saved moment gave, contacts
    included, after the world ran elsewhere in between; a reset makes the state unusable."""
    with SimWorld() as world:
        world.reset("square")
        tau = np.array([0.0, 20.0, 0.0, -5.0, 0.0, 1.0, 0.0])
        for _ in range(300):
            world.step(tau)
        state = world.save_state()

        def run_on() -> list[np.ndarray]:
            out = []
            for k in range(400):
                world.step(tau + 0.01 * k)
                out.append(np.concatenate(world.joint_state()))
            return out

        first = run_on()
        for _ in range(200):  # move the world elsewhere
            world.step(-tau)
        world.restore_state(state)
        second = run_on()
        assert all(np.array_equal(a, b) for a, b in zip(first, second, strict=True))
        assert world.time == pytest.approx(0.7)
        world.reset("square")
        assert not world.can_restore(state)
        with pytest.raises(ValueError, match="state"):
            world.restore_state(state)


def test_protocol_prefix_changes_nothing_on_100_keys() -> None:
    """100 keys of the packaged campaign (protocol, the calibrated square), each to 0.6 s under its Z:
    the same outcome, depths, forces and timeline from the prefix as in full; the second records the
    prefix, the 98 after it start from it."""
    cfg, specs = campaign_specs(100, max_sim_time=4.0)
    prefix = compare(cfg, specs)
    assert (prefix.recorded, prefix.restored) == (1, 98)


def test_full_protocol_and_algorithm1_trials_from_the_prefix() -> None:
    """Whole trials (the protocol to its judgement, Algorithm 1 to its end) from the prefix."""
    cfg, specs = campaign_specs(4)
    assert compare(cfg, specs).restored == 2
    cfg, specs = campaign_specs(4, "algorithm1")
    assert compare(cfg, specs).restored == 2


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_protocol_prefix_changes_nothing_on_100_whole_trials() -> None:
    """100 keys of the packaged campaign run to their judgement, in full and from the prefix."""
    cfg, specs = campaign_specs(100)
    assert compare(cfg, specs).restored == 98


def test_seeded_physics_runs_every_trial_in_full() -> None:
    """With torque sensor noise the seed changes the start: trials of other seeds run in full, and
    record nothing (none repeats the start of the trial before)."""
    cfg, specs = campaign_specs(3, max_sim_time=3.6)
    prefix = compare(cfg, specs, {"torque_noise_std": 0.05})
    assert (prefix.recorded, prefix.restored) == (0, 0)


def test_a_step_hook_or_another_hole_runs_in_full() -> None:
    """A trial with a step hook never uses the prefix; one with another hole does not use the recorded
    one and records its own."""
    cfg, specs = campaign_specs(2, max_sim_time=3.6)
    prefix = TrialPrefix()
    with SimWorld(SimConfig.from_yaml().replaced(cfg.simulator)) as world:
        run_trial(specs[0], world, prefix=prefix)
        run_trial(specs[1], world, prefix=prefix)
        assert (prefix.recorded, prefix.restored) == (1, 0)
        steps: list[float] = []
        run_trial(specs[1], world, on_step=lambda t, *_: steps.append(t), prefix=prefix)
        assert prefix.restored == 0 and steps[0] == 0.0
        moved = TrialSpec(**{**specs[1].__dict__, "hole_dx": 0.001})
        for _ in range(3):
            run_trial(moved, world, prefix=prefix)
        assert (prefix.recorded, prefix.restored) == (2, 1)


def test_campaign_worker_starts_its_trials_from_the_prefix() -> None:
    """run_job (what every backend runs) records the prefix with its second trial and restores it for
    the next; the rows equal the trials run in full."""
    from eda_ros.campaign import job as job_module

    cfg, specs = campaign_specs(4)
    rows = [job_module.run_job(make_job(cfg, "square", dict(cfg.overrides), cell, 0))[2] for cell in range(4)]
    prefix = job_module._PREFIX
    assert (prefix.recorded, prefix.restored) == (1, 2)
    with SimWorld(SimConfig.from_yaml().replaced(cfg.simulator)) as world:
        for row, spec in zip(rows, specs, strict=True):
            full = run_trial(spec, world)
            assert (row["success"], row["final_depth_mm"], row["max_force_n"], row["sim_time_s"]) == (
                int(full.success), full.final_depth_mm, full.max_force_n, full.sim_time_s)
