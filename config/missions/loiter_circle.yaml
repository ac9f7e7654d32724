# Paper scenario 1 (section III.2): circular loiter R = 1000 m about the origin,
# aircraft starting at [0, 0, 0] (planar model). entry: paper reproduces the paper's
# fixed phase; remove it to use the Dubins entry rule.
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
