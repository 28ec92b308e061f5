"""Robot profiles (config/robot_profile_*.yaml), the joint-name mapping, the derived velocity and the
start-up checks: ROS-free."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from eda_ros.config_paths import config_file
from eda_ros.controller.config import CONTROLLER_SCHEMA
from eda_ros.core.startup_checks import external_wrench_error, first_command_error, state_period_error
from eda_ros.core.velocity import FilteredDifference
from eda_ros.robot_profile import (
    controller_values,
    load_profile,
    profile_from_dict,
    shipped_profiles,
    state_index,
)


def _raw(name: str) -> dict:
    return yaml.safe_load(config_file(f"robot_profile_{name}.yaml").read_text())


def test_the_three_stacks_are_shipped_and_load() -> None:
    assert shipped_profiles() == ["kuka_drivers", "lbr_fri_ros2_stack", "sim"]
    sim, kuka, lbr = (load_profile(n) for n in ("sim", "kuka_drivers", "lbr_fri_ros2_stack"))
    assert sim.topic(sim.state_topic) == "/joint_states" and not sim.robot_compensates_gravity
    assert sim.topic(sim.command_topic) == "/eda/joint_torque_command"
    assert kuka.joint_names == tuple(f"joint_{i}" for i in range(1, 8)) and kuka.derive_velocity
    assert kuka.topic(kuka.command_topic) == "/effort_controller/commands"
    assert kuka.topic(kuka.external_topic) == "/external_torque_broadcaster/joint_states"
    assert lbr.joint_names == tuple(f"lbr_A{i}" for i in range(1, 8))
    assert lbr.topic(lbr.command_topic) == "/lbr/command/torque"
    assert lbr.command_type == "lbr_fri_idl/LBRTorqueCommand"
    assert lbr.topic(lbr.external_topic) == "/lbr/force_torque_broadcaster/wrench"
    assert kuka.robot_compensates_gravity and lbr.robot_compensates_gravity


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("state", "velocity"), "guessed", r"kuka_drivers: state.velocity: must be one of measured, derived"),
        (("command", "type"), "std_msgs/String", r"kuka_drivers: command.type: must be one of"),
        (("control_period",), 0.0, r"kuka_drivers: control_period: must be in"),
        (("joint_names",), ["joint_1", "joint_1"], r"kuka_drivers: joint_names: names must be unique"),
        (("external", "source"), "guess", r"kuka_drivers: external.source"),
        (("startup_checks", "period_tolerance"), "x", r"kuka_drivers: startup_checks.period_tolerance"),
        (("limits",), {"max_speed": 1.0}, r"kuka_drivers: limits: expected a mapping with keys from"),
        (("limits",), {"max_cartesian_velocity": -1.0}, r"kuka_drivers: limits.max_cartesian_velocity"),
        (("robot_compensates_gravity",), "yes", r"kuka_drivers: robot_compensates_gravity"),
    ],
)
def test_a_bad_field_is_refused_naming_it(path: tuple[str, ...], value: object, message: str) -> None:
    data = copy.deepcopy(_raw("kuka_drivers"))
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(ValueError, match=message):
        profile_from_dict(data)


def test_unknown_profile_names_the_shipped_ones() -> None:
    with pytest.raises(ValueError, match=r"robot_profile: unknown profile 'fanuc' \(shipped: kuka_drivers"):
        load_profile("fanuc")


def test_state_index_maps_by_name_in_any_order_and_lists_the_missing() -> None:
    wanted = tuple(f"joint_{i}" for i in range(1, 8))
    got = ["gripper", *reversed(wanted)]
    assert state_index(got, wanted, "kuka_drivers") == [7, 6, 5, 4, 3, 2, 1]
    with pytest.raises(ValueError, match=r"name: joint\(s\) joint_3 of the robot profile 'kuka_drivers' "
                                         r"missing from the joint state"):
        state_index([n for n in got if n != "joint_3"], wanted, "kuka_drivers")


def test_profile_caps_the_controller_limits_and_sets_gravity_and_rate() -> None:
    values = controller_values(CONTROLLER_SCHEMA.defaults(), load_profile("kuka_drivers"))
    assert values["compensate_gravity"] is False and values["rate_hz"] == 1000.0
    assert values["max_cartesian_velocity"] == 0.1  # default 0.5 capped
    assert values["max_control_force"] == [60.0, 60.0, 60.0, 10.0, 10.0, 10.0]
    assert values["torque_rate_limit"] == [2000.0] * 7
    off = dict(CONTROLLER_SCHEMA.defaults(), max_cartesian_velocity=0.0)  # 0 = no limit becomes the cap
    assert controller_values(off, load_profile("kuka_drivers"))["max_cartesian_velocity"] == 0.1
    sim = controller_values(CONTROLLER_SCHEMA.defaults(), load_profile("sim"))
    assert sim == dict(CONTROLLER_SCHEMA.defaults())


def test_derived_velocity_follows_a_sine_with_the_filter_lag() -> None:
    f, fc, dt = 1.0, 100.0, 1e-3
    est = FilteredDifference(1, fc)
    t = np.arange(0.0, 2.0, dt)
    v = np.array([est.update(np.array([math.sin(2 * math.pi * f * ti)]), ti)[0] for ti in t])
    # the same stamp again (a re-publication) leaves the estimate
    assert est.update(np.array([5.0]), t[-1])[0] == v[-1]
    exact = 2 * math.pi * f * np.cos(2 * math.pi * f * t)
    lag = 1.0 / (2 * math.pi * fc) + dt / 2  # filter + backward difference [s]
    shifted = 2 * math.pi * f * np.cos(2 * math.pi * f * (t - lag))
    assert np.max(np.abs(v[200:] - shifted[200:])) < 0.01 * 2 * math.pi * f
    assert np.max(np.abs(v[200:] - exact[200:])) > 0.03  # it does lag


def test_startup_checks_name_what_they_measured() -> None:
    assert state_period_error([i * 1e-3 for i in range(50)], 1e-3, 0.25) == ""
    slow = state_period_error([i * 1e-2 for i in range(50)], 1e-3, 0.25)
    assert slow.startswith("state period: joint states come every 10.000 ms") and "1.000 ms" in slow
    # a reader that takes only every other state of a 1 kHz stream still measures 1 ms
    assert state_period_error([i * 2e-3 for i in range(50)], 1e-3, 0.25, counts=range(0, 100, 2)) == ""
    assert external_wrench_error(np.array([1.0, 0, 0, 0, 0, 0.1]), 15.0, 3.0) == ""
    touched = external_wrench_error(np.array([0.0, 0.0, -30.0, 0.0, 0.0, 0.0]), 15.0, 3.0)
    assert "|F| = 30.00 N" in touched and "15 N" in touched
    hold = np.zeros(7)
    assert first_command_error(np.full(7, 2.0), hold, np.full(7, 2000.0), 1e-3) == ""
    jump = first_command_error(np.array([0, 50.0, 0, 0, 0, 0, 0]), hold, np.full(7, 2000.0), 1e-3)
    assert jump.startswith("first command: joint 2 would jump 50.000 Nm")


def test_the_recorder_adds_each_stacks_own_topics() -> None:
    from eda_ros.nodes.trial_recorder import TRIAL_TOPICS, recorded_topics

    assert recorded_topics(list(TRIAL_TOPICS), load_profile("sim")) == list(TRIAL_TOPICS)
    kuka = recorded_topics(list(TRIAL_TOPICS), load_profile("kuka_drivers"))
    assert kuka[: len(TRIAL_TOPICS)] == list(TRIAL_TOPICS)
    assert kuka[len(TRIAL_TOPICS):] == [
        "/effort_controller/commands",
        "/external_torque_broadcaster/joint_states",
    ]  # /joint_states is the sim's too
    lbr = recorded_topics(["/eda/trial_result"], load_profile("lbr_fri_ros2_stack"))
    assert lbr == ["/eda/trial_result", "/lbr/joint_states", "/lbr/command/torque",
                   "/lbr/force_torque_broadcaster/wrench", "/lbr/state"]
