"""Fixed-link merge of the simulated URDF: exact inertia, frames, the same dynamics as Pinocchio."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest

from sim_bridge import SimConfig, SimWorld
from sim_bridge.urdf_merge import matrix_to_rpy, merge_fixed_links, rpy_to_matrix
from sim_bridge.world import build_robot_urdf

TWO_LINKS = """<robot name="t">
  <link name="a"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit effort="1" lower="-1" upper="1" velocity="1"/></joint>
  <link name="b"><inertial><mass value="1"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial></link>
  <joint name="f" type="fixed"><parent link="b"/><child link="c"/>
    <origin xyz="0 0 0.3" rpy="0 0 1.5707963267948966"/></joint>
  <link name="c"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/></inertial>
    <collision><origin xyz="0.2 0 0" rpy="0 0 0"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <joint name="g" type="fixed"><parent link="c"/><child link="d"/><origin xyz="0 0 0.05"/></joint>
  <link name="d"/>
</robot>"""


def test_rpy_round_trip() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        rpy = rng.uniform([-3.1, -1.5, -3.1], [3.1, 1.5, 3.1])
        R = rpy_to_matrix(rpy)
        assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
        assert np.allclose(rpy_to_matrix(matrix_to_rpy(R)), R, atol=1e-12)
    # URDF convention: rpy = (r, p, y) is Rz(y) Ry(p) Rx(r)
    assert np.allclose(rpy_to_matrix(np.array([0.0, 0.0, np.pi / 2])) @ [1.0, 0, 0], [0, 1.0, 0])
    assert np.allclose(rpy_to_matrix(np.array([np.pi / 2, 0.0, 0.0])) @ [0, 1.0, 0], [0, 0, 1.0])


def test_merge_combines_inertia_exactly() -> None:
    """b (1 kg at its origin) + c (1 kg at 0.1 m along c's x = b's y, 0.3 m up): COM halfway, inertia by
    the parallel-axis theorem with c's axes turned 90 deg about z; d's frame and c's collision follow."""
    text, frames = merge_fixed_links(TWO_LINKS)
    root = ET.fromstring(text)
    assert [link.get("name") for link in root.findall("link")] == ["a", "b"]
    assert [j.get("name") for j in root.findall("joint")] == ["j"]
    b = root.find("link[@name='b']")
    assert b is not None
    inertial = b.find("inertial")
    assert inertial is not None
    mass = inertial.find("mass")
    assert mass is not None and float(mass.get("value", "nan")) == pytest.approx(2.0)
    origin = inertial.find("origin")
    assert origin is not None
    c = np.array([float(v) for v in origin.get("xyz", "").split()])
    assert np.allclose(c, [0.0, 0.05, 0.15])
    el = inertial.find("inertia")
    assert el is not None
    got = np.diag([float(el.get(k, "nan")) for k in ("ixx", "iyy", "izz")])
    d1, d2 = np.array([0.0, -0.05, -0.15]), np.array([0.0, 0.05, 0.15])
    shift = sum(1.0 * (d @ d * np.eye(3) - np.outer(d, d)) for d in (d1, d2))
    expected = np.diag([0.001, 0.002, 0.003]) + np.diag([0.005, 0.004, 0.006]) + shift
    assert expected[1, 2] != 0.0  # the offsets along y and z couple them: principal axes are written
    R = rpy_to_matrix(np.array([float(v) for v in origin.get("rpy", "").split()]))
    assert np.allclose(R @ got @ R.T, expected, atol=1e-12)
    col = b.find("collision/origin")
    assert col is not None
    assert np.allclose([float(v) for v in col.get("xyz", "").split()], [0.0, 0.2, 0.3])
    assert frames["c"].host == "b" and np.allclose(frames["c"].position, [0, 0, 0.3])
    assert frames["d"].host == "b" and np.allclose(frames["d"].position, [0, 0, 0.35])
    assert np.allclose(frames["d"].rotation, rpy_to_matrix(np.array([0.0, 0.0, np.pi / 2])))


def test_merge_names_a_bad_element() -> None:
    bad = TWO_LINKS.replace('<mass value="1"/>\n    <inertia ixx="0.004"',
                            '<mass value="x"/>\n    <inertia ixx="0.004"')
    with pytest.raises(ValueError, match="link c mass"):
        merge_fixed_links(bad)
    with pytest.raises(ValueError, match="joint g"):
        merge_fixed_links(TWO_LINKS.replace('<child link="d"/>', '<child link="e"/>'))


@pytest.mark.parametrize("shape", ["square", "hexagon"])
def test_merged_robot_has_pinocchio_dynamics(shape: str) -> None:
    """PyBullet on the merged URDF (one link per joint) and Pinocchio on the source URDF agree on M(q)
    and the bias forces C(q, dq) dq + g(q), and on the peg tip pose."""
    cfg = SimConfig.from_yaml()
    w = SimWorld(cfg)
    try:
        w.reset(shape)
        path, frames = build_robot_urdf(cfg.urdf_path(), w.workpiece, w.cache_dir)
        assert frames["peg_tip"].host == "lbr_iiwa_link_7"
        cid = w.client_id
        robot = w.body_ids["robot"]
        assert pb.getNumJoints(robot, physicsClientId=cid) == 7
        model = pin.buildModelFromUrdf(str(cfg.urdf_path()))
        data = model.createData()
        rng = np.random.default_rng(5)
        for _ in range(5):
            q = np.asarray(cfg.q_home) + rng.normal(0.0, 0.5, 7)
            dq = rng.normal(0.0, 1.0, 7)
            M = np.array(pb.calculateMassMatrix(robot, q.tolist(), physicsClientId=cid))
            bias = np.array(pb.calculateInverseDynamics(robot, q.tolist(), dq.tolist(), [0.0] * 7,
                                                        physicsClientId=cid))
            upper = pin.crba(model, data, q)  # Pinocchio fills the upper triangle
            assert np.allclose(M, np.triu(upper) + np.triu(upper, 1).T, atol=1e-9, rtol=0)
            assert np.allclose(bias, pin.rnea(model, data, q, dq, np.zeros(7)), atol=1e-9, rtol=0)
        q, _, _ = w.joint_state()
        pin.framesForwardKinematics(model, data, q)
        tip, _ = w.peg_pose()
        assert np.allclose(data.oMf[model.getFrameId("peg_tip")].translation, tip, atol=1e-9)
        assert path.read_text().count("<link ") == 8  # link_0 (base) .. link_7
    finally:
        w.close()
