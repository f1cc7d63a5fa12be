# Seed 001 Theorem 3: full-frequency H-infinity static output feedback on y = [z_s - z_u, dz_s,
# dz_u] (QuarterCar x[1], x[2], x[4]), L from eq. (27) on the state-feedback solution, r = 0.16.
# Format: docs/design-specs.md.
name: seed001_full_sof
description: "seed 001 quarter car, Theorem 3 full-frequency H-inf static output feedback"
plant:
  model: QuarterCar
  measurements: ["x[1]", "x[2]", "x[4]"]     # seed 001 eq. (33)
method:
  name: full_sof
  r: 0.16
constraints:
  actuator_force: {value: 1500, unit: N}
  tyre_load: 1.0
solver: CLARABEL
certificate:
  speed: {value: 90, unit: km/h}
