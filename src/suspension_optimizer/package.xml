<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>suspension_optimizer</name>
  <version>0.1.0</version>
  <description>Constrained optimisation of front/rear suspension stiffness and damping of the 5-DOF half-car against a weighted ISO 2631 comfort / tyre-load objective, the quarter-car route for comparison, sensitivity maps and speed sweeps, and the optimiser service node.</description>
  <maintainer email="ridecomfort@example.com">Ride comfort toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ride_common</exec_depend>
  <exec_depend>halfcar_model</exec_depend>
  <exec_depend>road_profile</exec_depend>
  <exec_depend>comfort_eval</exec_depend>
  <exec_depend>ridecomfort_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ride_comfort_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
