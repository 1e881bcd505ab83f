<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>halfcar_model</name>
  <version>0.1.0</version>
  <description>5-DOF half-car with seat (bounce, pitch, seat, front and rear unsprung masses): Lagrange equations, modal analysis, frequency response and response PSD/RMS, exact time-domain simulation (linear and nonlinear), and the vehicle node (seat and body IMUs, axles, state, TF).</description>
  <maintainer email="ridecomfort@example.com">Ride comfort toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ride_common</exec_depend>
  <exec_depend>road_profile</exec_depend>
  <exec_depend>ridecomfort_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ride_bag</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
