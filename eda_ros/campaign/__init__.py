"""The campaign runner: trial jobs, the local and Ray backends that run them, the strategies that pick
trial keys, and the one driver loop that writes results to the store. ROS-free."""
