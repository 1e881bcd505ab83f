<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ride_analysis</name>
  <version>0.1.0</version>
  <description>Rides beyond one model run: validation and identification of the half-car against measured drives, design studies (vehicles x roads x speeds x designs) and fleets of bags on Dask, and the summaries the CLI and the report print. No rclpy.</description>
  <maintainer email="ridecomfort@example.com">Ride comfort toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ride_common</exec_depend>
  <exec_depend>road_profile</exec_depend>
  <exec_depend>halfcar_model</exec_depend>
  <exec_depend>comfort_eval</exec_depend>
  <exec_depend>suspension_optimizer</exec_depend>
  <exec_depend>ride_bag</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Studies and fleets run on dask.distributed and write Parquet with pyarrow (pip, pinned in
       requirements.txt); neither has a rosdep key that this package could name here. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
