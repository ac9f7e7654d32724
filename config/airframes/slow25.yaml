# A slow 25 m/s aircraft (a small electric UAV class), kinematic only: no jsbsim section, so
# only the kinematic plant flies it (with its V, bounds and roll lag as a first-order lag).
# The benchmark's slow-aircraft scenarios use it; docs/PLANT.md describes the fields.
name: slow25
description: 25 m/s kinematic-only airframe (no JSBSim model)
guidance:
  cruise_speed: 25.0          # m/s true airspeed
  bank_max_deg: 45.0          # R_min 64 m
  gamma_max_deg: 5.0          # flight-path-angle bound
  gamma_rate_max_deg: 10.0    # deg/s
  roll_time_constant: 0.5     # s, first-order bank lag of the kinematic stand-in
  bank_rate_max_deg: 60.0     # deg/s, bank command rate limit
  trim_altitude: 0.0          # m above sea level at ENU z = 0
  origin: {lat_deg: 37.6189, lon_deg: -122.3750}
