cmake_minimum_required(VERSION 3.8)
project(flexrbo_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# Public API of flexrbo_ros: every field carries its unit and meaning in the
# .msg/.srv/.action file. Keep this list in sync with the files on disk.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Design.msg"
  "msg/TipState.msg"
  "msg/Objectives.msg"
  "srv/EvaluateReliability.srv"
  "srv/EvaluateDesigns.srv"
  "action/Optimise.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
