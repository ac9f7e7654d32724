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
#   `plant: jsbsim:c172x` judges the group on that plant's quality table (and its bounds,
#   the airframe's); default kinematic. `controllers: [...]` judges only those controllers
#   in the group (default: the list above).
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
        # The XT RMS from the capture instant (XT < 20 m) carries the last 20 m of the
        # arrival: bounds.capture_tail puts its floor at 0.85 m for this circle (the
        # tightest tangent arc), so the session-2 target of 0.5 m could not be met by any
        # arrival. Judged instead: the issue's steady error of an ideal circle and the
        # arrival against the baselines; the floor is reported as loiter.xt_rms_floor_m.
        - {goal: steady XT RMS (2nd half), value: loiter.xt_rms_second_half_m,
           target: 0.02, sense: "<=", unit: m}
        - {goal: "XT RMS after capture below NPFG's ({target:.2f} m)", value: loiter.xt_rms_m,
           target: {controller: npfg, value: loiter.xt_rms_m}, sense: "<=", unit: m}
        - {goal: "XT RMS after capture below L1's ({target:.2f} m)", value: loiter.xt_rms_m,
           target: {controller: l1, value: loiter.xt_rms_m}, sense: "<=", unit: m}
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
    # -- issue 13, turns in 5-20 m/s tail winds (docs/GUIDANCE.md "Turns in wind")
    - scenarios: [route_tailwind_5, route_tailwind, route_tailwind_20, hairpin_tailwind]
      controllers: [liepc_best, liepc_route]
      checks:
        - {goal: waypoints reached, value: waypoints_reached, target: waypoints_total,
           sense: ">=", unit: wp}
        - {goal: tail-wind turn overshoot, value: overshoot_max_m, target: 10.0, sense: "<=",
           unit: m}
        - {goal: "overshoot below NPFG's ({target:.1f} m)", value: overshoot_max_m,
           target: {controller: npfg, value: overshoot_max_m}, sense: "<=", unit: m}
        - {goal: "overshoot below L1's ({target:.1f} m)", value: overshoot_max_m,
           target: {controller: l1, value: overshoot_max_m}, sense: "<=", unit: m}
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
    # -- issue 13, bank-command rate where the aircraft has a real roll lag (the 0.5 s of
    #    the *_wind scenarios; docs/GUIDANCE.md "Bank-command rate with a real roll lag")
    - scenarios: [waypoints_three_wind, loiter_paper_wind, loiter_outside_wind,
                  route_sharp_wind, racetrack_wind, figure8_wind, racetrack_tight_lag]
      controllers: [liepc_best]
      checks:
        - {goal: "bank-rate RMS below NPFG's ({target:.1f} deg/s)",
           value: smoothness.bank_rate_rms_deg_s,
           target: {controller: npfg, value: smoothness.bank_rate_rms_deg_s}, sense: "<=",
           unit: deg/s}
        - {goal: "bank-rate RMS below L1's ({target:.1f} deg/s)",
           value: smoothness.bank_rate_rms_deg_s,
           target: {controller: l1, value: smoothness.bank_rate_rms_deg_s}, sense: "<=",
           unit: deg/s}
    # -- issue 13, per airframe on JSBSim (liepc-bench --plants jsbsim:c172x jsbsim:f16
    #    --scenarios c172x_loiter c172x_loiter_turb c172x_route c172x_straight c172x_climb
    #    f16_loiter f16_loiter_outside f16_loiter_away f16_route f16_climb
    #    c172x_loiter_cw f16_loiter_cw f16_loiter_outside_cw); each also against NPFG and
    #    L1 on the same plant. The *_cw loiters are the clockwise mirrors with their
    #    mirrors' goals (the stock f16 flies right turns differently).
    - scenarios: [c172x_loiter, c172x_loiter_cw]
      plant: jsbsim:c172x
      controllers: [liepc_best]
      requires: loiter
      checks:
        - {goal: "capture within 1.2x Dubins bound", value: bound_ratio, target: 1.2,
           sense: "<=", unit: x bound}
        - {goal: "capture no later than NPFG ({target:.1f} s)", value: loiter.capture_s,
           target: {controller: npfg, value: loiter.capture_s}, sense: "<=", unit: s,
           optional: true}
        - {goal: "capture no later than L1 ({target:.1f} s)", value: loiter.capture_s,
           target: {controller: l1, value: loiter.capture_s}, sense: "<=", unit: s,
           optional: true}
        - {goal: steady XT RMS (2nd half), value: loiter.xt_rms_second_half_m, target: 0.5,
           sense: "<=", unit: m}
        - {goal: "steady XT RMS below NPFG's ({target:.2f} m)",
           value: loiter.xt_rms_second_half_m,
           target: {controller: npfg, value: loiter.xt_rms_second_half_m}, sense: "<=",
           unit: m}
        - {goal: "steady XT RMS below L1's ({target:.2f} m)",
           value: loiter.xt_rms_second_half_m,
           target: {controller: l1, value: loiter.xt_rms_second_half_m}, sense: "<=",
           unit: m}
        - {goal: loiter altitude error after capture (max), value: loiter.altitude_error_max_m,
           target: 5.0, sense: "<=", unit: m}
    - scenarios: [c172x_loiter_turb]
      plant: jsbsim:c172x
      controllers: [liepc_best]
      requires: loiter
      checks:
        - {goal: steady XT RMS in moderate turbulence, value: loiter.xt_rms_second_half_m,
           target: 2.0, sense: "<=", unit: m}
        - {goal: "... below NPFG's ({target:.2f} m)", value: loiter.xt_rms_second_half_m,
           target: {controller: npfg, value: loiter.xt_rms_second_half_m}, sense: "<=",
           unit: m}
        - {goal: "... below L1's ({target:.2f} m)", value: loiter.xt_rms_second_half_m,
           target: {controller: l1, value: loiter.xt_rms_second_half_m}, sense: "<=",
           unit: m}
    - scenarios: [c172x_route]
      plant: jsbsim:c172x
      controllers: [liepc_best]
      checks:
        - {goal: waypoints reached, value: waypoints_reached, target: waypoints_total,
           sense: ">=", unit: wp}
        - {goal: 90 / 150 deg turn overshoot, value: overshoot_max_m, target: 10.0,
           sense: "<=", unit: m}
        - {goal: "overshoot below NPFG's ({target:.1f} m)", value: overshoot_max_m,
           target: {controller: npfg, value: overshoot_max_m}, sense: "<=", unit: m}
        - {goal: "overshoot below L1's ({target:.1f} m)", value: overshoot_max_m,
           target: {controller: l1, value: overshoot_max_m}, sense: "<=", unit: m}
    - scenarios: [c172x_route, c172x_straight]
      plant: jsbsim:c172x
      controllers: [liepc_best]
      checks:
        - {goal: straight-leg bank RMS, value: straight_bank_rms_deg, target: 2.0,
           sense: "<=", unit: deg}
        - {goal: "straight-leg bank RMS below NPFG's ({target:.2f} deg)",
           value: straight_bank_rms_deg,
           target: {controller: npfg, value: straight_bank_rms_deg}, sense: "<=", unit: deg}
        - {goal: "straight-leg bank RMS below L1's ({target:.2f} deg)",
           value: straight_bank_rms_deg,
           target: {controller: l1, value: straight_bank_rms_deg}, sense: "<=", unit: deg}
    - scenarios: [c172x_climb]
      plant: jsbsim:c172x
      controllers: [liepc_best]
      checks:
        - {goal: waypoints reached, value: waypoints_reached, target: waypoints_total,
           sense: ">=", unit: wp}
        - {goal: "airspeed drop in the climb (10 % of V)", value: airspeed_drop_mps,
           target: 5.0, sense: "<=", unit: m/s}
    - scenarios: [c172x_loiter, c172x_loiter_turb, c172x_route, c172x_straight, c172x_climb,
                  c172x_loiter_cw]
      plant: jsbsim:c172x
      controllers: [liepc_best]
      checks:
        - {goal: real gamma beyond its bound, value: gamma_excess_deg, target: 0.5,
           sense: "<=", unit: deg}
        - {goal: command bound violations, value: command_violations, target: 0.0,
           sense: "<=", unit: updates}
    - scenarios: [f16_loiter, f16_loiter_outside, f16_loiter_away, f16_loiter_cw,
                  f16_loiter_outside_cw]
      plant: jsbsim:f16
      controllers: [liepc_best]
      requires: loiter
      checks:
        - {goal: "capture within 1.5x Dubins bound", value: bound_ratio, target: 1.5,
           sense: "<=", unit: x bound}
        - {goal: "capture no later than NPFG ({target:.1f} s)", value: loiter.capture_s,
           target: {controller: npfg, value: loiter.capture_s}, sense: "<=", unit: s,
           optional: true}
        - {goal: "capture no later than L1 ({target:.1f} s)", value: loiter.capture_s,
           target: {controller: l1, value: loiter.capture_s}, sense: "<=", unit: s,
           optional: true}
        - {goal: XT RMS after capture, value: loiter.xt_rms_m, target: 3.0, sense: "<=",
           unit: m}
    - scenarios: [f16_route]
      plant: jsbsim:f16
      controllers: [liepc_best]
      checks:
        - {goal: every waypoint, value: waypoints_reached, target: waypoints_total,
           sense: ">=", unit: wp}
        - {goal: 90 / 150 deg turn overshoot, value: overshoot_max_m, target: 50.0,
           sense: "<=", unit: m}
        - {goal: "overshoot below NPFG's ({target:.1f} m)", value: overshoot_max_m,
           target: {controller: npfg, value: overshoot_max_m}, sense: "<=", unit: m}
        - {goal: "overshoot below L1's ({target:.1f} m)", value: overshoot_max_m,
           target: {controller: l1, value: overshoot_max_m}, sense: "<=", unit: m}
    - scenarios: [f16_climb]
      plant: jsbsim:f16
      controllers: [liepc_best]
      checks:
        - {goal: waypoints reached, value: waypoints_reached, target: waypoints_total,
           sense: ">=", unit: wp}
        - {goal: "airspeed drop in the climb (10 % of V)", value: airspeed_drop_mps,
           target: 15.0, sense: "<=", unit: m/s}
    - scenarios: [f16_loiter, f16_loiter_outside, f16_loiter_away, f16_route, f16_climb,
                  f16_loiter_cw, f16_loiter_outside_cw]
      plant: jsbsim:f16
      controllers: [liepc_best]
      checks:
        - {goal: real gamma beyond its bound, value: gamma_excess_deg, target: 0.5,
           sense: "<=", unit: deg}
        - {goal: command bound violations, value: command_violations, target: 0.0,
           sense: "<=", unit: updates}
    # -- straight-leg capture from an offset (scenarios._lines, quality.line_quality):
    #    capture = XT to the long leg < 20 m for good, s from the flight's start; on the
    #    kinematic plant (the paper aircraft and both stand-ins) and on each JSBSim airframe
    - scenarios: [line_capture, f16_line_capture, c172x_line_capture]
      controllers: [liepc_best]
      checks: &line_checks
        - {goal: "line capture no later than NPFG ({target:.1f} s)", value: line.capture_s,
           target: {controller: npfg, value: line.capture_s}, sense: "<=", unit: s,
           optional: true}
        - {goal: "line capture no later than L1 ({target:.1f} s)", value: line.capture_s,
           target: {controller: l1, value: line.capture_s}, sense: "<=", unit: s,
           optional: true}
        - {goal: "line XT RMS after capture below NPFG's ({target:.2f} m)",
           value: line.xt_rms_m, target: {controller: npfg, value: line.xt_rms_m},
           sense: "<=", unit: m, optional: true}
    - scenarios: [c172x_line_capture]
      plant: jsbsim:c172x
      controllers: [liepc_best]
      checks: *line_checks
    - scenarios: [f16_line_capture]
      plant: jsbsim:f16
      controllers: [liepc_best]
      checks: *line_checks
compute:
  - {goal: 3D controller step, controller: liepc, value: steps.liepc_3d.median_us,
     target: 25.0, sense: "<=", unit: us}
  - {goal: 3D adaptive controller step, controller: liepc,
     value: steps.liepc_3d_adaptive.median_us, target: 75.0, sense: "<=", unit: us}
