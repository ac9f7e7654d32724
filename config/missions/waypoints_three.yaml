# Paper scenario 3 (section III.3-III.4): three-waypoint planar route. The paper does
# not print its coordinates; these are ours, with turns of about 90 and 120 degrees.
name: waypoints_three
legs:
  - type: waypoints
    waypoints: [[500, 1000, 0], [2500, 1000, 0], [3000, -1500, 0]]
    acceptance_radius: 50
    switching: variable_range
