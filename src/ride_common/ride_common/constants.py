"""The physical and naming constants the whole suite shares, defined once here."""

#: Standard gravity, m/s^2 (ISO 80000-3). The IMU streams carry specific force (REP 145): an
#: accelerometer at rest reads +GRAVITY on its up axis; the model's static loads use it too.
GRAVITY = 9.80665

#: Nanoseconds per second (ROS and MCAP time stamps are integer nanoseconds).
NS_PER_S = 1_000_000_000

#: The half-car's axles, front first: the order of every per-axle array, key and joint name.
AXLES = ('front', 'rear')
