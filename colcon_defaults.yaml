# colcon reads this file from the folder it runs in (colcon-defaults). colcon does not
# look for packages inside a package's folder, and this repository's root is the
# flexrbo_ros package, so the interface package msg_defs/ (flexrbo_interfaces) is named
# as a second base path. In a ROS 2 workspace (repository in src/flexrbo_ros) use
# `--base-paths src src/flexrbo_ros/msg_defs` instead (see README).
build:
  base-paths: [".", "msg_defs"]
test:
  base-paths: [".", "msg_defs"]
list:
  base-paths: [".", "msg_defs"]
graph:
  base-paths: [".", "msg_defs"]
info:
  base-paths: [".", "msg_defs"]
