# A 4-waypoint route sized for the f16 on the JSBSim plant (150 m/s, R_min 835 m): a 6 km
# square with a 150 m climb on the second side. Fly it:
#   liepc-bringup --plant jsbsim --aircraft f16 --mission config/missions/f16_route.yaml --lockstep
name: f16 route
legs:
  - type: waypoints
    waypoints: [[6000, 0, 0], [6000, 6000, 150], [0, 6000, 150], [0, 0, 0]]
