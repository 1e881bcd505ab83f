# An example design study: `ridecomfort study config/study_example.yaml --out out/study`
# (a local Dask cluster; --scheduler tcp://HOST:8786 for an existing one, --scheduler none serially).
# Paths are relative to this file's directory. See docs/studies.md.
name: payload_and_seat
vehicles:
  - emorv.yaml                                  # the shipped vehicle as it is
  - base: emorv.yaml                            # and variants of it (a full factorial)
    label: emorv
    vary:
      body_mass: [380.0, 460.0, 540.0]          # kg: payload
      seat_stiffness: [20000.0, 30000.0, 40000.0]   # N/m: seat cushion options
roads:                                          # ISO 8608 classes or profile files
  - iso:B
  - iso:C
  - iso:D
  - ../src/road_profile/road_profile/data/measured_road_profile_1.txt
speeds_kmh: [10, 20, 30, 40]
designs: [reference, quarter_car, optimum, reoptimize]
method: frequency                               # or: time (then seeds: [0, 1, 2] and time: {fs_hz: 500})
optimizer:                                      # the design point and the optimiser's settings
  road: iso:C                                   # (any setting of `ridecomfort optimize`, by name)
  speed_kmh: 30
  alpha: 0.652
  grid: 8
