<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ride_bag</name>
  <version>0.1.0</version>
  <description>rosbag2-compatible MCAP bags without rosbag2: a writer laid out as `ros2 bag record -s mcap` writes (metadata.yaml v9, concatenated message definitions, channel QoS and type hashes), a tolerant reader (rosbag2 MCAP and sqlite3 bags, bare and unfinished .mcap and .db3 files, ROS 1 bags) with vectorised sensor_msgs/Imu, JointState and nav_msgs/Odometry paths, the bag recorder node and the bag player node.</description>
  <maintainer email="ridecomfort@example.com">Ride comfort toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ride_common</exec_depend>
  <exec_depend>ridecomfort_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <!-- The MCAP container is written with the `mcap` Python package (pip, pinned in
       requirements.txt, with its zstandard and lz4 dependencies), and the message types of
       ROS 1 bags are converted with `rosbags` (pip, pinned there too); neither has a rosdep
       key that this package could name here. rosbag2 sqlite3 bags are read with Python's
       own sqlite3 module. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
