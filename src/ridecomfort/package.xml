<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ridecomfort</name>
  <version>0.1.0</version>
  <description>The ridecomfort application: the CLI (one module per verb over library pipelines), the report, the graph runner, the launch file and the installed parameter files.</description>
  <maintainer email="ridecomfort@example.com">Ride comfort toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
