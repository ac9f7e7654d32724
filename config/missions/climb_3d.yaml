# Paper scenario 4 (section IV.2): 3D climb through (1000, 0, 0) to (1000, 1000, 1000);
# with |gamma| <= 5 deg the aircraft must spiral to gain 1000 m.
name: climb_3d
legs:
  - type: waypoints
    waypoints: [[1000, 0, 0], [1000, 1000, 1000]]
    acceptance_radius: 50
    switching: variable_range
