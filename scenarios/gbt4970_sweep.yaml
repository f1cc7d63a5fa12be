# yaml-language-server: $schema=scenario.schema.json
# seed 000 sec. 4.4, Fig. 5: GB/T 4970-2009 pulse-road index (max |response|) versus speed,
# 10..60 km/h step 2 km/h, 1 s each, six cases: passive, the best certified design
# (gains/seed000_refined.json: the paper's LMI design refined on this sweep's metric, then
# certified, docs/seed000.md "Sweep-metric refinement") and the paper's LMI method alone
# (gains/seed000_hinf.json), each without and with 10 % hub-motor eccentricity.
name: gbt4970_sweep
extends: base/halfcar.yaml
description: "seed 000 Fig. 5: max |response| vs speed, e_r = 0 / 10 %, passive / refined / LMI"
sweep:
  name: speed
  unit: km/h
  values: {start: 10, stop: 60, step: 2}
  targets: [road.speed, motor_front.speed, motor_rear.speed]
cases:
  passive_e0:
    label: "passive, e_r = 0"
    parameters:
      motor_front: {e_r: 0.0}
      motor_rear:  {e_r: 0.0}
  active_e0:
    label: "refined (seed000_refined), e_r = 0"
    parameters:
      motor_front: {e_r: 0.0}
      motor_rear:  {e_r: 0.0}
      ctrl: {gains: ../gains/seed000_refined.json}
  hinf_e0:
    label: "LMI (seed000_hinf), e_r = 0"
    parameters:
      motor_front: {e_r: 0.0}
      motor_rear:  {e_r: 0.0}
      ctrl: {gains: ../gains/seed000_hinf.json}
  passive_e10:
    label: "passive, e_r = 10 %"
    parameters:
      motor_front: {e_r: 0.1}
      motor_rear:  {e_r: 0.1}
  active_e10:
    label: "refined (seed000_refined), e_r = 10 %"
    parameters:
      motor_front: {e_r: 0.1}
      motor_rear:  {e_r: 0.1}
      ctrl: {gains: ../gains/seed000_refined.json}
  hinf_e10:
    label: "LMI (seed000_hinf), e_r = 10 %"
    parameters:
      motor_front: {e_r: 0.1}
      motor_rear:  {e_r: 0.1}
      ctrl: {gains: ../gains/seed000_hinf.json}
