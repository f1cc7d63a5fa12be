# yaml-language-server: $schema=../scenario.schema.json
# Shared wiring of the seed 000 half car (Fig. 2 of the paper): triangular pulse road, two
# in-wheel hub motors, the 4-DOF body and the state-feedback controller u = K x.
# Scenarios extend this file and only state what differs (speed, eccentricity, gains).
description: "Half car with in-wheel motors on a GB/T 4970 pulse road (seed 000)"
instances:
  road:        {fmu: ../../fmus/Road.fmu}
  motor_front: {fmu: ../../fmus/HubMotor.fmu}
  motor_rear:  {fmu: ../../fmus/HubMotor.fmu}
  body:        {fmu: ../../fmus/HalfCar.fmu}
  ctrl:        {fmu: ../../fmus/Controller.fmu}
parameters:
  road: {profile: 1}              # triangular bump, seed 000 eqs. (1)-(2)
connections:
  - road.q_front -> body.q_front
  - road.q_rear -> body.q_rear
  - road.dq_front -> body.dq_front
  - road.dq_rear -> body.dq_rear
  - motor_front.F_v -> body.F_motor_front
  - motor_rear.F_v -> body.F_motor_rear
  - body.x[1] -> ctrl.y[1]
  - body.x[2] -> ctrl.y[2]
  - body.x[3] -> ctrl.y[3]
  - body.x[4] -> ctrl.y[4]
  - body.x[5] -> ctrl.y[5]
  - body.x[6] -> ctrl.y[6]
  - body.x[7] -> ctrl.y[7]
  - body.x[8] -> ctrl.y[8]
  - ctrl.u[1] -> body.F_act_front
  - ctrl.u[2] -> body.F_act_rear
experiment:
  start: 0.0
  stop: 1.0
  step: 1.0e-4            # from the step study, docs/accuracy.md
  algorithm: gauss-seidel
record:
  - body.z_s_ddot
  - body.phi_ddot
  - body.travel_front
  - body.travel_rear
  - body.tyre_load_front
  - body.tyre_load_rear
  - ctrl.u
  - ctrl.u_unsat
plots:                    # the six responses of seed 000 Figs. 4 and 5
  time_histories: [body.z_s_ddot, body.phi_ddot, body.travel_front, body.travel_rear,
                   body.tyre_load_front, body.tyre_load_rear]
  sweep_indices: [body.z_s_ddot, body.phi_ddot, body.travel_front, body.travel_rear,
                  body.tyre_load_front, body.tyre_load_rear]
# Where the linear model of seed 000 stops being true (docs/nonlinear.md): every run reports
# whether and when these are exceeded (metrics.json, terminal summary, shaded spans on the plots).
# The lift-off and bump-stop indicators are outputs of the body, computed from its own
# parameters (static loads G = lever rule, travel_limit); u_max of the actuator = 1500 N
# (seed 000 sec. 4.1; keep in step with ctrl.u_max if a case changes it).
limits:
  body.wheel_lift_front:      {max: 0.0, meaning: "front wheel lift-off (relative tyre load > 1)"}
  body.wheel_lift_rear:       {max: 0.0, meaning: "rear wheel lift-off (relative tyre load > 1)"}
  body.stop_deflection_front: {abs_max: 0.0, meaning: "front bump-stop contact (|travel| > travel_limit)"}
  body.stop_deflection_rear:  {abs_max: 0.0, meaning: "rear bump-stop contact (|travel| > travel_limit)"}
  "ctrl.u_unsat[1]":          {abs_max: 1500.0, meaning: "front actuator force beyond u_max"}
  "ctrl.u_unsat[2]":          {abs_max: 1500.0, meaning: "rear actuator force beyond u_max"}
# Named model options, selected per case: `options: {tyre_contact: unilateral, bump_stops: rubber}`.
options:
  tyre_contact:
    linear:     {body: {tyre_contact: 0}}     # seed 000: bilateral linear tyre spring
    unilateral: {body: {tyre_contact: 1}}     # the wheel leaves the ground instead of pulling it
  bump_stops:
    none:   {body: {bump_stops: false}}
    rubber: {body: {bump_stops: true}}        # travel_limit 0.1 m, 200 kN/m, 2000 N s/m (defaults)
  actuator:
    ideal:   {ctrl: {actuator_bandwidth: 0.0}}
    lag_20hz: {ctrl: {actuator_bandwidth: 125.66370614359172}}   # 2 pi 20 Hz first-order lag
    saturated: {ctrl: {saturation: true}}     # clip K x at +-u_max
