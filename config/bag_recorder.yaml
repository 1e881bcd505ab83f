# bag_recorder_node: the suite's topics to a rosbag2-compatible MCAP bag.
/**/bag_recorder:
  ros__parameters:
    output: ""               # bag directory to create; "" = bags/<UTC timestamp>
    topic_prefixes: [road/, vehicle/, comfort/, suspension_optimizer/, /clock, /tf, /tf_static, /diagnostics]
                             # relative ones in the recorder's namespace
    include_hidden_topics: false   # e.g. an action's _action/status (off, as ros2 bag record)
    max_bag_size: 0          # bytes, split size (0 = off)
    max_bag_duration: 0.0    # s, split duration (0 = off)
    compression: ""          # "" (off), zstd or lz4 chunk compression
    flush_period: 1.0        # s, bounds what a hard kill can lose
    queue_depth: 10000       # subscription depth (Fast DDS holds at most 5000 and refuses beyond)
    log_time: receive        # receive (rosbag2's), clock (latest /clock) or header (the stamp)
    # custom_data: [vehicle_id=car7]   # KEY=VALUE entries into metadata.yaml (fleet health reads vehicle_id)
    drain_limit: 500         # most messages taken per callback (fairness between topics)
    progress_period: 0.01    # s, throttle of the ~/progress reports the road node paces on
    progress_stale_s: 2.0    # s, a stream silent this long no longer holds progress back
