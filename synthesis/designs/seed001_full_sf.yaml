# Seed 001 (Wang Gang et al.): full-frequency H-infinity state feedback on the paper's quarter car
# (Table 1 = models/QuarterCar/model.yaml), eqs. (29)-(30) with Kbar = K X, r = 0.16.
# Format: docs/design-specs.md.
name: seed001_full_sf
description: "seed 001 quarter car, full-frequency H-inf state feedback"
plant:
  model: QuarterCar
method:
  name: full_sf
  r: 0.16
constraints:                     # seed 001 sec. 3 (travel: the parameter z_max = 0.08 m)
  actuator_force: {value: 1500, unit: N}
  tyre_load: 1.0
solver: CLARABEL
certificate:                     # eq. (35) bumps: models/Road/model.yaml cosine_*, 25 m/s
  speed: {value: 90, unit: km/h}
