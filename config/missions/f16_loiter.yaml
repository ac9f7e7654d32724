# A loiter sized for the f16 on the JSBSim plant (150 m/s, bank 70 deg, R_min 835 m): a
# 2 km circle for 120 s. Fly it:
#   liepc-bringup --plant jsbsim --aircraft f16 --mission config/missions/f16_loiter.yaml --lockstep
name: f16 loiter
legs:
  - type: loiter
    pattern: circle
    center: [0, 0]
    radius: 2000
    altitude: 0
    duration: 120
