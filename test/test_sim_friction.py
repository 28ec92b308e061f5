"""Drive friction in SimWorld: a stiction brake per joint, and joint torque sensors on the drives' output
(they read the commanded torque less the friction, as the iiwa's do)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from sim_bridge import SimConfig, SimWorld

FRICTION = (2.0, 2.0, 1.1, 1.1, 0.7, 0.25, 0.25)  # [Nm]


@pytest.fixture(scope="module")
def world() -> SimWorld:
    w = SimWorld(dataclasses.replace(SimConfig.from_yaml(), joint_coulomb_friction=FRICTION,
                                     joint_viscous_friction=(0.0,) * 7))
    yield w
    w.close()


def _gravity(world: SimWorld, q: np.ndarray) -> np.ndarray:
    model = pin.buildModelFromUrdf(str(world.config.urdf_path()))
    return np.asarray(pin.computeGeneralizedGravity(model, model.createData(), q))


def test_stiction_holds_a_joint_below_its_friction_and_the_sensor_reads_what_passes(world: SimWorld) -> None:
    world.reset("square")
    q0, _, _ = world.joint_state()
    g = _gravity(world, q0)
    extra = np.zeros(7)
    extra[3] = 0.8  # below joint 4's 1.1 Nm
    for _ in range(300):
        world.step(g + extra)
    q, dq, tau = world.joint_state()
    assert abs(q[3] - q0[3]) < 1e-4 and abs(dq[3]) < 1e-3
    # the brake takes the extra torque: the sensor sees gravity only (output side of the drive)
    assert tau[3] == pytest.approx(g[3], abs=0.02)
    assert world.drive_friction[3] == pytest.approx(-0.8, abs=0.02)


def test_a_torque_above_the_friction_moves_the_joint_against_it(world: SimWorld) -> None:
    world.reset("square")
    q0, _, _ = world.joint_state()
    g = _gravity(world, q0)
    extra = np.zeros(7)
    extra[3] = 2.0  # above joint 4's 1.1 Nm
    for _ in range(200):
        world.step(g + extra)
    q, dq, tau = world.joint_state()
    assert q[3] - q0[3] > 1e-3 and dq[3] > 0.0
    assert world.drive_friction[3] == pytest.approx(-FRICTION[3], abs=1e-6)
    applied = g + extra
    assert tau[3] == pytest.approx(applied[3] - FRICTION[3], abs=0.05)


def test_viscous_friction_is_read_by_the_sensor() -> None:
    w = SimWorld(dataclasses.replace(SimConfig.from_yaml(), joint_viscous_friction=(0.0, 0.0, 0.0, 5.0, 0.0,
                                                                                     0.0, 0.0)))
    try:
        w.reset("square")
        q0, _, _ = w.joint_state()
        g = _gravity(w, q0)
        extra = np.zeros(7)
        extra[3] = 3.0
        for _ in range(100):
            w.step(g + extra)
        _, dq_before, _ = w.joint_state()
        w.step(g + extra)
        _, _, tau = w.joint_state()
        assert dq_before[3] > 0.01
        assert tau[3] == pytest.approx(g[3] + 3.0 - 5.0 * dq_before[3], abs=1e-9)
    finally:
        w.close()


def test_drive_friction_drawn_per_trial() -> None:
    """joint_friction_spread: each reset scales the brakes by a factor drawn from 1 +- spread by its
    seed (the same seed, the same factor); a joint driven above its friction is braked by the scaled
    friction."""
    w = SimWorld(dataclasses.replace(SimConfig.from_yaml(), joint_coulomb_friction=FRICTION,
                                     joint_friction_spread=0.5))
    try:
        factors: dict[int, float] = {}
        for seed in (1, 2, 1):
            w.reset("square", seed=seed)
            factors.setdefault(seed, w.friction_factor)
            assert w.friction_factor == factors[seed] and 0.5 <= w.friction_factor <= 1.5
            q0, _, _ = w.joint_state()
            extra = np.zeros(7)
            extra[3] = 2.0 * FRICTION[3]  # above joint 4's largest friction, 1.5 x 1.1 Nm
            for _ in range(200):
                w.step(_gravity(w, q0) + extra)
            assert w.drive_friction[3] == pytest.approx(-w.friction_factor * FRICTION[3], abs=1e-6)
        assert abs(factors[1] - factors[2]) > 0.05
    finally:
        w.close()
    with pytest.raises(ValueError, match="joint_friction_spread: must be <= 1"):
        dataclasses.replace(SimConfig.from_yaml(), joint_friction_spread=1.5)


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("joint_coulomb_friction", (1.0, -0.1, 0, 0, 0, 0, 0), r"joint_coulomb_friction\[1\]: must be >= 0"),
        ("joint_viscous_friction", (1.0,) * 6, "joint_viscous_friction"),
        ("joint_coulomb_friction", (float("nan"),) * 7, "joint_coulomb_friction"),
    ],
)
def test_bad_friction_refused_naming_it(key: str, value: tuple[float, ...], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(SimConfig.from_yaml(), **{key: value})


def test_replaced_settings_validated_and_unknown_keys_named() -> None:
    cfg = SimConfig.from_yaml()
    assert cfg.replaced({}) is cfg
    replaced = cfg.replaced({"joint_coulomb_friction": [1, 1, 1, 1, 1, 1, 1]})
    assert replaced.joint_coulomb_friction == (1.0,) * 7
    with pytest.raises(ValueError, match="simulator: unknown key.*'frictoin'"):
        cfg.replaced({"frictoin": 1.0})
    with pytest.raises(ValueError, match="joint_coulomb_friction"):
        cfg.replaced({"joint_coulomb_friction": [-1.0] * 7})
