"""The ROS layer: the rclpy nodes (impedance_controller, primitive_sequencer, trial_recorder,
trial_visualizer), their message codecs (``convert``, ``wire``, ``robot_io``), which sim_bridge's node
uses too, and the in-process trial as bags (``trial_bag`` writes one, ``bag_replay`` reads one back)."""
