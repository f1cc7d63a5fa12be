# yaml-language-server: $schema=scenario.schema.json
# seed 000 Fig. 5 sweep (GB/T 4970 pulse index vs speed, 10..60 km/h) with the linear vehicle of
# the paper and the nonlinear one side by side (issue 8, docs/nonlinear.md): unilateral tyres
# (the wheel leaves the ground instead of being pulled down) and rubber bump stops beyond
# +-0.1 m of travel. The four linear cases are those of gbt4970_sweep.yaml with the LMI design
# gains/seed000_hinf.json (listed here: gbt4970_sweep.yaml also runs the refined design since
# issue 11); each gets a nonlinear twin selecting the options declared in base/halfcar.yaml.
# Comparison table: python docs/scripts/nonlinear_sweep.py
name: gbt4970_sweep_nonlinear
extends: base/halfcar.yaml
description: "seed 000 Fig. 5 sweep, linear vs nonlinear vehicle (unilateral tyres, bump stops), passive / active"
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
    label: "active, e_r = 0"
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
    label: "active, e_r = 10 %"
    parameters:
      motor_front: {e_r: 0.1}
      motor_rear:  {e_r: 0.1}
      ctrl: {gains: ../gains/seed000_hinf.json}
  passive_e0_nl:
    label: "passive, e_r = 0, nonlinear"
    options: {tyre_contact: unilateral, bump_stops: rubber}
    parameters:
      motor_front: {e_r: 0.0}
      motor_rear:  {e_r: 0.0}
  active_e0_nl:
    label: "active, e_r = 0, nonlinear"
    options: {tyre_contact: unilateral, bump_stops: rubber}
    parameters:
      motor_front: {e_r: 0.0}
      motor_rear:  {e_r: 0.0}
      ctrl: {gains: ../gains/seed000_hinf.json}
  passive_e10_nl:
    label: "passive, e_r = 10 %, nonlinear"
    options: {tyre_contact: unilateral, bump_stops: rubber}
    parameters:
      motor_front: {e_r: 0.1}
      motor_rear:  {e_r: 0.1}
  active_e10_nl:
    label: "active, e_r = 10 %, nonlinear"
    options: {tyre_contact: unilateral, bump_stops: rubber}
    parameters:
      motor_front: {e_r: 0.1}
      motor_rear:  {e_r: 0.1}
      ctrl: {gains: ../gains/seed000_hinf.json}
