"""The trial viewer: scene builders against the model, bag replay, and the page in a real headless Chromium.

The browser tests start ``eda-ros view`` (a subprocess) or a live in-process trial, open the page in
Debian's chromium (scripts/setup.sh installs it) and count robot-coloured pixels in the screenshot
against an empty scene with the same camera.
"""

from __future__ import annotations

import socket
import threading
from pathlib import Path

import numpy as np
import pytest
from browser import Browser

from eda_ros.core.impedance import CartesianImpedance
from eda_ros.core.robot_model import RobotModel, default_urdf_path
from eda_ros.core.so3 import quat_to_matrix
from eda_ros.nodes.bag_replay import read_bag_trial
from eda_ros.nodes.trial_bag import record_trial
from eda_ros.recording import read_bag
from eda_ros.trial import TrialSpec, run_trial
from eda_ros.visual.sampler import TrialSampler
from eda_ros.visual.scene import (
    ROTATIONAL_STIFFNESS_SCALE,
    TRANSLATIONAL_STIFFNESS_SCALE,
    link_poses,
    load_obj,
    stiffness_ellipsoids,
    urdf_visuals,
    world_stiffness,
)

SIM_TIME = 1.0  # [s] of the recorded trial: approach only, enough to see the robot move


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def robot_pixels(img: np.ndarray) -> int:
    """Pixels of the iiwa's light-blue links (URDF material Blue, 0.5 0.7 1.0, shaded) left of the GUI
    panel, below the page's notices and right of the axes gizmo (bottom left)."""
    region = img[170:-80, 100: int(0.7 * img.shape[1])].astype(np.int32)
    r, g, b = region[..., 0], region[..., 1], region[..., 2]
    return int(np.count_nonzero((b > 150) & (b - r > 45) & (g - r > 20) & (b - g > 15)))


@pytest.fixture(scope="module")
def trial_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp("view") / "square_view"
    record_trial(TrialSpec("square", 0.002, -0.001, 0.0, max_sim_time=SIM_TIME), bag)
    return bag


def test_link_poses_are_pinocchio_fk() -> None:
    robot = RobotModel.from_urdf()
    q = np.array([0.3, 0.7, -0.2, -1.4, 0.5, 0.9, -0.6])
    poses = link_poses(robot.model, robot.model.createData(), q)
    p, R = robot.tcp_pose(q)
    np.testing.assert_allclose(poses["peg_tip"][0], p, atol=1e-12)
    np.testing.assert_allclose(poses["peg_tip"][1], R, atol=1e-12)
    assert {f"lbr_iiwa_link_{i}" for i in range(8)} <= set(poses)
    # link 1 turns about its z axis with joint 1 only
    np.testing.assert_allclose(poses["lbr_iiwa_link_1"][1][:2, 0], [np.cos(0.3), np.sin(0.3)], atol=1e-12)


def test_ellipsoid_axes_are_the_stiffness_in_force() -> None:
    R0 = quat_to_matrix(np.array([0.2, -0.4, 0.1, 0.9]) / np.linalg.norm([0.2, -0.4, 0.1, 0.9]))
    z = CartesianImpedance(np.array([300.0, 800.0, 1500.0, 20.0, 60.0, 90.0]), frame="tool")
    K = world_stiffness(z, R0)
    trans, rot = stiffness_ellipsoids(K, np.array([0.5, 0.0, 0.2]))
    for e, k in ((trans, [300.0, 800.0, 1500.0]), (rot, [20.0, 60.0, 90.0])):
        np.testing.assert_allclose(e.stiffness, k, rtol=1e-12)
        for i in range(3):  # principal direction i = tool axis i; a unit stretch along it costs k_i
            assert abs(abs(e.axes[:, i] @ R0[:, i]) - 1.0) < 1e-9
            u = e.axes[:, i]
            block = K[:3, :3] if e is trans else K[3:, 3:]
            np.testing.assert_allclose(block @ u, k[i] * u, atol=1e-9)
        assert np.linalg.det(e.axes) > 0
    np.testing.assert_allclose(trans.radii(TRANSLATIONAL_STIFFNESS_SCALE), 5e-5 * np.array([300, 800, 1500]))
    np.testing.assert_allclose(rot.radii(ROTATIONAL_STIFFNESS_SCALE), 5e-4 * np.array([20, 60, 90]))
    # world-frame impedances are not rotated
    zw = CartesianImpedance(z.stiffness, frame="world")
    np.testing.assert_allclose(world_stiffness(zw, R0), np.diag(z.stiffness))


def test_urdf_meshes_load() -> None:
    visuals = urdf_visuals(default_urdf_path())
    assert [v.link for v in visuals] == [f"lbr_iiwa_link_{i}" for i in range(8)]
    verts, faces = load_obj(visuals[1].mesh)
    assert verts.shape[1] == 3 and faces.shape[1] == 3 and faces.max() < len(verts)
    assert 0.05 < float(np.ptp(verts[:, 2])) < 0.5  # a link is decimetres long [m]


def test_bag_replays_as_samples(trial_bag: Path) -> None:
    trial = read_bag_trial(read_bag(trial_bag), rate_hz=50.0)
    assert trial.shape == "square"
    assert trial.hole_offset == pytest.approx((0.002, -0.001))
    n = len(trial.samples)
    assert abs(n - 50.0 * SIM_TIME) <= 2, n
    times = np.array([s.t for s in trial.samples])
    assert np.all(np.diff(times) > 0) and times[-1] <= SIM_TIME
    robot = RobotModel.from_urdf()
    for s in trial.samples[::10]:  # the recorded TCP is the model's FK of the recorded joints
        np.testing.assert_allclose(robot.tcp_pose(s.q)[0], s.p, atol=2e-3)
        assert s.true_wrench is not None and s.state
    assert trial.timeline[0][1] == "APPROACH"
    with pytest.raises(ValueError, match="rate_hz"):
        read_bag_trial(read_bag(trial_bag), rate_hz=0.0)


def _empty_scene_pixels(browser: Browser) -> int:
    """Robot pixels of a page with the viewer's camera and grid but nothing else."""
    import viser

    from eda_ros.visual.viewer import CAMERA_POSITION, CAMERA_TARGET

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        server.scene.set_up_direction("+z")
        server.scene.add_grid("/grid", width=2.0, height=2.0, cell_size=0.1, section_size=0.5)
        server.initial_camera.position, server.initial_camera.look_at = CAMERA_POSITION, CAMERA_TARGET
        browser.open(f"http://127.0.0.1:{server.get_port()}")
        return robot_pixels(browser.screenshot_until(lambda im: robot_pixels(im) > 0, attempts=8))
    finally:
        server.stop()


@pytest.mark.slow  # a real browser
def test_view_command_shows_the_robot_in_chromium(trial_bag: Path, ros_process, tmp_path: Path) -> None:
    from PIL import Image

    port = free_port()
    proc = ros_process(["-m", "eda_ros.cli", "view", str(trial_bag), "--port", str(port)], name="view")
    proc.wait_for_output(r"open http://127\.0\.0\.1:\d+", timeout=120)
    browser = Browser()
    try:
        browser.open(f"http://127.0.0.1:{port}")
        img = browser.screenshot_until(lambda im: robot_pixels(im) > 3000)
        Image.fromarray(img).save(tmp_path / "view.png")
        text = browser.call("Runtime.evaluate", expression="document.body.innerText")["result"]["value"]
        empty = _empty_scene_pixels(browser)
    finally:
        browser.close()
    print(f"robot pixels: view {robot_pixels(img)}, empty scene {empty}")
    assert robot_pixels(img) > 3000, f"robot not visible (screenshot {tmp_path / 'view.png'})"
    assert empty < 100, f"{empty} robot-coloured pixels in an empty scene"
    assert "APPROACH" in text and "time [s]" in text


@pytest.mark.slow  # a real browser
def test_live_trial_view_in_chromium(tmp_path: Path) -> None:
    from eda_ros.visual.viewer import open_view

    view = open_view("hexagon", port=free_port())
    browser = Browser()
    try:
        sampler = TrialSampler(rate_hz=50.0)
        view.follow(sampler.samples, sampler.timeline)
        browser.open(view.url)
        browser.screenshot_until(lambda _im: view.client_count() > 0, attempts=30)
        done = threading.Event()
        result = []

        def trial() -> None:
            result.append(run_trial(TrialSpec("hexagon", max_sim_time=0.6), on_step=sampler))
            done.set()

        th = threading.Thread(target=trial)
        th.start()
        th.join(timeout=600)
        assert done.is_set() and result
        assert abs(len(sampler.samples) - 0.6 * 50.0) <= 2
        last = f"t = {sampler.samples[-1].t:.2f} s"

        def page_text() -> str:
            reply = browser.call("Runtime.evaluate", expression="document.body.innerText")
            return str(reply["result"]["value"])

        img = browser.screenshot_until(lambda im: robot_pixels(im) > 3000 and last in page_text())
        text = page_text()
    finally:
        browser.close()
        view.close()
    assert robot_pixels(img) > 3000
    assert last in text, text  # the page followed the trial to its last sample


def test_bag_has_the_visual_topics_at_50_hz(trial_bag: Path) -> None:
    bag = read_bag(trial_bag)
    counts = bag.counts
    for topic in ("/robot_description", "/tf_static", "/eda/visual/fixture"):
        assert counts[topic] == 1, (topic, counts)
        assert bag.topics[topic].offered_qos[0].durability == "transient_local"
    for topic in ("/tf", "/eda/visual/markers"):
        assert abs(counts[topic] - 50.0 * SIM_TIME) <= 2, (topic, counts[topic])
    assert counts["/joint_states"] >= 900  # the 1 kHz streams are unchanged
    # a recorded link frame is the model's FK of the joint state recorded at the same time
    robot = RobotModel.from_urdf()
    data = robot.model.createData()
    joints = dict(bag.messages("/joint_states"))
    for t_ns, tf in bag.messages("/tf")[::10]:
        poses = link_poses(robot.model, data, np.array(joints[t_ns].position))
        frames = {tr.child_frame_id: tr.transform for tr in tf.transforms}
        tr = frames["lbr_iiwa_link_5"].translation
        np.testing.assert_allclose([tr.x, tr.y, tr.z], poses["lbr_iiwa_link_5"][0], atol=1e-9)
        assert "x0" in frames
    hole = bag.messages("/tf_static")[0][1].transforms[0].transform.translation
    np.testing.assert_allclose([hole.x, hole.y, hole.z], [0.58 + 0.002, -0.001, 0.15], atol=1e-9)
    markers = bag.messages("/eda/visual/markers")[-1][1].markers
    expected = {("stiffness", 0), ("stiffness", 1), ("wrench", 0), ("state", 0)}
    assert {(m.ns, m.id) for m in markers} >= expected
    visual = sum(len(d) for topic in ("/tf", "/eda/visual/markers") for _, d in bag.raw[topic])
    js = sum(len(d) for _, d in bag.raw["/joint_states"])
    assert visual < js, (visual, js)  # the 50 Hz visual topics add less than the 1 kHz joint states


@pytest.mark.slow  # a real browser
def test_trial_view_command_shows_the_whole_trial(ros_process, tmp_path: Path) -> None:
    import json

    port = free_port()
    # the search times out: a short trial (about 2 s of sim time) that ends in FAILED
    proc = ros_process(["-m", "eda_ros.cli", "trial", "--shape", "square", "--json", "--view",
                        "--set", "timeout_search=0.3", "--view-port", str(port), "--view-for", "600"],
                       name="trial_view")
    proc.wait_for_output(rf"trial view: http://127\.0\.0\.1:{port}", timeout=120)
    browser = Browser()
    try:
        browser.open(f"http://127.0.0.1:{port}")
        line = proc.wait_for_output(r"(\{\"success\".*\})\n", timeout=150).group(1)
        result = json.loads(line)
        final = result["timeline"][-1][1]

        def page_text() -> str:
            reply = browser.call("Runtime.evaluate", expression="document.body.innerText")
            return str(reply["result"]["value"])

        img = browser.screenshot_until(lambda im: robot_pixels(im) > 3000 and f"state {final}" in page_text())
        text = page_text()
    finally:
        browser.close()
    assert robot_pixels(img) > 3000
    assert f"state {final}" in text, text  # the page followed the trial to its end
    assert all(name in text for _, name in result["timeline"])  # the state timeline is on the page


def test_view_options_are_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from eda_ros.cli import main

    assert main(["view", str(tmp_path / "nope")]) == 2
    assert "is not a bag directory" in capsys.readouterr().err
    assert main(["trial", "--shape", "square", "--view-for", "5"]) == 2
    assert "--view-for: needs --view" in capsys.readouterr().err
    assert main(["trial", "--shape", "square", "--view", "--ros"]) == 2
    assert "--view: shows the in-process trial" in capsys.readouterr().err
    empty = tmp_path / "empty_bag"
    empty.mkdir()
    assert main(["view", str(empty), "--for", "-1"]) == 2
    assert "--for: expected a positive number" in capsys.readouterr().err
