# yaml-language-server: $schema=scenario.schema.json
# seed 000 Fig. 5 sweep (GB/T 4970 pulse index vs speed, 10..60 km/h) with the linear vehicle of
# the paper and the nonlinear one side by side (issue 8, docs/nonlinear.md): unilateral tyres
# (the wheel leaves the ground instead of being pulled down) and rubber bump stops beyond
# +-0.1 m of travel. The four linear cases come from gbt4970_sweep.yaml unchanged; each gets a
# nonlinear twin selecting the options declared in base/halfcar.yaml.
# Comparison table: python docs/scripts/nonlinear_sweep.py
name: gbt4970_sweep_nonlinear
extends: gbt4970_sweep.yaml
description: "seed 000 Fig. 5 sweep, linear vs nonlinear vehicle (unilateral tyres, bump stops), passive / active"
cases:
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
