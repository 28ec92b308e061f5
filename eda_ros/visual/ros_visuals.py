"""The standard ROS visual topics of a trial, built from :mod:`eda_ros.visual.scene`: TF, markers, the
robot description. Shared by the ``trial_visualizer`` node and the in-process bag writer.

Topics (frame ``world`` = robot base, REP-103):
- ``/robot_description`` std_msgs/String (transient local): the URDF, meshes as ``file://`` URIs;
- ``/tf`` tf2_msgs/TFMessage: world -> every link (Pinocchio FK of the measured joints), world -> ``x0``;
- ``/tf_static`` (transient local): world -> ``hole`` (the hole entry frame, +z out of the hole);
- ``/eda/visual/fixture`` visualization_msgs/MarkerArray (transient local): workpiece boxes and table
  (ns ``workpiece``), the peg in frame ``peg`` (ns ``peg``);
- ``/eda/visual/markers`` visualization_msgs/MarkerArray: the stiffness ellipsoids at x0 (ns
  ``stiffness``, id 0 translational, 1 rotational; diameters = 2 x stiffness x scale, see ``scene``),
  the estimated and true force arrows at the TCP (ns ``wrench``, id 0 estimated, 1 true) and the
  sequencer state (ns ``state``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, TransformStamped
from numpy.typing import NDArray
from std_msgs.msg import ColorRGBA
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from eda_ros.core import so3
from eda_ros.visual.scene import (
    FORCE_SCALE,
    ROTATIONAL_STIFFNESS_SCALE,
    TRANSLATIONAL_STIFFNESS_SCALE,
    Pose,
    SceneSample,
    arrow,
    prism_mesh,
    stiffness_ellipsoids,
)
from sim_bridge.workpieces import Workpiece

WORLD = "world"
MARKERS_TOPIC = "/eda/visual/markers"
FIXTURE_TOPIC = "/eda/visual/fixture"
VISUAL_RATE = 50.0  # [Hz] default rate of /tf and the markers (node timer, bag writer)


def _colour(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def transform(parent: str, child: str, p: NDArray[np.float64], R: NDArray[np.float64],
              stamp: Time) -> TransformStamped:
    """parent -> child at (p [m], R)."""
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(v) for v in p)
    qx, qy, qz, qw = (float(v) for v in so3.matrix_to_quat(R))
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = qx, qy, qz, qw
    return t


def tf_message(poses: dict[str, Pose], stamp: Time, x0: Pose | None = None) -> TFMessage:
    """world -> every link of ``poses`` (and -> ``x0``)."""
    transforms = [transform(WORLD, name, p, R, stamp) for name, (p, R) in poses.items()]
    if x0 is not None:
        transforms.append(transform(WORLD, "x0", x0[0], x0[1], stamp))
    return TFMessage(transforms=transforms)


def _pose_into(m: Marker, p: NDArray[np.float64], R: NDArray[np.float64]) -> None:
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in p)
    qx, qy, qz, qw = (float(v) for v in so3.matrix_to_quat(R))
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = qx, qy, qz, qw


def _marker(ns: str, mid: int, kind: int, stamp: Time, frame: str = WORLD) -> Marker:
    m = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.header.stamp, m.header.frame_id = stamp, frame
    m.pose.orientation.w = 1.0
    return m


def workpiece_markers(wp: Workpiece, hole_p: NDArray[np.float64], hole_R: NDArray[np.float64],
                      table: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
                      stamp: Time) -> list[Marker]:
    """The fixture's boxes (world frame, from the hole pose), the table and the peg (frame ``peg``)."""
    out = []
    for i, box in enumerate(wp.hole_boxes()):
        m = _marker("workpiece", i, Marker.CUBE, stamp)
        _pose_into(m, hole_p + hole_R @ box.centre, hole_R @ box.rotation)
        m.scale.x, m.scale.y, m.scale.z = (float(2.0 * v) for v in box.half_extents)
        m.color = _colour(0.59, 0.59, 0.62)
        out.append(m)
    if table is not None:
        m = _marker("workpiece", len(out), Marker.CUBE, stamp)
        _pose_into(m, table[0], np.eye(3))
        m.scale.x, m.scale.y, m.scale.z = (float(2.0 * v) for v in table[1])
        m.color = _colour(0.55, 0.45, 0.35)
        out.append(m)
    peg = _marker("peg", 0, Marker.TRIANGLE_LIST, stamp, frame="peg")
    verts, faces = prism_mesh(wp.peg_polygon(), 0.0, wp.peg_length)
    peg.points = [Point(x=float(v[0]), y=float(v[1]), z=float(v[2])) for v in verts[faces.ravel()]]
    peg.scale.x = peg.scale.y = peg.scale.z = 1.0
    peg.color = _colour(0.85, 0.65, 0.2)
    out.append(peg)
    return out


def sample_markers(s: SceneSample, stamp: Time) -> list[Marker]:
    """Stiffness ellipsoids at x0, force arrows at the TCP, the state text: the markers that move."""
    out = []
    trans, rot = stiffness_ellipsoids(s.stiffness, s.p0)
    for mid, e, scale, colour in ((0, trans, TRANSLATIONAL_STIFFNESS_SCALE, _colour(0.24, 0.78, 0.35, 0.35)),
                                  (1, rot, ROTATIONAL_STIFFNESS_SCALE, _colour(0.67, 0.35, 0.86, 0.2))):
        m = _marker("stiffness", mid, Marker.SPHERE, stamp)
        _pose_into(m, e.centre, e.axes)
        m.scale.x, m.scale.y, m.scale.z = (float(2.0 * r) for r in e.radii(scale))
        m.color = colour
        out.append(m)
    for mid, w, colour in ((0, s.wrench, _colour(0.9, 0.12, 0.12)),
                           (1, s.true_wrench, _colour(0.12, 0.12, 0.9))):
        m = _marker("wrench", mid, Marker.ARROW, stamp)
        if w is None:
            m.action = Marker.DELETE
        else:
            a, b = arrow(s.p, w[:3], FORCE_SCALE)
            m.points = [Point(x=float(a[0]), y=float(a[1]), z=float(a[2])),
                        Point(x=float(b[0]), y=float(b[1]), z=float(b[2]))]
            m.scale.x, m.scale.y, m.scale.z = 0.004, 0.008, 0.01  # shaft, head diameter, head length [m]
            m.color = colour
        out.append(m)
    text = _marker("state", 0, Marker.TEXT_VIEW_FACING, stamp)
    _pose_into(text, s.p0 + np.array([0.0, 0.0, 0.12]), np.eye(3))
    text.scale.z = 0.03
    text.text = s.state
    text.color = _colour(0.1, 0.1, 0.1)
    out.append(text)
    return out


def marker_array(markers: list[Marker]) -> MarkerArray:
    """The markers as one MarkerArray."""
    return MarkerArray(markers=markers)


def robot_description(urdf: Path) -> str:
    """The URDF text with its relative mesh paths as absolute ``file://`` URIs (RViz, Foxglove)."""
    mesh_dir = (urdf.parent / "meshes").resolve()
    return urdf.read_text(encoding="utf-8").replace('filename="meshes/', f'filename="file://{mesh_dir}/')
