<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ridecomfort</name>
  <version>0.1.0</version>
  <description>The ridecomfort application: the CLI (one module per verb over library pipelines), the report, the graph runner, the launch file and the installed parameter files.</description>
  <maintainer email="ridecomfort@example.com">Ride comfort toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ride_common</exec_depend>
  <exec_depend>halfcar_model</exec_depend>
  <exec_depend>road_profile</exec_depend>
  <exec_depend>comfort_eval</exec_depend>
  <exec_depend>suspension_optimizer</exec_depend>
  <exec_depend>ride_bag</exec_depend>
  <exec_depend>ride_analysis</exec_depend>
  <exec_depend>ridecomfort_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
