# Paper scenario 1 (section III.2): circular loiter R = 1000 m about the origin,
# aircraft starting at [0, 0, 0] (planar model). entry: paper reproduces the paper's
# fixed phase and time-parameterised reference (phase: time) with the paper's h = 0.5 s;
# remove those three lines to fly our defaults (Dubins entry, path phase, loiter_h).
name: loiter_circle
legs:
  - type: loiter
    pattern: circle
    center: [0, 0]
    radius: 1000
    altitude: 0
    direction: ccw
    duration: 120
    entry: paper
    phase: time
    h: 0.5
