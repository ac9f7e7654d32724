# guidance_node parameters tuned by liepc-tune (3d model)
#   guidance_node --ros-args --params-file config/guidance_routes.yaml
# made with: liepc-tune --adaptive off --params h,c_psi,r_bank,c_gamma --scenarios route_adaptive,route_sharp_route
#     --holdout climb_3d_route,paper_mission_route,route_adaptive_wind,route_sharp_route_wind
#     --budget 50 --samples 16 --landscape none --out tune_routes
# tuned on: route_adaptive, route_sharp_route; cost 0.744 (paper's parameters = 1)
# held out: climb_3d_route, paper_mission_route, route_adaptive_wind, route_sharp_route_wind; cost 0.607
# cost weights: {'time': 1.0, 'cross_track': 1.0, 'effort': 0.0, 'activity': 0.25}; adaptive: off
/**:
  ros__parameters:
    model: 3d
    controller: liepc
    speed: 150.0
    bank_max_deg: 80.0
    gamma_max_deg: 5.0
    gamma_rate_max_deg: 30.0
    h: 0.92651
    adaptive: false
    alpha_initial: 0.01
    alpha_final: 0.0001
    adaptive_switch_time: 20.0
    h_min: 0.05
    h_max: 2.0
    adaptive_max_change: 0.0
    acceptance_radius: 50.0
    wind_estimation: true
    level_time: 2.0
    control_mode: odom
    control_rate: 50.0
    stale_odometry_timeout: 0.5
    safe_command_rate: 10.0
    time_reset_threshold: 1.0
    odom_frame: map
    resume_file: ''
    fence_home: [0.0, 0.0]
    fence_radius: 0.0
    fence_altitude_min: -1000000.0
    fence_altitude_max: 1000000.0
    fence_return_radius: 0.0
    fence_resume_delay: 2.0
    max_mission_bytes: 262144
    max_mission_depth: 8
    max_mission_legs: 100
    max_mission_waypoints: 1000
    q_coeff: [1.0, 1.0, 1.0, 0.001, 0.0590206]
    q_h_power: [0.0, 0.0, 0.0, 2.0, 2.0]
    q_error_power: [0.0, 0.0, 1.0, 0.0, 0.0]
    r_diag: [0.0452686, 1.0]
