# yaml-language-server: $schema=../../scenarios/scenario.schema.json
# The SUV on an ISO 8608 class C random road at 60 km/h for 10 s (docs/design-your-own.md):
# passive vs the certified design gains/suv_hinf.json (RMS and peaks in the summary table).
name: suv_random
extends: base_suv.yaml
description: "SUV on an ISO 8608 class C road, 60 km/h, 10 s: passive vs H-inf"
parameters:
  road:        {profile: 3, iso_class: 3, seed: 1, speed: {value: 60, unit: km/h}}
  motor_front: {speed: {value: 60, unit: km/h}, e_r: 0.0}
  motor_rear:  {speed: {value: 60, unit: km/h}, e_r: 0.0}
experiment:
  stop: 10.0
cases:
  passive:
    label: "passive SUV"
  active:
    label: "SUV, H-inf state feedback (suv_hinf)"
    parameters:
      ctrl: {gains: ../../gains/suv_hinf.json}
