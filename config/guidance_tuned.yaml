# guidance_node parameters tuned by liepc-tune (3d model)
#   guidance_node --ros-args --params-file config/guidance_tuned.yaml
# made with: liepc-tune --out tune_out   (the defaults: 80 evaluations, seed 0)
# tuned on: loiter_paper, waypoints_three, climb_3d, route_adaptive; cost 0.839 (paper's parameters = 1)
# held out: paper_mission, loiter_outside, racetrack, route_sharp_route, route_adaptive_wind, climb_3d_wind; cost 0.871
# cost weights: {'time': 1.0, 'cross_track': 1.0, 'effort': 0.0, 'activity': 0.25}; adaptive: mission
/**:
  ros__parameters:
    model: 3d
    controller: liepc
    speed: 150.0
    bank_max_deg: 80.0
    gamma_max_deg: 5.0
    gamma_rate_max_deg: 30.0
    h: 0.70939
    loiter_h: 1.75
    adaptive: false
    alpha_initial: 1.67988e-05
    alpha_final: 2.16489e-08
    adaptive_switch_time: 20.0
    h_min: 0.15842
    h_max: 1.208558
    adaptive_max_change: 0.000327804
    acceptance_radius: 50.0
    approach_course: true
    wind_estimation: true
    l1_period: 6.0
    l1_damping: 0.75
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
    q_coeff: [1.0, 1.0, 1.0, 10.0, 0.00610923]
    q_h_power: [0.0, 0.0, 0.0, 2.0, 2.0]
    q_error_power: [0.0, 0.0, 1.0, 0.0, 0.0]
    r_diag: [0.0356533, 1.0]
