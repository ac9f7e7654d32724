# Parameters of guidance_node (docs/NODES.md lists every one with its range).
#   guidance_node --ros-args --params-file config/guidance.yaml
# "/**" applies to the node in any namespace. Angles in degrees, everything else SI.
/**:
  ros__parameters:
    model: 3d                    # planar | 3d
    controller: liepc            # liepc | l1 | npfg
    speed: 150.0                 # m/s
    bank_max_deg: 80.0
    gamma_max_deg: 5.0
    gamma_rate_max_deg: 30.0
    h: 0.5                       # initial prediction interval of waypoint legs, s
    loiter_h: 1.75               # ... of loiter legs, s (0 = h); a leg's own h wins
    adaptive: false              # default for legs that do not say adaptive: true/false
    alpha_initial: 0.01
    alpha_final: 0.0001
    adaptive_switch_time: 20.0   # s
    h_min: 0.05                  # s
    h_max: 2.0                   # s
    adaptive_max_change: 0.0     # s per update, 0 = unlimited
    # Q/R weights: leave unset for the paper's (planar eq. 30, 3D eq. 51/59). Example (3D):
    # q_coeff: [1.0, 1.0, 1.0, 1.0, 1.0]
    # q_h_power: [0.0, 0.0, 0.0, 2.0, 2.0]
    # q_error_power: [0.0, 0.0, 1.0, 0.0, 0.0]
    # r_diag: [1.0, 1.0]
    acceptance_radius: 50.0      # m, for waypoint legs that do not give one
    approach_course: true        # switch distance from the course flown (false = paper's)
    wind_estimation: true        # wind from the odometry twist, in model and reference
    aircraft: ""                 # airframe file (config/airframes: c172x, f16, slow25): its V,
                                 # bounds, lag and flyable defaults replace those below
    l1_period: 6.0               # s, controller: l1 only (PX4's 20 s suits slow aircraft)
    l1_damping: 0.75
    l1_switching: px4            # px4 | arduplane | mission (controller: l1)
    l1_wp_radius: 0.0            # m, ArduPlane WP_RADIUS for arduplane (0 = L1 distance)
    l1_period_lb: true           # L1 period >= NPFG's roll-lag bound for bank_lag
    npfg_period: 10.0            # s, controller: npfg (PX4 NPFG_PERIOD)
    npfg_damping: 0.7            # NPFG_DAMPING
    npfg_lb_period: true         # NPFG_LB_PERIOD
    npfg_ub_period: true         # NPFG_UB_PERIOD
    npfg_roll_tc: 0.5            # s, NPFG_ROLL_TC (set to the airframe's bank lag)
    npfg_sw_dst_mlt: 0.32        # NPFG_SW_DST_MLT
    npfg_period_sf: 1.5          # NPFG_PERIOD_SF
    bank_lag: 0.0                # s, the airframe's bank time constant (sim_node bank_tau)
    # Flyable extras of the predictive law (issue 13, docs/GUIDANCE.md "Flyable commands");
    # an `aircraft` file sets bank_rate_max_deg (and h factors it gives) itself.
    flyable: true                # false = the paper's law (the extras below are ignored)
    carrot_gain: 0.5             # waypoint legs: carrot step gain (<= 1 chatter-free, < 2)
    carrot_damping: 2.0          # ... and cross-track damping ratio bound (0 = off)
    carrot_h_factor: 2.0         # ... away from turns the law predicts over 2x the leg's h
    lag_lead: true               # roll lag (bank_lag) in the prediction
    lag_h_factor: 2.0            # h >= lag_h_factor * bank_lag
    turn_h_factor: 0.5           # h >= turn_h_factor / (g tan(bank_max) / V)
    bank_rate_max_deg: 0.0       # deg/s bank command rate limit (0 = none)
    command_lag: 0.15            # s, bank_lag 0: virtual roll lag (tan(bank)) of the command (0 = none)
    command_rate_max_deg: 458.366236  # deg/s (8 rad/s), with command_lag: rate limit of the bank sent
    lag_rate_factor: 3.0         # bank_lag > 0, bank_rate_max_deg 0: rate limit factor * bank_max / bank_lag
    filter_time: 1.0             # s, odometry complementary filter (0 = raw)
    gamma_filter_factor: 1.0     # its flight-path-angle time constant / filter_time (0 = measured)
    altitude_h: 0.0              # s, the altitude channel's own prediction interval (0 = h)
    loiter_trim_time: 0.0        # s, loiter cross-track trim's integral time (0 = none)
    loiter_trim_gain: 0.0        # its proportional share (m per m)
    loiter_trim_limit: 15.0      # m, its largest shift (unless its integral is larger)
    bank_trim_time: 0.0          # s, loiter bank trim's time constant (0 = none)
    loiter_lead_factor: 1.0      # the law's lag lead on a loiter's pattern, in its own (1 = same)
    feedforward: true            # cost on u - u_ff instead of u
    climb_fraction: 0.9          # steady climb at this fraction of gamma_max (0 = off)
    join_radius_factor: 1.1      # loiter entry: Dubins join at this many R_min
    join_lead_factor: 0.0        # loiter join planned this many bank_lag ahead (0 = from the pose)
    join_drift_share: 0.0        # loiter join: arrival drift |dkappa| V^2 T^2 / this (0 = planner's)
    turn_planning: true          # fly-over where fly-by cannot be flown, Dubins turn-arounds
    max_fly_by_turn_deg: 120.0   # larger course changes are flown over (turn_planning)
    ramp_lag_factor: 4.0         # pattern junctions and route fillets as curvature ramps over this many bank_lag
    lag_radius_factor: 1.2       # route legs with a bank_lag: fillet radius in ground turn radii (0 = 1.1)
    bank_measurement_time: -1.0  # s, bank estimate pulled towards the odometry's roll (0 = replaced, -1 = not read)
    online_lag: false            # roll time constant estimated online (prior: bank_lag)
    level_time: 2.0              # s, hold/safe command return to level flight
    control_mode: odom           # odom (one command per odometry) | timer (at control_rate)
    control_rate: 50.0           # Hz; dt given to the controller
    stale_odometry_timeout: 0.5  # s (wall clock) without valid odometry -> safe command
    safe_command_rate: 10.0      # Hz
    time_reset_threshold: 1.0    # s; a larger backwards stamp jump is a new time base
    odom_frame: map
    odom_qos: sensor_data        # best effort: matches MAVROS and any publisher; reliable for lockstep
    # origin: [47.397742, 8.545594, 488.0]   # geodetic origin of map (lat, lon, alt AMSL);
                                             # unset = each mission's own origin
    # Odometry integrity gate (docs/RELIABILITY.md, "Odometry integrity").
    odom_max_age: 0.0            # s, drop backlog older than this (source timestamp; needs
                                 # synchronised clocks; not for lockstep; 0 = off)
    odom_plausibility: true      # position/turn/climb/velocity vs the last accepted sample
    odom_max_wind: 50.0          # m/s added to 1.5 V
    odom_position_margin: 10.0   # m, noise allowance
    odom_angle_margin_deg: 10.0  # deg, noise allowance on psi and gamma
    odom_velocity_tolerance: 20.0  # m/s
    odom_max_step: 0.5           # s; a stamp further ahead is a new time base
    odom_reset_confirmations: 3  # agreeing samples that make a new time base ...
    odom_reset_quiet: 0.5        # ... after this long (wall s) without the followed stream
    resume_file: auto            # accepted mission + progress: auto = $LIEPC_STATE_DIR or
                                 # ~/.ros/liepc_guidance/<ns.node>.json; "" = off
    resume_from_status_history: false  # true: resume hints from a relaying ground station
    idle_hold: true              # no mission, aircraft flying: loiter about it
    hold_radius: 0.0             # m, 0 = 2 R_min
    mission_wind: 0.0            # m/s: loiter radii checked against this wind (the forecast)
    # Geofence (off by default): radius about home and/or polygon, altitude band.
    fence_home: [0.0, 0.0]
    fence_radius: 0.0            # m, 0 = off
    # fence_polygon: [x1, y1, x2, y2, x3, y3]
    fence_altitude_min: -1000000.0
    fence_altitude_max: 1000000.0
    fence_return_radius: 0.0     # m, return loiter radius (never below 2 R_min)
    fence_resume_delay: 2.0      # s inside again before the mission resumes
    # Limits on mission documents (anyone on the domain can publish on mission).
    max_mission_bytes: 262144
    max_mission_depth: 8
    max_mission_legs: 100
    max_mission_waypoints: 1000
