# suspension_optimizer_node: the problem of ~/optimize (ride_comfort_interfaces/action/Optimize,
# and std_srvs/Trigger). The base vehicle comes from config/emorv.yaml (pass both files).
/**/suspension_optimizer:
  ros__parameters:
    speed_kmh: 30.0
    road_class: C
    road_gd_n0: 0.0          # m^3, > 0 overrides road_class
    road_w: 2.0
    alpha: 0.652             # F = alpha aw/aw0 + (1 - alpha)/2 (RDL_f/RDL_f0 + RDL_r/RDL_r0)
    grid: 12                 # grid points per design variable: grid^4 designs
    frequency_range_hz: [1.5, 2.0]
    damping_ratio_range: [0.2, 0.4]
    allowable_travel_m: 0.03
    max_rdl_3sigma: 1.0
    front_stiffness_bounds: [0.0, 0.0]   # N/m, [0, 0] = implied by the frequency range
    rear_stiffness_bounds: [0.0, 0.0]
    front_damping_bounds: [0.0, 0.0]     # N s/m, [0, 0] = implied by the damping-ratio range
    rear_damping_bounds: [0.0, 0.0]
    band_hz: [0.1, 80.0]
    lines: 256
    weighting: exact         # exact (W_k) or paper (basic method)
    apply_optimum: true      # a feasible optimum is set on target_node (the running vehicle)
    target_node: halfcar_model   # relative: the vehicle node of the optimiser's namespace
    sensitivity: false
    speed_sweep: false
