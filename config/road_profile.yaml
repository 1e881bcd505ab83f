# road_profile_node: the road under the front wheel on road/profile (nav_msgs/Path).
# Keyed /**/road_profile: the file applies in any namespace (-r __ns:=/car1); topic names are
# relative, so a namespace moves the whole vehicle.
/**/road_profile:
  ros__parameters:
    source: iso              # "iso" (synthetic ISO 8608) or "file" (measured profile)
    road_class: C            # ISO 8608 class A-H (source iso)
    gd_n0: 0.0               # m^3, explicit G_d(n0); > 0 overrides road_class
    w: 2.0                   # waviness (source iso)
    seed: 0                  # random seed of the synthetic road
    file: ""                 # profile file (source file); "" = the shipped measured road
    speed_kmh: 30.0          # km/h, driving speed
    sample_rate_hz: 200.0    # Hz, road samples per second of ride (= the vehicle's output rate)
    block_size: 50           # samples per road/profile message
    length_m: 0.0            # m, 0 = endless (iso) or the whole file
    mode: fast               # "fast" (as fast as the graph consumes it) or "realtime"
    rate_factor: 1.0         # realtime mode: ride seconds per wall second
    # fast mode: the consumers' ~/progress topics (std_msgs/Header) the road stays ahead of
    pace_topics: [halfcar_model/progress, comfort_eval/progress, bag_recorder/progress]
    max_lead_s: 2.0          # s, fast mode: ride time published ahead of the slowest consumer
    max_lead_samples: 1000   # fast mode: and at most this many samples
    report_timeout_s: 30.0   # s, fast mode: a consumer there at the start, silent this long after the first block, stops holding the road
    liveliness_timeout_s: 3.0  # s, fast mode: a consumer that reported, then sends nothing this long (killed), stops holding it
    wait_for_subscribers: 1  # publish once this many subscribers are on road/profile (vehicle, recorder)
    wait_for_reporters: 0    # and once the pace_topics have this many publishers (vehicle, comfort, recorder)
    publish_clock: true      # /clock with the ride time
    frame_id: road
