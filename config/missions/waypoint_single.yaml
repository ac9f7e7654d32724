# Paper scenario 2 (section III.3): single waypoint (500, 1000), stop when e < 50 m.
name: waypoint_single
legs:
  - type: waypoints
    waypoints: [[500, 1000, 0]]
    acceptance_radius: 50
