# Ride safety of both axles, as comfort_eval evaluates it from /vehicle/axles.

# stamp: the last evaluated sample; frame_id: the vehicle's frame.
std_msgs/Header header
# Front axle.
AxleSafety front
# Rear axle.
AxleSafety rear
# Allowable dynamic suspension travel, each direction (m).
float64 allowable_travel_m
# Vehicle model that produced the samples: "linear" or "nonlinear".
string model
