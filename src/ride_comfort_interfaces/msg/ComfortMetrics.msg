# ISO 2631-1 evaluation of a seat accelerometer (sensor_msgs/Imu) so far, as comfort_eval
# publishes it on /comfort/metrics. SI units; a value that cannot be computed yet is NaN.

# ISO 2631-1 Annex C: the most severe likely reaction whose band holds aw (the bands overlap).
uint8 COMFORT_NOT_UNCOMFORTABLE=0        # aw < 0.315 m/s^2
uint8 COMFORT_A_LITTLE_UNCOMFORTABLE=1   # 0.315 to 0.63 m/s^2
uint8 COMFORT_FAIRLY_UNCOMFORTABLE=2     # 0.5 to 1.0 m/s^2
uint8 COMFORT_UNCOMFORTABLE=3            # 0.8 to 1.6 m/s^2
uint8 COMFORT_VERY_UNCOMFORTABLE=4       # 1.25 to 2.5 m/s^2
uint8 COMFORT_EXTREMELY_UNCOMFORTABLE=5  # aw > 2 m/s^2
uint8 COMFORT_UNKNOWN=255                # no aw yet (too few samples) or aw not finite

# stamp: the last evaluated IMU sample; frame_id: the IMU's frame.
std_msgs/Header header
# Topic the IMU samples came from.
string imu_topic
# Sample rate used for the weighting filters (Hz): the configured one or the one from stamps.
float64 sample_rate_hz
# IMU samples evaluated (-).
uint64 samples
# Evaluated duration (s): samples / sample_rate_hz.
float64 duration_s

# Vibration total value of the evaluated axes (m/s^2): root sum of squares of the axis values
# below with their multiplying factors k (ISO 2631-1 8.2.3).
float64 aw
# Frequency-weighted RMS acceleration of the x (fore-aft) axis (m/s^2); NaN if not evaluated.
float64 aw_x
# Frequency-weighted RMS acceleration of the y (lateral) axis (m/s^2); NaN if not evaluated.
float64 aw_y
# Frequency-weighted RMS acceleration of the z (vertical) axis (m/s^2); NaN if not evaluated.
float64 aw_z
# Running RMS total value over the last 1 s, linear integration (m/s^2, ISO 2631-1 6.3.2.1).
float64 running_rms
# Running RMS total value, exponential averaging with 1 s time constant (m/s^2, eq. 5).
float64 running_rms_exponential
# Maximum transient vibration value: the largest running_rms so far (m/s^2).
float64 mtvv
# Fourth-power vibration dose value (m/s^1.75, ISO 2631-1 6.3.2).
float64 vdv
# Crest factor: peak |weighted acceleration| / aw (-).
float64 crest_factor
# MTVV / aw (-); above 1.5 the basic method may underestimate (ISO 2631-1 6.3.3).
float64 mtvv_ratio
# VDV / (aw * duration_s^0.25) (-); above 1.75 the basic method may underestimate.
float64 vdv_ratio

# One of the COMFORT_* constants above.
uint8 comfort_code
# Every Annex C reaction whose band holds aw, mildest first, joined by " / " (empty if unknown).
string comfort_label

# Samples with the same stamp as the one before, skipped (-).
uint64 duplicates
# Samples stamped before the one before, skipped (-).
uint64 out_of_order
# Gaps between consecutive stamps longer than the gap factor times the sample period (-).
uint64 gaps
# Samples skipped because a value was not finite or absurd (beyond any vehicle's range) (-).
uint64 rejected
# Time missing in those gaps (s).
float64 gap_time_s
# Times the sample rate from stamps changed enough to restart the filters (-).
uint32 rate_changes
# Seat IMU samples DDS reported lost to this node's subscription (its message-lost event: a
# best-effort sample that never arrived, or that a full queue deeper than the middleware's limit
# refused). Samples overwritten in a full KEEP_LAST queue are not reported by DDS: they show as
# gaps (-).
uint64 lost
