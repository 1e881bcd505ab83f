"""The physical and naming constants the whole suite shares, defined once here."""

#: Standard gravity, m/s^2 (ISO 80000-3). The IMU streams carry specific force (REP 145): an
#: accelerometer at rest reads +GRAVITY on its up axis; the model's static loads use it too.
GRAVITY = 9.80665

#: Nanoseconds per second (ROS and MCAP time stamps are integer nanoseconds).
NS_PER_S = 1_000_000_000

#: The half-car's axles, front first: the order of every per-axle array, key and joint name.
AXLES = ('front', 'rear')

#: Sample rates of a simulated or evaluated ride, Hz: below 50 Hz the seat's W_k evaluation
#: covers less than 20 Hz of its 0.5-80 Hz band; above 1 MHz the ride is all memory.
MIN_RIDE_FS, MAX_RIDE_FS = 50.0, 1e6
