# Seed 000 (Li Jie et al.), the delivered design: constrained state-feedback H-infinity on the
# paper's half car (Table 1 = the defaults of models/HalfCar/model.yaml), LMIs (23)-(25) with
# gamma <= kappa gamma_min, minimizing the energy-to-peak bounds of body and pitch acceleration.
# Format: docs/design-specs.md. Computed by `make gains` / `python -m synthesis design <this file>`.
name: seed000_hinf
description: "seed 000 half car, H-inf state feedback with energy-to-peak objective (delivered)"
plant:
  model: HalfCar
  parameters: {}                 # seed 000 Table 1: every value from models/HalfCar/model.yaml
method:
  name: sf_hinf_peak
  kappa: 2.0                     # gamma <= 2 gamma_min
  w_max: 1.0e-3                  # energy bound of (24), (m/s)^2 s
  w_u: 0.042                     # energy bound of (25), (m/s)^2 s
  body_weight: 1.75              # body vs pitch weight of the objective
constraints:                     # seed 000 sec. 4.1
  actuator_force: {value: 1500, unit: N}
  travel_front: {value: 0.1, unit: m}
  travel_rear: {value: 0.1, unit: m}
  tyre_load: 1.0                 # relative dynamic tyre load (eq. 19)
solver: CLARABEL
certificate:                     # GB/T 4970 bump (models/Road/model.yaml), seed 000 sec. 4.4
  speeds: {start: 10, stop: 60, step: 2, unit: km/h}
  duration: {value: 1.0, unit: s}
