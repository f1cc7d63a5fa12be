# yaml-language-server: $schema=scenario.schema.json
# Monte-Carlo robustness of the seed 000 active suspension: 1000 half cars with the sprung mass,
# pitch inertia and both suspension stiffnesses drawn uniformly within +-20 % of Table 1, on the
# GB/T 4970 pulse road at 40 km/h with 10 % hub-motor eccentricity; passive vs the nominal
# H-infinity state feedback (gains/seed000_hinf.json, designed for the nominal car).
# 2 cases x 1000 samples x 10 000 macro steps. Draws: numpy default_rng(seed), see
# docs/scenario-format.md ("List and random sweeps").
name: montecarlo_mass
extends: base/halfcar.yaml
description: "+-20 % m_s, I_s, k_sf, k_sr (uniform, 1000 samples), bump at 40 km/h, e_r = 10 %"
parameters:
  road:        {speed: {value: 40, unit: km/h}}
  motor_front: {speed: {value: 40, unit: km/h}, e_r: 0.1}
  motor_rear:  {speed: {value: 40, unit: km/h}, e_r: 0.1}
sweep:
  name: sample
  samples: 1000
  seed: 4970
  vary:
    body.m_s:  {uniform: [0.8, 1.2], relative: true}
    body.I_s:  {uniform: [0.8, 1.2], relative: true}
    body.k_sf: {uniform: [0.8, 1.2], relative: true}
    body.k_sr: {uniform: [0.8, 1.2], relative: true}
# The active case runs the nominal design on cars it was not designed for, on purpose: declared
# here, so that the design-mismatch check (docs/scenario-format.md) allows it and metrics.json
# records it.
design_mismatch:
  reason: "Monte-Carlo robustness of the nominal seed000_hinf design to +-20 % of m_s, I_s, k_sf, k_sr"
  allow: [body.m_s, body.I_s, body.k_sf, body.k_sr]
cases:
  passive:
    label: passive
  active:
    label: "active (nominal H-inf state feedback)"
    parameters:
      ctrl: {gains: ../gains/seed000_hinf.json}
plots:
  sweep_metric: peak_abs
