"""What a trial looks like: ROS-free scene builders (links, ellipsoids, arrows), samplers, the viewer."""
