# yaml-language-server: $schema=../scenario.schema.json
# Shared wiring of the seed 001 quarter car: road (front-wheel track), body and the static
# output feedback u = K y with y = [z_s - z_u, dz_s, dz_u] (seed 001 eq. 4).
description: "Quarter car with static output feedback (seed 001)"
instances:
  road: {fmu: ../../fmus/Road.fmu}
  body: {fmu: ../../fmus/QuarterCar.fmu}
  ctrl: {fmu: ../../fmus/Controller.fmu}
parameters:
  road: {speed: 25.0}            # seed 001 sec. 4: V = 25 m/s
connections:
  - road.q_front -> body.z_r
  - road.dq_front -> body.dz_r
  - body.x[1] -> ctrl.y[1]       # z_s - z_u
  - body.x[2] -> ctrl.y[2]       # dz_s
  - body.x[4] -> ctrl.y[3]       # dz_u
  - ctrl.u[1] -> body.u
experiment:
  start: 0.0
  stop: 10.0
  step: 1.0e-4
  algorithm: gauss-seidel
record:
  - body.body_acc
  - body.travel
  - body.travel_ratio
  - body.tyre_load_ratio
  - ctrl.u[1]
  - ctrl.u_unsat[1]
plots:
  time_histories: [body.body_acc, body.travel_ratio, body.tyre_load_ratio, "ctrl.u[1]"]
  sweep_indices: [body.body_acc, body.travel_ratio, body.tyre_load_ratio, "ctrl.u[1]"]
  sweep_metric: rms             # random roads: RMS (seed 001 Tables 2-4)
cases:
  passive:
    label: passive
  full_sof:
    label: "full-frequency SOF"
    parameters:
      ctrl: {gains: ../../gains/seed001_full_sof.json}
  ff_sof:
    label: "finite-frequency SOF"
    parameters:
      ctrl: {gains: ../../gains/seed001_ff_sof.json}
# Where the linear quarter car stops being true (docs/nonlinear.md; seed 001 eq. (34) constraints).
limits:
  body.wheel_lift:      {max: 0.0, meaning: "wheel lift-off (relative tyre load > 1)"}
  body.stop_deflection: {abs_max: 0.0, meaning: "bump-stop contact (|travel| > z_max)"}
  "ctrl.u_unsat[1]":    {abs_max: 1500.0, meaning: "actuator force beyond u_max"}
options:
  tyre_contact:
    linear:     {body: {tyre_contact: 0}}
    unilateral: {body: {tyre_contact: 1}}
  bump_stops:
    none:   {body: {bump_stops: false}}
    rubber: {body: {bump_stops: true}}      # beyond |travel| = z_max, 200 kN/m, 2000 N s/m
