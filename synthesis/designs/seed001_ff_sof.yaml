# The project's finite-frequency static output feedback on the seed 001 quarter car: the 4-8 Hz
# peak minimized under the eq. (35) bump constraints, the band bound certified by the GKYP lemma
# (docs/seed001.md). Format: docs/design-specs.md.
name: seed001_ff_sof
description: "seed 001 quarter car, finite-frequency (4-8 Hz) static output feedback, GKYP-certified"
plant:
  model: QuarterCar
  measurements: ["x[1]", "x[2]", "x[4]"]
method:
  name: ff_sof
  band: {value: [4.0, 8.0], unit: Hz}
  limit_margin: 0.9              # bump peaks <= 0.9 of each limit during the search
  hinf_cap: 1.25                 # full-band peak <= 1.25 x the Theorem 3 gamma
  r_full: 0.16
constraints:
  actuator_force: {value: 1500, unit: N}
  tyre_load: 1.0
solver: CLARABEL
certificate:
  speed: {value: 90, unit: km/h}
