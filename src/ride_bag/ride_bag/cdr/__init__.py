"""XCDR1 codecs of the suite's streams: numpy only, both directions, no rclpy.

Encoders write whole blocks of Imu, JointState, Header, TFMessage and Path messages
(:mod:`.encode`); the decoders read Imu, JointState, Odometry and Path from their bytes, little
or big endian, as ``mcap_ros2`` does beside ``mcap`` (:mod:`.imu`, :mod:`.joint_state`,
:mod:`.odometry`, :mod:`.path`). ROS 1 serialised Imu, JointState and Odometry decode too.
"""
