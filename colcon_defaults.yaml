# Read by colcon-defaults whenever colcon runs in the repository root, so that plain
# `colcon build` / `colcon test` here do what scripts/setup.sh does:
# - the root package.xml (eda_ros) hides the nested eda_ros_msgs/ from colcon's crawler,
#   so both are listed as base paths;
# - everything is installed into the virtual environment itself (.venv), which is what
#   `source .venv/bin/activate` puts on the path.
build:
  base-paths: [".", "eda_ros_msgs"]
  merge-install: true
  install-base: ".venv"
test:
  base-paths: [".", "eda_ros_msgs"]
  merge-install: true
  install-base: ".venv"
list:
  base-paths: [".", "eda_ros_msgs"]
graph:
  base-paths: [".", "eda_ros_msgs"]
info:
  base-paths: [".", "eda_ros_msgs"]
