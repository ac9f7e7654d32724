# Parameters of mavlink_bridge (docs/MAVLINK.md: ArduPlane / PX4 SITL step by step;
# docs/NODES.md lists every parameter with its range).
#   mavlink_bridge --ros-args --params-file config/mavlink_bridge.yaml
/**:
  ros__parameters:
    connection: "udpin:127.0.0.1:14550"  # pymavlink string: udpin:0.0.0.0:14550 for a radio/
                                         # another host, tcp:127.0.0.1:5760, /dev/ttyACM0,57600
    system_id: 1                 # ours (same vehicle, another component)
    component_id: 191            # MAV_COMP_ID_ONBOARD_COMPUTER
    target_system: 1             # the autopilot
    target_component: 1
    setpoint_rate: 20.0          # Hz, SET_ATTITUDE_TARGET (>= 10; PX4 needs > 2)
    heartbeat_rate: 1.0          # Hz
    telemetry_rate: 25.0         # Hz asked for ATTITUDE, position, VFR_HUD (0 = don't ask)
    link_timeout: 3.0            # s without the autopilot's HEARTBEAT = link lost
    cmd_timeout: 0.5             # s without cmd = guidance silent: setpoints stop
    # origin: [47.397742, 8.545594, 488.0]   # lat, lon, alt AMSL; unset = mission/active's
                                             # origin, else the autopilot's HOME_POSITION
    position_source: global      # global (GLOBAL_POSITION_INT) | local (LOCAL_POSITION_NED)
    trim_pitch_deg: 2.0          # pitch at level cruise
    gamma_max_deg: 15.0
    pitch_max_deg: 25.0
    thrust_mode: autopilot       # autopilot (ArduPlane TECS) | airspeed (required for PX4)
    airspeed: 20.0               # m/s held by thrust_mode airspeed (= guidance speed)
    trim_thrust: 0.5
    thrust_per_airspeed: 0.05
    thrust_per_gamma: 1.0
    frame_id: map
    child_frame_id: base_link
