# General Dynamics F-16 (JSBSim's f16 model) behind the inner loop of
# sim_node/jsbsim_plant.py. docs/PLANT.md says how each number was measured.
name: f16
description: F-16, afterburning turbofan, 150 m/s here
guidance:
  cruise_speed: 150.0         # m/s true airspeed, held by the autothrottle
  bank_max_deg: 70.0          # holds 70 deg at 150 m/s (80 deg needs 5.8 g; the elevator saturates)
  gamma_max_deg: 5.0          # flight-path-angle bound
  gamma_rate_max_deg: 10.0    # deg/s, about 2.7 g of pull at 150 m/s
  roll_time_constant: 1.8     # s, the design lag bank command -> turn rate: 1.97 fitted to
                              #   flights on the old roll loop; the roll13 loop's lag measures
                              #   the same (turn-rate t63 1.72 -> 1.74 s), 1.8 tuned on its
                              #   loiters: goals 33 -> 36 of 40 (docs/PLANT.md, f16tune13)
  bank_rate_max_deg: 25.0     # deg/s: faster rolls at high bank lose the flight path (docs/PLANT.md)
  turn_rate_factor: 0.845     # steady turn rate / (g tan(bank) / V), measured (docs/PLANT.md;
                              #   0.844 on the roll13 loop, 0.845 before)
  join_radius_factor: 1.0     # loiter join at R_min: capture 47.0 -> 44.4 s with k_n (docs/PLANT.md)
  join_lead_factor: 1.0       # planned from the led pose: 44.4 -> 41.7 s, with the trim (docs/GUIDANCE.md)
  join_drift_share: 1.75      # its roll-ups onto the circle drift 2.4-4.9x the default /6: heading
                              #   away 60.26 -> 45.76 s; 500 m out against the circle 51.0 ->
                              #   70.3 s (docs/GUIDANCE.md, "f16left12")
  loiter_trim_time: 20.0      # s, loiter cross-track trim (core/loiter_trim.py): with the led
  loiter_trim_gain: 3.0       #   join XT after capture 3.11 -> 2.50 m, 2nd half 1.51 -> 0.33 m
  bank_trim_time: 5.0         # s, loiter bank trim (core/bank_trim.py): the right circles flew
                              #   1.3 deg short; XT after capture 5.94 -> 4.17 m (GUIDANCE.md);
                              #   with the roll13 roll loop 2.71 -> 2.64 m (docs/PLANT.md)
  # bank_measurement_time not set (the commands' roll model alone): with the odometry's roll
  # (1.0 s) the loiter captures gain 0.2-0.7 s, but f16_loiter_away's XT after capture goes
  # 2.76 -> 3.91 m, beyond its 3 m goal (docs/GUIDANCE.md "Measured bank")
  lag_h_factor: 2.5           # h >= 2.5 tau = 4.5 s (2.0: the loiter oscillates, docs/PLANT.md)
  carrot_line_damping: 1.0    # heading along a leg, a carrot at damping 1, not the turns' 2: from
                              #   199 m beside the leg XT < 20 m at 18.8 s, not 36.2 s (JSBSim;
                              #   docs/GUIDANCE.md "Capturing a straight leg")
  trim_altitude: 3000.0       # m above sea level at ENU z = 0
  origin: {lat_deg: 37.6189, lon_deg: -122.3750}
jsbsim:
  model: f16                  # aircraft/f16/f16.xml in the JSBSim data root
  rate_hz: 120.0
  piston: false
  gains:
    k_phi: 1.0
    ki_phi: 2.0               # aileron per rad s (0.8 before bankcw15; 0.1: a ~10 s trim,
                              #   docs/PLANT.md "The f16's right roll-in to its bound")
    roll_integral_max: 0.15   # aileron (PX4's FW_RR_IMAX): a 70 deg right turn needs 0.12;
                              #   with 0.2 (and ki_phi 0.8) its right roll-in wound the
                              #   integral up and held 70 deg 1.3 deg beyond for 4.4 s
    roll_integral_lead: 0.7   # s: integrates e_phi - 0.7 phi_dot, so a bank step's rise does
                              #   not wind it up (0.6: 1.1 deg overshoot, 0.8: t90 1.48 s)
    k_p: 0.3
    k_beta: 0.0
    k_r: 0.0
    k_gamma: 2.0
    k_q: 6.0
    ki_q: 1.0
    k_ff: 1.5
    q_max: 0.6
    k_v: 0.05
    ki_v: 0.01
    k_climb: 0.6
    k_turn: 0.05
    k_n: 0.2                  # load-factor feed-forward, rad/g (docs/PLANT.md)
