# yaml-language-server: $schema=scenario.schema.json
# seed 001 Fig. 2 check, state-feedback designs: as seed001_sine.yaml, with the controller
# measuring the whole state x = [z_s - z_u, dz_s, z_u - z_r, dz_u] (gains K[1,1..4]).
name: seed001_sine_sf
extends: seed001_sine.yaml
description: "seed 001 Fig. 2 check: steady-state gain from w = dz_r at sine road frequencies, state feedback"
connections:
  - road.q_front -> body.z_r
  - road.dq_front -> body.dz_r
  - body.x[1] -> ctrl.y[1]
  - body.x[2] -> ctrl.y[2]
  - body.x[3] -> ctrl.y[3]
  - body.x[4] -> ctrl.y[4]
  - ctrl.u[1] -> body.u
cases:
  passive: null
  full_sof: null
  ff_sof: null
  paper_K_e: null
  paper_K_f: null
  full_sf:
    label: "full-frequency state feedback"
    parameters:
      ctrl: {gains: ../gains/seed001_full_sf.json}
  ff_sf:
    label: "finite-frequency state feedback"
    parameters:
      ctrl: {gains: ../gains/seed001_ff_sf.json}
