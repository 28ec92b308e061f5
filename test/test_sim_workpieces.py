"""Workpiece dimensions and validation (no PyBullet needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_bridge.workpieces import Workpiece, load_workpieces, rotation_to_quat_xyzw, workpieces_from_dict

SPEC_CLEARANCE = {"square": 0.14e-3, "hexagon": 0.18e-3, "circle": 0.20e-3, "triangle": 0.20e-3}


def test_four_workpieces_with_specified_clearance() -> None:
    wps = load_workpieces()
    assert set(wps) == set(SPEC_CLEARANCE)
    for name, wp in wps.items():
        assert wp.clearance == pytest.approx(SPEC_CLEARANCE[name], abs=1e-12)
        assert wp.hole_inscribed_diameter - wp.peg_inscribed_diameter == pytest.approx(SPEC_CLEARANCE[name])
        assert wp.hole_depth >= 0.030 and wp.peg_length == 0.07
        assert wp.chamfer == pytest.approx(0.001)
    assert wps["square"].sides == 4 and wps["hexagon"].sides == 6 and wps["triangle"].sides == 3
    assert wps["circle"].sides >= 12


def _base(**kw: object) -> dict[str, object]:
    d: dict[str, object] = dict(name="t", sides=6, peg_inscribed_diameter=0.03, clearance=2e-4,
                                hole_depth=0.035,
                                chamfer=0.001, wall_thickness=0.02, floor_thickness=0.005)
    d.update(kw)
    return d


@pytest.mark.parametrize(
    ("field", "value"),
    [("sides", 2), ("sides", 4.5), ("clearance", -1e-4), ("clearance", 0.0), ("hole_depth", 0.08),
     ("chamfer", -0.001), ("peg_inscribed_diameter", float("nan")), ("wall_thickness", 0.0),
     ("peg_length", 0.05), ("peg_edge_radius", 0.01), ("max_children_per_body", 17)],
)
def test_invalid_dimension_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        Workpiece(**_base(**{field: value}))  # type: ignore[arg-type]


def test_yaml_mapping_errors() -> None:
    with pytest.raises(ValueError, match="unknown field"):
        workpieces_from_dict({"defaults": {}, "workpieces": {"x": {**_base(), "colour": 1}}})
    with pytest.raises(ValueError, match="missing"):
        workpieces_from_dict({"workpieces": {"x": {"sides": 4}}})
    with pytest.raises(ValueError, match="workpieces"):
        workpieces_from_dict({"workpieces": {}})


@pytest.mark.parametrize("name", sorted(SPEC_CLEARANCE))
def test_box_and_prism_geometry(name: str) -> None:
    wp = load_workpieces()[name]
    groups = wp.box_groups()
    assert all(len(g) <= 15 for g in groups)
    boxes = [b for g in groups for b in g]
    assert len(boxes) == 3 * wp.sides + 1
    for b in boxes:
        assert np.allclose(b.rotation.T @ b.rotation, np.eye(3), atol=1e-12)
        assert np.all(b.half_extents > 0)
    for b in (b for b in boxes if b.role == "wall"):
        n = b.rotation[:, 0]
        inner = b.centre - b.half_extents[0] * n
        assert float(np.dot(inner[:2], n[:2])) == pytest.approx(wp.hole_apothem, abs=1e-12)
    for b in (b for b in boxes if b.role == "chamfer"):
        assert abs(float(b.rotation[2, 2])) == pytest.approx(math.sqrt(0.5), abs=1e-12)
    prisms = wp.side_prisms()
    assert len(prisms) == wp.sides
    for k, v in enumerate(prisms):
        th = wp.face_normal_angles[k]
        r = v[:, 0] * math.cos(th) + v[:, 1] * math.sin(th)
        assert r.min() == pytest.approx(wp.hole_apothem, abs=1e-12)
        assert v[:, 2].max() == 0.0 and v[:, 2].min() == pytest.approx(-wp.hole_depth)
    peg = wp.peg_polygon()
    n0 = wp.peg_face_normal_angles[0]
    assert float(np.max(peg @ np.array([math.cos(n0), math.sin(n0)]))) == pytest.approx(wp.peg_apothem)


def test_quaternion_roundtrip() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = rng.normal(size=3)
        th = np.linalg.norm(a)
        k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]) / th
        R = np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * k @ k
        x, y, z, w = rotation_to_quat_xyzw(R)
        R2 = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                       [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                       [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        assert np.allclose(R, R2, atol=1e-12)
