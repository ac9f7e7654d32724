# The paper's mission (section IV.3): climb along waypoints with the variable-range
# switch, circular loiter at constant altitude, approach to the origin.
# Start state [x, y, z, psi, gamma] = [0, 0, 0, 0, 0]; 3D model.
name: paper_mission
legs:
  - type: waypoints
    waypoints: [[1000, 0, 0], [1000, 1000, 1000]]
    acceptance_radius: 50
    switching: variable_range
  - type: loiter
    pattern: circle
    center: [0, 0]
    radius: 1000
    altitude: 1000
    direction: ccw
    duration: 120
  - type: waypoints
    waypoints: [[0, 0, 0]]
    acceptance_radius: 50
