# A loiter sized for the c172x on the JSBSim plant (50 m/s, R_min 255 m): one circle of
# 600 m radius for 120 s. Fly it:
#   liepc-bringup --plant jsbsim --aircraft c172x --mission config/missions/c172x_loiter.yaml --lockstep
name: c172x loiter
legs:
  - type: loiter
    pattern: circle
    center: [0, 0]
    radius: 600
    altitude: 0
    duration: 120
