# Seed 001 Corollary 1: finite-frequency (4-8 Hz) state feedback, LMIs (19)-(21) at the paper's
# parameters (sec. 3), (20) reconstructed from the GKYP lemma (docs/seed001.md).
# Format: docs/design-specs.md.
name: seed001_cor1_sf
description: "seed 001 quarter car, Corollary 1 finite-frequency state feedback"
plant:
  model: QuarterCar
method:
  name: cor1_sf
  band: {value: [4.0, 8.0], unit: Hz}
  r: 0.3
  eta: 150.0
  a1: 1.0e-5
  b1: 1.8
  c1: 3.233
  a2: 1.0
  b2: 1.0
constraints:
  actuator_force: {value: 1500, unit: N}
  tyre_load: 1.0
solver: CLARABEL
certificate:
  speed: {value: 90, unit: km/h}
