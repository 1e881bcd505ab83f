<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ride_comfort_interfaces</name>
  <version>0.1.0</version>
  <description>
    Typed messages and the optimiser action of the ridecomfort suite: ISO 2631-1 comfort
    metrics of a seat IMU, ride safety (dynamic tyre load, suspension travel) per axle, and
    the suspension design optimisation.
  </description>
  <maintainer email="ridecomfort@example.com">Ride comfort toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>action_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
