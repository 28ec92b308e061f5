# Overrides of the sim_bridge parameters (the simulator's and the node's), a ROS params file. Read by the
# sim_bridge node and by the in-process trial, sweep and campaign (sim_bridge/config.py); the defaults,
# units, ranges and the source of each value: docs/parameters.md. Put only values that differ from the
# defaults here, e.g. `joint_coulomb_friction: [2.6, 2.6, 1.4, 1.4, 1.3, 0.5, 0.5]`; a bad or unknown
# key is refused naming it. `-p name:=value` (node) and `--sim name=value` (eda-ros trial) override it.
sim_bridge:
  ros__parameters: {}
