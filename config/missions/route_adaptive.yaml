# Beyond the paper (issue 8): a waypoint route flown along the continuous route
# reference (reference: route) with the adaptive prediction interval. Straight legs are
# joined by tangent fillets of radius 1.1 R_min; the 400 m climb between the second and
# third waypoints needs more horizontal distance than the leg has at the route's climb
# limit (0.8 gamma_max), so the route inserts a helical climb; the last legs descend.
# Start state [x, y, z, psi, gamma] = [0, 0, 0, 0, 0]; 3D model. The adaptive-step
# parameters come from the guidance configuration (see docs/TUNING.md: the paper's
# alpha = 0.01 without a step limit drives h to its bounds on routes).
name: route_adaptive
legs:
  - type: waypoints
    waypoints: [[2000, 0, 100], [2500, 2000, 200], [500, 2500, 600], [-1000, 500, 400],
                [0, -1500, 100]]
    acceptance_radius: 50
    switching: variable_range
    reference: route
    adaptive: true
