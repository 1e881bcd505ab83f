<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>comfort_eval</name>
  <version>0.1.0</version>
  <description>ISO 2631-1 whole-body vibration evaluation: frequency weightings Wk, Wd, We, Wf (analog and digital), weighted RMS, running RMS, MTVV, VDV, crest factor, Annex C comfort reactions, multi-axis vibration total value, ride-safety statistics (relative dynamic tyre load, suspension travel), batch and streaming.</description>
  <maintainer email="ridecomfort@example.com">Ride comfort toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ride_common</exec_depend>
  <exec_depend>ride_bag</exec_depend>
  <exec_depend>ridecomfort_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ride_comfort_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
