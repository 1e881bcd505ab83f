# comfort_eval_node: rolling ISO 2631-1 evaluation of a seat IMU and the ride safety, on
# comfort/seat (ComfortMetrics), comfort/safety (RideSafety), comfort/metrics and /diagnostics.
/**/comfort_eval:
  ros__parameters:
    imu_topic: vehicle/seat/imu  # any sensor_msgs/Imu seat topic (simulation, vehicle, bag)
    axes: z                  # z (W_k), or several, e.g. xyz: the vibration total value
    weighting: ""            # single axis: "" = W_k for z, W_d for x/y; or Wk, Wd, We, Wf
    axis_factors: [1.4, 1.4, 1.0]  # k_x, k_y, k_z of several axes (seated, ISO 2631-1)
    sample_rate_hz: 0.0      # Hz, 0 = from the stamps (their grid over a window, re-estimated on change)
    rate_window: 200         # stamp steps of the rate estimate (and samples whose gravity finds the vertical)
    vertical: auto           # auto: the record's gravity is the vertical (a y-up or tilted IMU is rotated);
                             # or x, y, z, -x, -y, -z, orientation, mounting
    units: m/s2              # or g (converted with 9.80665)
    mounting_rpy: [0.0, 0.0, 0.0]  # rad, roll pitch yaw of the IMU frame in the seat frame
    use_orientation: false   # level with the IMU's own orientation instead
    reliability: auto        # auto (as the publishers offer), reliable or best_effort
    max_abs_acceleration: 10000.0  # m/s^2: samples beyond are counted and skipped
    axles_topic: vehicle/axles
    static_load_topic: vehicle/static_tire_load
    front_static_load: 0.0   # N, 0 = from static_load_topic
    rear_static_load: 0.0    # N
    publish_period_s: 1.0    # s of data time between metrics messages
    allowable_travel_m: 0.03 # m, 3 sigma deflection limit
    warn_aw: 0.8             # m/s^2: WARN from "uncomfortable" (ISO 2631-1 Annex C)
    error_aw: 1.25           # m/s^2: ERROR from "very uncomfortable"
    lift_off_error_fraction: 0.01   # ERROR when a wheel is off the ground this often (any: WARN)
    restart_threshold_s: 1.0 # s, stamps going back further start a new evaluation
    gap_factor: 1.5          # missing grid slots spanning over 1.5 periods are a gap (one sample)
