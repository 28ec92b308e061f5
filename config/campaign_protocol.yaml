# Overrides of the parameters of the authors' real-robot campaign protocol (eda_ros.sequencer
# CampaignProtocol), read by the in-process trial and the campaign (eda-ros campaign runs it by default;
# eda-ros trial/sweep --sequence protocol). Plain `key: value` pairs, only values that differ from the
# defaults; the defaults with their source (the application's step, or "ours"), units and ranges:
# docs/parameters.md. `--set key=value` and a campaign's `overrides:` apply over this file.
{}
