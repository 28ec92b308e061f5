"""Benchmark: the time a campaign on the robot spends beyond the motions of its trials.

Run: python bench/robot_campaign_gap.py [--trials 4] [--profile kuka_drivers] [--mode realtime|lockstep]

Starts sim_bridge and impedance_controller in ``mode:=realtime`` (the simulated robot paced by the wall
clock at 1 kHz, as a real one is) under ``--profile`` with the protocol's limits (what
``eda-ros campaign --write-profile`` writes) and primitive_sequencer running the protocol, on a free
ROS_DOMAIN_ID, then ``eda-ros campaign --backend ros --limit N`` against them. From the store:

- in a trial: its wall time (goal sent to result received) less its duration on the robot's clock
  (START to the end of LIFT): the goal's acceptance, the sequencer's wait for its inputs, the result's
  way back;
- between trials: the result of one to the goal of the next (the store's write, the pre-trial checks);

and their sum per trial, the time beyond the motions themselves (issue target: <= 2 s). Medians over the
trials; the first trial's in-trial figure includes the nodes' warm-up and is printed apart. Also the
controller's safety stops over the campaign (path deviation, Cartesian velocity), from its log.
``--mode lockstep`` (the simulator steps on each command: wall time is not the robot's) gives the
between-trials time and the stops only.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import random
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def start(module: str, params: dict[str, object], env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    argv = [sys.executable, "-m", module, "--ros-args"]
    for key, value in params.items():
        argv += ["-p", f"{key}:={value}"]
    return subprocess.Popen(argv, stdout=open(log, "wb"), stderr=subprocess.STDOUT, env=env,  # noqa: SIM115
                            start_new_session=True, cwd=REPO)


def stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def stops_line(work: Path) -> str:
    """The controller's safety stops in its log (path deviation, Cartesian velocity), counted."""
    log = (work / "controller.log").read_text(errors="replace")
    stops = {what: log.count(what) for what in ("path deviation stop", "Cartesian velocity limit")}
    return "controller safety stops: " + ", ".join(f"{n} {what}" for what, n in stops.items())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4, help="trials of the campaign (default 4)")
    ap.add_argument("--profile", default="kuka_drivers", help="robot profile (default kuka_drivers)")
    ap.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime",
                    help="the nodes' mode (default realtime)")
    args = ap.parse_args()
    if args.trials < 2:
        ap.error("--trials: at least 2 (a gap needs two trials)")
    from eda_ros.robot_profile import raised_profile_text
    from eda_ros.sequencer import SEQUENCES, controller_config

    domain = random.Random(os.getpid() ^ time.time_ns()).randrange(1, 230)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    work = Path(tempfile.mkdtemp(prefix="eda_ros_gap_"))
    profile = work / "robot_profile.yaml"
    profile.write_text(raised_profile_text(args.profile, dataclasses.asdict(controller_config("protocol"))))
    controller = {"mode": args.mode, "robot_profile": str(profile),
                  **SEQUENCES["protocol"][0].CONTROLLER_VALUES}
    procs = [
        start("sim_bridge.node", {"mode": args.mode, "workpiece": "square", "robot_profile": str(profile)},
              env, work / "sim_bridge.log"),
        start("eda_ros.nodes.impedance_controller",
              {k: str(v).replace(" ", "") for k, v in controller.items()}, env, work / "controller.log"),
        start("eda_ros.nodes.primitive_sequencer", {"shape": "square", "sequence": "protocol"}, env,
              work / "sequencer.log"),
    ]
    try:
        deadline = time.monotonic() + 120.0
        while "commanding" not in (work / "controller.log").read_text(errors="replace"):
            if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                print(f"the nodes did not come up (logs in {work})", file=sys.stderr)
                return 1
            time.sleep(0.2)
        out = work / "campaign"
        text = work / "campaign.log"
        campaign = subprocess.Popen(
            [sys.executable, "-m", "eda_ros.cli", "campaign", "--shape", "square", "--backend", "ros",
             "--robot-profile", str(profile), "--out", str(out), "--limit", str(args.trials)],
            env=env, cwd=REPO, stdin=subprocess.DEVNULL, stdout=open(text, "wb"),  # noqa: SIM115
            stderr=subprocess.STDOUT, start_new_session=True,
        )
        procs.append(campaign)
        while campaign.poll() is None:  # a pause waits for an operator this benchmark does not have
            if "campaign paused" in text.read_text(errors="replace"):
                print(text.read_text(errors="replace") + stops_line(work), file=sys.stderr)
                return 1
            time.sleep(0.5)
        if campaign.returncode != 0:
            print(text.read_text(errors="replace"), file=sys.stderr)
            return 1
    finally:
        stop(procs)
    con = sqlite3.connect(out / "campaign.sqlite")
    rows = con.execute(
        "SELECT finished_unix, wall_time_s, sim_time_s FROM trials ORDER BY finished_unix"
    ).fetchall()
    con.close()
    finished, wall, sim = (np.array(c, dtype=float) for c in zip(*rows, strict=True))
    in_trial = wall - sim
    between = (finished[1:] - wall[1:]) - finished[:-1]
    beyond = in_trial[1:] + between
    load = os.getloadavg()[0]
    print(f"{len(rows)} trials, {args.profile}, {args.mode}; load average {load:.1f}")
    print(stops_line(work))
    print(f"between trials (result to the next goal): median {np.median(between):.3f} s")
    if args.mode == "lockstep":
        return 0
    print(f"first trial: {in_trial[0]:.2f} s beyond its motions (with the nodes' warm-up)")
    print(f"in a trial (goal to result, less its duration on the robot's clock): median "
          f"{np.median(in_trial[1:]):.2f} s")
    print(f"beyond the motions per trial: median {np.median(beyond):.2f} s, max {np.max(beyond):.2f} s "
          f"(target <= 2 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
