# yaml-language-server: $schema=../../scenarios/scenario.schema.json
# GB/T 4970 pulse-road sweep of the SUV (docs/design-your-own.md): 10..60 km/h, passive vs the
# certified design gains/suv_hinf.json, hub motors without eccentricity.
name: suv_gbt4970_sweep
extends: base_suv.yaml
description: "SUV: max |response| vs speed on the GB/T 4970 bump, passive vs H-inf (e_r = 0)"
sweep:
  name: speed
  unit: km/h
  values: {start: 10, stop: 60, step: 2}
  targets: [road.speed, motor_front.speed, motor_rear.speed]
parameters:
  motor_front: {e_r: 0.0}
  motor_rear:  {e_r: 0.0}
cases:
  passive:
    label: "passive SUV"
  active:
    label: "SUV, H-inf state feedback (suv_hinf)"
    parameters:
      ctrl: {gains: ../../gains/suv_hinf.json}
