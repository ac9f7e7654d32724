# A 4-waypoint route sized for the c172x on the JSBSim plant (50 m/s, R_min 255 m): a
# 2 km square with a 50 m climb on the second side. Fly it:
#   liepc-bringup --plant jsbsim --aircraft c172x --mission config/missions/c172x_route.yaml --lockstep
name: c172x route
legs:
  - type: waypoints
    waypoints: [[2000, 0, 0], [2000, 2000, 50], [0, 2000, 50], [0, 0, 0]]
