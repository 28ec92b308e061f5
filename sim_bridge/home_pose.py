"""Offline derivation of the home configuration ``SimConfig.q_home`` (``sim_bridge/config.py``).

Run once by hand (``python -m sim_bridge.home_pose``); the controller never uses IK. Solves, with
Pinocchio, for the arm in the x-z plane (joints 1, 3, 5 fixed at 0: elbow up, no shoulder/wrist roll)
with ``peg_tip`` at ``hole_position + [0, 0, height]`` and the peg vertical (tip z = world -z, tip x =
world -x, so joint 7 stays near 0). Gauss-Newton on joints 2, 4, 6, 7 from an elbow-up seed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

#: Orientation of ``peg_tip`` at home: rotation pi about world y (z down, x along world -x).
R_HOME = np.diag([-1.0, 1.0, -1.0])


def solve_home_q(urdf: str, hole_position: ArrayLike, height: float,
                 seed: ArrayLike = (0.0, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0)) -> NDArray[np.float64]:
    """Joint angles [rad] putting ``peg_tip`` ``height`` [m] above ``hole_position`` [m], peg down."""
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    fid = model.getFrameId("peg_tip")
    target = pin.SE3(R_HOME, np.asarray(hole_position, dtype=float) + np.array([0.0, 0.0, height]))
    cols = [1, 3, 5, 6]
    q = np.array(seed, dtype=float)
    for _ in range(200):
        pin.framesForwardKinematics(model, data, q)
        err = pin.log6(data.oMf[fid].actInv(target)).vector
        if np.linalg.norm(err) < 1e-13:
            break
        jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)[:, cols]
        q[cols] += np.linalg.lstsq(jac, err, rcond=None)[0]
    return q


def main() -> None:
    """Print q_home for the configured hole position and a 40 mm approach height, with its conditioning."""
    from sim_bridge.world import SimConfig

    cfg = SimConfig.from_yaml()
    urdf = str(cfg.urdf_path())
    q = solve_home_q(urdf, cfg.hole_position, 0.04)
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    fid = model.getFrameId("peg_tip")
    pin.framesForwardKinematics(model, data, q)
    sv = np.linalg.svd(pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED),
                       compute_uv=False)
    print("q_home:", [round(float(x), 9) for x in q])
    print("tip:", data.oMf[fid].translation, "cond(J):", sv[0] / sv[-1])


if __name__ == "__main__":
    main()
