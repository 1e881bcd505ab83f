cmake_minimum_required(VERSION 3.8)
project(ride_comfort_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ComfortMetrics.msg"
  "msg/AxleSafety.msg"
  "msg/RideSafety.msg"
  "msg/Design.msg"
  "action/Optimize.action"
  DEPENDENCIES action_msgs builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
