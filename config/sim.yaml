# Parameters of sim_node (docs/NODES.md lists every one with its range).
#   sim_node --ros-args --params-file config/sim.yaml
/**:
  ros__parameters:
    initial_state: [0.0, 0.0, 0.0, 0.0, 0.0]   # x, y, z (m), psi, gamma (deg): the paper's start
    speed: 150.0                 # m/s
    bank_max_deg: 80.0
    gamma_max_deg: 5.0
    gamma_rate_max_deg: 30.0
    exact: false                 # small-angle kinematics, as in the paper
    bank_tau: 0.0                # s, 0 = bank applied instantly
    wind: [0.0, 0.0]             # m/s
    noise_position: 0.0          # m
    noise_angle_deg: 0.0         # deg
    noise_seed: 0
    rate: 50.0                   # Hz (sim time)
    sim_clock: true              # publish /clock; run every node with use_sim_time:=true
    realtime_factor: 1.0         # 0 = as fast as possible (lockstep only)
    lockstep: false
    lockstep_timeout: 1.0        # s (wall)
    command_timeout: 1.0         # s (wall or sim): failsafe wings level, gamma held (0 = off)
    frame_id: map
    child_frame_id: base_link
