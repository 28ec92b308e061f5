"""rclpy shells around the core: impedance_controller, primitive_sequencer, trial_recorder."""
