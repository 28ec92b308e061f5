"""The parameter schemas (ROS-free): a frozen typed config object per component, validated on
construction with the field named; YAML files read as overrides; the markdown tables of
docs/parameters.md generated from the schemas, and ``eda-ros params --check`` failing when they drift."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from eda_ros.cli import main
from eda_ros.commands.params import COMPONENTS, regenerate, stale_tables, table
from eda_ros.config_paths import config_file
from eda_ros.controller.config import CONTROLLER_SCHEMA, ControllerConfig, build_controller
from eda_ros.params import Config
from eda_ros.sequencer import Algorithm1Params
from sim_bridge.config import SIM_BRIDGE_SCHEMA, SimConfig, SimNodeConfig, file_overrides, node_schema

DOC = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"


def test_config_is_frozen_typed_and_read_by_attribute() -> None:
    cfg = ControllerConfig()
    assert cfg.stiffness == (800.0, 800.0, 800.0, 80.0, 80.0, 80.0)
    assert cfg.mode == "realtime" and cfg.rt_priority == 80 and isinstance(cfg.rt_priority, int)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.mode = "lockstep"  # type: ignore[misc]
    stiff = ControllerConfig.from_values({"stiffness": [1000, 1000, 1000, 50, 50, 50], "rate_hz": 500})
    assert stiff.stiffness == (1000.0, 1000.0, 1000.0, 50.0, 50.0, 50.0) and stiff.rate_hz == 500.0
    assert stiff.as_dict()["stiffness"] == [1000.0, 1000.0, 1000.0, 50.0, 50.0, 50.0]
    assert ControllerConfig.from_values(stiff.as_dict()) == stiff
    assert stiff.replaced({"mode": "lockstep"}).stiffness == stiff.stiffness
    assert build_controller(stiff).law.config.dt == pytest.approx(1 / 500)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"stiffness": [800.0] * 5}, "stiffness: expected 6 values, got 5"),
        ({"stiffness": [800.0] * 5 + [-1.0]}, r"stiffness\[5\]: must be >= 0"),
        ({"rate_hz": float("nan")}, "rate_hz: must be finite"),
        ({"rt_priority": 1.5}, "rt_priority: expected an integer"),
        ({"mode": "fast"}, "mode: must be one of realtime, lockstep"),
        ({"autostart": "yes"}, "autostart: expected true or false"),
        ({"stifness": [800.0] * 6}, "stifness: unknown parameter of impedance_controller"),
    ],
)
def test_bad_values_are_refused_naming_the_field(values: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ControllerConfig.from_values(values)


def test_direct_construction_is_validated_too() -> None:
    with pytest.raises(ValueError, match="watchdog_timeout: must be >= 0.001 s"):
        ControllerConfig(watchdog_timeout=0.0)
    with pytest.raises(ValueError, match="timestep"):
        dataclasses.replace(SimConfig(), timestep=1.0)


def test_a_config_field_must_be_declared_with_param() -> None:
    @dataclasses.dataclass(frozen=True)
    class Bare(Config):
        COMPONENT = "bare"
        gain: float = 1.0

    with pytest.raises(TypeError, match=r"Bare\.gain: declare it with eda_ros\.params\.param\(\)"):
        Bare()


def test_yaml_files_are_overrides_plain_or_in_ros_form(tmp_path: Path) -> None:
    ros = tmp_path / "ros.yaml"
    ros.write_text("impedance_controller:\n  ros__parameters:\n    nullspace_stiffness: 10.0\n")
    cfg = ControllerConfig.from_yaml(ros)
    assert cfg.nullspace_stiffness == 10.0 and cfg.stiffness == ControllerConfig().stiffness
    plain = tmp_path / "plain.yaml"
    plain.write_text("nullspace_stiffness: 600.0\n")
    with pytest.raises(ValueError, match=r"plain\.yaml: nullspace_stiffness: must be <= 500"):
        ControllerConfig.from_yaml(plain)


@pytest.mark.parametrize("name", ["impedance_controller.yaml", "sim_bridge.yaml"])
def test_shipped_node_files_hold_overrides_only(name: str) -> None:
    schema = CONTROLLER_SCHEMA if name == "impedance_controller.yaml" else SIM_BRIDGE_SCHEMA
    shipped = schema.load_yaml(config_file(name), overrides_only=True)
    assert not {k for k, v in shipped.items() if v == schema.params[k].default}, "a default repeated"


def test_sim_bridge_file_is_read_as_overrides_of_both_schemas(tmp_path: Path) -> None:
    file = tmp_path / "sim.yaml"
    file.write_text("sim_bridge:\n  ros__parameters:\n    torque_noise_std: 0.5\n    mode: lockstep\n")
    assert file_overrides(file) == {"torque_noise_std": 0.5, "mode": "lockstep"}
    assert SimConfig.from_yaml(file).torque_noise_std == 0.5
    schema = node_schema(file)
    assert schema.params["mode"].default == "lockstep" and schema.params["torque_noise_std"].default == 0.5
    assert set(schema.params) == set(SimConfig.schema().params) | set(SimNodeConfig.schema().params)
    file.write_text("sim_bridge:\n  ros__parameters:\n    torque_noise: 0.5\n")
    with pytest.raises(ValueError, match="torque_noise: unknown parameter of sim_bridge"):
        SimConfig.from_yaml(file)


def test_sim_settings_refuse_unknown_keys_naming_them() -> None:
    cfg = SimConfig.from_yaml()
    with pytest.raises(ValueError, match=r"simulator: unknown key\(s\) \['mode'\]"):
        cfg.replaced({"mode": "lockstep"})  # a node parameter, not a simulator setting


def test_exponent_numbers_without_a_dot_are_numbers_on_the_command_line_and_in_files(tmp_path) -> None:
    """YAML 1.1 would read 1e-6 as a string; the overrides and the parameter files read it as YAML 1.2."""
    schema = SimConfig.schema()
    items = ["torque_noise_std=1e-2", "joint_viscous_friction=[1e-3, 0, 0, 0, 0, 0, 2E-1]"]
    assert schema.parse_overrides(items) == {
        "torque_noise_std": 0.01, "joint_viscous_friction": [0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2]}
    file = tmp_path / "sim.yaml"
    file.write_text("sim_bridge:\n  ros__parameters:\n    torque_noise_std: 5e-3\n")
    assert SimConfig.from_yaml(file).torque_noise_std == 0.005
    with pytest.raises(ValueError, match="torque_noise_std: expected a number, got '1e'"):
        schema.parse_overrides(["torque_noise_std=1e"])


def test_calibrated_gives_the_campaigns_simulator_settings_under_the_sim_ones() -> None:
    from eda_ros.commands import sim_config
    from eda_ros.learn import CampaignConfig

    campaign = CampaignConfig.from_yaml().simulator
    calibrated = sim_config([], calibrated=True)
    assert list(calibrated.joint_coulomb_friction) == campaign["joint_coulomb_friction"]
    assert calibrated.lateral_friction == campaign["lateral_friction"]
    assert sim_config([]).joint_coulomb_friction != calibrated.joint_coulomb_friction
    over = sim_config(["lateral_friction=0.4"], calibrated=True)
    assert over.lateral_friction == 0.4 and over.joint_coulomb_friction == calibrated.joint_coulomb_friction


def test_every_component_has_a_table_in_the_docs_and_it_is_current() -> None:
    text = DOC.read_text(encoding="utf-8")
    for name in COMPONENTS:
        assert f"<!-- params:{name} -->" in text, f"docs/parameters.md: no table of {name}"
    assert stale_tables(text) == [], "run eda-ros params --write docs/parameters.md"
    assert regenerate(text) == text


def test_table_rows_carry_type_default_range_and_unit() -> None:
    rows = {line.split("|")[1].strip(): line for line in table("impedance_controller").splitlines()}
    assert set(rows) >= {f"`{name}`" for name in CONTROLLER_SCHEMA.params}
    assert rows["`stiffness`"].startswith(
        "| `stiffness` | float[6] | `[800.0, 800.0, 800.0, 80.0, 80.0, 80.0]` | 0 … 20000 | N/m, Nm/rad |"
    )
    assert "| realtime, lockstep |" in rows["`mode`"]


def test_params_check_fails_on_drift_and_write_repairs_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = tmp_path / "parameters.md"
    drifted = DOC.read_text(encoding="utf-8").replace("| `stiffness` | float[6] |", "| `stiffness` | int |")
    doc.write_text(drifted)
    assert main(["params", "--check", str(doc)]) == 1
    assert "out of date for impedance_controller" in capsys.readouterr().err
    assert main(["params", "--write", str(doc)]) == 0
    assert main(["params", "--check", str(doc)]) == 0
    assert doc.read_text(encoding="utf-8") == DOC.read_text(encoding="utf-8")
    assert main(["params", "--check", str(tmp_path / "missing.md")]) == 2


def test_sequence_params_are_the_defaults_with_the_config_file_overrides(tmp_path: Path) -> None:
    file = tmp_path / "algorithm1.yaml"
    file.write_text("force_threshold: 20.0\n")

    @dataclasses.dataclass(frozen=True)
    class Local(Algorithm1Params):
        CONFIG_FILE = str(file)

    params = Local.from_values({"incline_angle": 0.1})
    assert params.force_threshold == 20.0 and params["force_threshold"] == 20.0
    assert params.incline_angle == 0.1 and params.align_stiffness == (400.0, 400.0, 400.0, 5.0, 100.0, 100.0)
    assert params.values["align_stiffness"] == [400.0, 400.0, 400.0, 5.0, 100.0, 100.0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.force_threshold = 1.0  # type: ignore[misc]
    with pytest.raises(KeyError):
        params["check"]
    with pytest.raises(ValueError, match=r"partial_depth: must be <= success_depth"):
        params.replaced({"partial_depth": 0.05})
    file.write_text("force_treshold: 20.0\n")

    @dataclasses.dataclass(frozen=True)
    class Misspelt(Algorithm1Params):
        CONFIG_FILE = str(file)

    with pytest.raises(ValueError, match="algorithm1.yaml: force_treshold: unknown parameter of algorithm1"):
        Misspelt.from_values({})
