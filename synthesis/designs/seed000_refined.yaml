# Seed 000 (Li Jie et al.), the best certified design: the delivered LMI design (seed000_hinf's
# method and parameters) refined on the GB/T 4970 sweep metric itself -- maximize the mean
# per-speed improvement of the peak body acceleration with pitch >= 25.2 %, |u| <= 0.99 x
# 1500 N and travel <= 0.95 x 0.1 m every 0.5 km/h, no sweep speed worse than 0.99 x passive --
# then certified as a fixed gain (minimum gamma s.t. LMIs (23)-(25) with N = K Q) and checked
# like every design, plus force/travel every 0.1 km/h and the targets >= 40 % / >= 25 %.
# docs/seed000.md, "Sweep-metric refinement". Format: docs/design-specs.md.
name: seed000_refined
description: "seed 000 half car, the LMI state feedback refined on the GB/T 4970 sweep metric (best certified)"
plant:
  model: HalfCar
  parameters: {}                 # seed 000 Table 1: every value from models/HalfCar/model.yaml
method:
  name: sf_hinf_refined
  kappa: 2.0                     # start = seed000_hinf
  w_max: 1.0e-3
  w_u: 0.042
  body_weight: 1.75
  weight_body: 1.0               # refinement: maximize the mean body improvement ...
  weight_pitch: 0.0
  min_pitch_improvement: 0.252   # ... with pitch >= 25 % + 0.2 points
  force_margin: 0.01
  travel_margin: 0.05
  speed_floor: 0.01
  constraint_step: {value: 0.5, unit: km/h}
  target_body: 0.40              # issue 11 item 4 (seed 000 sec. 4.4 claims 44.11 % / 28.50 %)
  target_pitch: 0.25
  w_u_fraction: 0.8
constraints:                     # seed 000 sec. 4.1
  actuator_force: {value: 1500, unit: N}
  travel_front: {value: 0.1, unit: m}
  travel_rear: {value: 0.1, unit: m}
  tyre_load: 1.0                 # relative dynamic tyre load (eq. 19)
solver: CLARABEL
certificate:                     # GB/T 4970 bump (models/Road/model.yaml), seed 000 sec. 4.4
  speeds: {start: 10, stop: 60, step: 2, unit: km/h}
  duration: {value: 1.0, unit: s}
