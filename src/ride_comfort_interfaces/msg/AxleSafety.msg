# Ride safety of one axle (both wheels together) over the evaluated ride: dynamic tyre load
# and suspension travel. SI units; a value that cannot be computed yet is NaN.

# Static vertical tyre load of the axle (N).
float64 static_load_n
# RMS of the relative dynamic tyre load RDL = dynamic load / static load (-).
float64 rdl_rms
# Largest |RDL| (-).
float64 rdl_max_abs
# Smallest RDL (-); -1 or below means the tyre left the road.
float64 rdl_min
# Fraction of samples with RDL <= -1, i.e. zero tyre load (-).
float64 lift_off_fraction
# Separate lift-off episodes: runs of samples with RDL <= -1 (-).
uint32 lift_off_events
# Smallest total tyre load, static + dynamic (N); 0 in lift-off (a tyre cannot pull).
float64 min_tire_load_n
# RMS of the dynamic suspension deflection, body point minus unsprung mass (m).
float64 deflection_rms
# Three times deflection_rms (m): the design value compared with the allowable travel.
float64 deflection_3sigma
# Largest |dynamic suspension deflection| (m).
float64 deflection_max_abs
# deflection_3sigma / allowable travel (-); above 1 the design uses more than its travel.
float64 deflection_utilization
# True if deflection_3sigma <= allowable travel.
bool within_travel
# Fraction of samples with the suspension on a bump or rebound stop (-; 0 in the linear model).
float64 bump_stop_fraction
# Largest force of the bump or rebound stop (N; 0 in the linear model).
float64 max_stop_force_n
# Samples evaluated (-).
uint64 samples
