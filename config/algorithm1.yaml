# Overrides of the Algorithm 1 parameters (peg-in-hole without vision), read by eda_ros.sequencer: the
# in-process trial, sweep and campaign, and the primitive_sequencer's goals. Plain `key: value` pairs,
# only values that differ from the defaults; the defaults, the line of Algorithm 1 each belongs to,
# units and ranges: docs/parameters.md. `eda-ros trial --set key=value` and the /eda/assemble goal's
# overrides apply over this file.
{}
