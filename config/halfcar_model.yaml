# halfcar_model_node (the vehicle itself is config/emorv.yaml: pass both files).
/**/halfcar_model:
  ros__parameters:
    road_topic: road/profile
    frame_id: seat           # frame of vehicle/seat/imu
    frame_prefix: ""         # prefix of every TF and IMU frame, e.g. car1/ for several vehicles
    state_rate_hz: 50.0      # Hz of ride time: vehicle/state and /tf (also at the end of every block)
    publish_tf: true         # base_link, seat, wheels, front_axle, rear_axle under road on /tf, /tf_static
    publish_body_imus: true  # vehicle/body/front/imu, vehicle/body/rear/imu
    publish_wheel_imus: true # vehicle/wheel/front/imu, vehicle/wheel/rear/imu (hub accelerometers)
    wait_for_subscribers: 0  # hold the ride until the seat IMU and axles have this many subscribers
    wait_for_body_subscribers: 0   # and each body and hub IMU this many (published only while someone listens)
    body_height_m: 0.55      # m, TF: body CG above the road at rest
    seat_height_m: 0.35      # m, TF: seat above the body CG
    wheel_radius_m: 0.28     # m, TF: wheel centre above the road
