# Goals of liepc-bench: what each LiePC controller must achieve, judged on the measured
# report (liepc_guidance/tools/bench/goals.py loads and evaluates this file).
#
# flights: for each controller in `controllers` (in this order), for each group, for each
#   scenario of the group that was flown by that controller, every check of the group.
#   A check's goal is "<scenario>: <goal>"; `value` and `target` name a quantity of the
#   flight's quality entry (a dotted path: loiter.xt_rms_m, waypoints_reached, ...; also
#   bound_ratio = the flight's ratio to the scenario's physical bound) or, for `target`,
#   a number or {controller: KEY, value: PATH} (the same scenario flown by another
#   controller). `requires: loiter`: the group is judged only where the flight has a loiter
#   section. `optional: true`: the check is left out when its value or target is missing
#   (otherwise a missing value is reported as not measured). `{target:.1f}` in a goal is
#   replaced by the target.
# compute: checks on the compute section (value: a dotted path into it).
# sense: "<=" (value must not exceed the target) or ">=".
flights:
  controllers: [liepc_best, liepc_route, liepc_paper]
  groups:
    - scenarios: [loiter_paper]
      requires: loiter
      checks:
        - {goal: "XT < 20 m within 1.1x Dubins bound", value: bound_ratio, target: 1.1,
           sense: "<=", unit: x bound}
        - {goal: XT RMS after capture, value: loiter.xt_rms_m, target: 0.5, sense: "<=",
           unit: m}
        - {goal: point error after capture (max), value: loiter.point_error_max_m,
           target: 2.0, sense: "<=", unit: m}
    # every route, calm and disturbed
    - scenarios: [waypoint_single, waypoints_three, route_sharp, waypoints_three_wind,
                  route_sharp_wind]
      checks:
        - {goal: waypoints reached, value: waypoints_reached, target: waypoints_total,
           sense: ">=", unit: wp}
        - {goal: turn overshoot, value: overshoot_max_m, target: 5.0, sense: "<=", unit: m,
           optional: true}
        - {goal: "overshoot below L1's ({target:.1f} m)", value: overshoot_max_m,
           target: {controller: l1, value: overshoot_max_m}, sense: "<=", unit: m,
           optional: true}
    - scenarios: [climb_3d]
      checks:
        - {goal: finish within 1.2x climb bound, value: bound_ratio, target: 1.2,
           sense: "<=", unit: x bound}
        - {goal: bound violations, value: violations, target: 0.0, sense: "<=",
           unit: updates}
    - scenarios: [loiter_paper_wind, loiter_outside_wind]
      requires: loiter
      checks:
        - {goal: XT RMS after capture, value: loiter.xt_rms_m, target: 3.0, sense: "<=",
           unit: m}
compute:
  - {goal: 3D controller step, controller: liepc, value: steps.liepc_3d.median_us,
     target: 25.0, sense: "<=", unit: us}
  - {goal: 3D adaptive controller step, controller: liepc,
     value: steps.liepc_3d_adaptive.median_us, target: 75.0, sense: "<=", unit: us}
