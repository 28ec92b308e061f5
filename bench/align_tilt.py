"""Why a sequence stops at the hole's entry: the peg's tilt and depth at the end of each state of one trial.

Run: python bench/align_tilt.py [--shape square] [--sequence algorithm1] [--set KEY=VALUE ...]
     [--calibrated] [--sim KEY=VALUE ...]

Prints, per state the trial passed through, its last sim time [s], the angle between the peg's axis and
world z [deg] and the insertion depth [mm], then the trial's reason. A peg of width D in a hole with total
clearance c enters only while tilted less than about c / D rad (square: 0.14 mm / 30 mm = 0.27 deg);
under Coulomb drive friction tau_f [Nm] a rotational stiffness K [Nm/rad] leaves up to tau_f / K rad of
tilt. Example (the campaign's calibrated friction, Algorithm 1 with the paper's amplitude):
  python bench/align_tilt.py --set oscillation_amplitude=0.6 --calibrated
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from eda_ros.commands import add_overrides, add_sim_settings, parse_overrides, sim_config
from eda_ros.core import so3
from eda_ros.trial import TrialSpec, run_trial
from sim_bridge.world import SimWorld


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shape", default="square")
    ap.add_argument("--sequence", default="algorithm1")
    add_overrides(ap)
    add_sim_settings(ap)
    args = ap.parse_args()
    spec = TrialSpec(args.shape, overrides=parse_overrides(args.overrides, args.sequence, args.params_file),
                     sequence=args.sequence)
    world = SimWorld(sim_config(args.sim_settings, args.calibrated))
    last: dict[str, tuple[float, float, float]] = {}

    def hook(t: float, w: SimWorld, ctrl: Any, seq: Any, *_: Any) -> None:
        _pos, q = w.peg_pose()
        axis = so3.quat_to_matrix(np.asarray(q))[:, 2]
        tilt = math.degrees(math.acos(min(1.0, abs(axis[2]))))
        last[seq.state.value] = (t, tilt, 1e3 * w.insertion_depth())

    res = run_trial(spec, world=world, on_step=hook)
    print(f"{'state':10s} {'t [s]':>7s} {'tilt [deg]':>10s} {'depth [mm]':>10s}")
    for state, (t, tilt, depth) in last.items():
        print(f"{state:10s} {t:7.2f} {tilt:10.2f} {depth:10.2f}")
    print(f"{'inserted' if res.success else 'failed'}: {res.reason}")


if __name__ == "__main__":
    main()
