# One suspension design (axle values: both wheels of an axle together) and how it rates on
# the half car for the goal's road and speed.

# Front suspension stiffness (N/m).
float64 front_suspension_stiffness
# Rear suspension stiffness (N/m).
float64 rear_suspension_stiffness
# Front suspension damping (N s/m).
float64 front_suspension_damping
# Rear suspension damping (N s/m).
float64 rear_suspension_damping
# Weighted comfort/safety objective of the optimiser (-; lower is better).
float64 objective
# True if the design meets every constraint (travel, dynamic tyre load).
bool feasible
# Frequency-weighted RMS seat acceleration (m/s^2).
float64 seat_aw
# RMS relative dynamic tyre load of the front axle (-).
float64 front_rdl_rms
# RMS relative dynamic tyre load of the rear axle (-).
float64 rear_rdl_rms
# RMS dynamic suspension deflection of the front axle (m).
float64 front_deflection_rms
# RMS dynamic suspension deflection of the rear axle (m).
float64 rear_deflection_rms
