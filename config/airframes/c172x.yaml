# Cessna 172 (JSBSim's c172x model) behind the inner loop of sim_node/jsbsim_plant.py.
# The guidance section is what the guidance core agrees on with the plant (the guidance
# node's and the tools' `aircraft` option read it); docs/PLANT.md says how each number
# was measured and how to add an airframe.
name: c172x
description: Cessna 172, 160 hp piston, about 50 m/s cruise
guidance:
  cruise_speed: 50.0          # m/s true airspeed, held by the autothrottle
  bank_max_deg: 45.0          # a level turn it holds at cruise_speed (R_min 255 m)
  gamma_max_deg: 5.0          # flight-path-angle bound (needs ~95 % throttle at 5 deg)
  gamma_rate_max_deg: 6.0     # deg/s, about 0.5 g of pull at 50 m/s
  roll_time_constant: 0.99    # s, bank command -> turn rate as flown (docs/PLANT.md)
  bank_rate_max_deg: 60.0     # deg/s, bank command rate limit (full aileron rolls 90 deg/s)
  turn_rate_factor: 0.98      # steady turn rate / (g tan(bank) / V), measured (docs/PLANT.md)
  turn_h_factor: 0.3          # h >= 0.3 / omega_max = 1.6 s (0.5: 2.6 s, slow roll-outs)
  join_radius_factor: 1.0     # loiter join at R_min, planned from the led pose (tau ahead):
  join_lead_factor: 1.0       #   capture from the centre 27.3 -> 24.2 s (docs/GUIDANCE.md)
  wind_filter_time: 0.05      # s, the drift the prediction uses follows gusts (2 s: 3 m XT in
                              #   turbulence; 0.2 s: 0.469 m, 0.05 s: 0.458 m, 7 seeds, GUIDANCE.md)
  gamma_filter_factor: 0.0    # the state filter takes the measured gamma (1: the filtered one
                              #   led the pitch loop's, loiter XT 0.30 m; 0: 0.18 m)
  altitude_h: 0.4             # s, the altitude channel's prediction interval (its pitch loop
                              #   follows gamma in ~0.5 s; at the loiter h of 2 s the altitude
                              #   loop swung at 3 s with it: loiter XT 0.18 m, 0.4 s: 0.065 m)
  loiter_trim_time: 20.0      # s, loiter cross-track integral (core/loiter_trim.py); with
  loiter_trim_gain: 3.0       #   its proportional share, turbulence XT 0.89 -> 0.43 m (4 seeds)
  loiter_lead_factor: 1.5     # the law's lead on the pattern (core/pattern_lead.py): the trim
                              #   share's 4-5 s swing (GUIDANCE.md, c172trim16)
  loiter_trim_limit: 10.0     # m: with 15 (the f16's) the arrival from outside swings one more
                              #   bank reversal > 20 deg (loiter_outside 5 -> 4, L1 4; GUIDANCE.md)
  bank_measurement_time: 1.0  # s, bank estimate pulled towards the odometry's roll: route
                              #   overshoot 4.50 -> 0.19 m, straight bank RMS 0.28 -> 0.14 deg
                              #   (GUIDANCE.md "Measured bank")
  trim_altitude: 1000.0       # m above sea level at ENU z = 0
  origin: {lat_deg: 37.6189, lon_deg: -122.3750}
jsbsim:
  model: c172x                # aircraft/c172x/c172x.xml in the JSBSim data root
  rate_hz: 120.0              # lowest inner-loop rate (whole frames per guidance step)
  piston: true                # set mixture and magnetos at start-up
  gains:
    k_phi: 3.0                # aileron per rad of bank error
    ki_phi: 0.8               # aileron per rad s (0.1 before: a 30 s trim, docs/PLANT.md)
    roll_integral_max: 0.2    # aileron the roll integral adds at most (PX4's FW_RR_IMAX)
    roll_integral_lead: 0.6   # s, tau_i: a roll-in does not wind the integral up (without it
                              #   a 45 deg right turn was held 1.4 deg beyond for 10 s)
    k_p: 0.6                  # aileron per rad/s of roll rate
    k_beta: -4.0              # rudder per rad of sideslip
    k_r: -0.5                 # rudder per rad/s of yaw rate off the coordinated one
    k_gamma: 2.0              # 1/s, flight-path-angle error -> gamma rate
    k_q: 4.0                  # elevator per rad/s of pitch-rate error
    ki_q: 2.0                 # elevator per rad
    k_ff: 0.0                 # elevator per rad/s of pitch-rate demand
    q_max: 0.3                # rad/s, pitch-rate demand bound
    k_v: 0.05                 # throttle per m/s of airspeed error
    ki_v: 0.01                # throttle per m
    k_climb: 2.5              # throttle per unit sin(gamma_c)
    k_turn: 0.08              # throttle per unit (1/cos(phi) - 1)
