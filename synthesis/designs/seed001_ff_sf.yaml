# The project's finite-frequency state feedback on the seed 001 quarter car (as seed001_ff_sof,
# on the full state). Format: docs/design-specs.md.
name: seed001_ff_sf
description: "seed 001 quarter car, finite-frequency (4-8 Hz) state feedback, GKYP-certified"
plant:
  model: QuarterCar
method:
  name: ff_sf
  band: {value: [4.0, 8.0], unit: Hz}
  limit_margin: 0.9
  hinf_cap: 1.25
  r_full: 0.16
constraints:
  actuator_force: {value: 1500, unit: N}
  tyre_load: 1.0
solver: CLARABEL
certificate:
  speed: {value: 90, unit: km/h}
