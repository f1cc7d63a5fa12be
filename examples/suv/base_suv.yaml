# yaml-language-server: $schema=../../scenarios/scenario.schema.json
# The SUV of docs/design-your-own.md on the project's half-car wiring (scenarios/base/halfcar.yaml):
# its body parameters -- the same values as in examples/suv/suv_hinf.yaml, which the orchestrator
# checks against gains/suv_hinf.json before it runs --, its wheelbase, its 3000 N actuators.
description: "SUV half car (1450 kg, in-wheel motors, 3000 N actuators)"
extends: ../../scenarios/base/halfcar.yaml
parameters:
  road: {wheelbase: {value: 2.9, unit: m}}     # = L_f + L_r: the rear wheel meets the road L/u later
  body:
    m_s:  {value: 1450, unit: kg}
    I_s:  {value: 2300, unit: kg.m2}
    m_uf: {value: 85, unit: kg}
    m_ur: {value: 85, unit: kg}
    L_f:  {value: 1.35, unit: m}
    L_r:  {value: 1.55, unit: m}
    k_sf: {value: 52000, unit: N/m}
    k_sr: {value: 56000, unit: N/m}
    c_sf: {value: 3200, unit: N.s/m}
    c_sr: {value: 3100, unit: N.s/m}
    k_tf: {value: 280000, unit: N/m}
    k_tr: {value: 280000, unit: N/m}
  ctrl: {u_max: {value: 3000, unit: N}}
limits:                                       # the actuator limit of this car
  "ctrl.u_unsat[1]": {abs_max: 3000.0, meaning: "front actuator force beyond u_max"}
  "ctrl.u_unsat[2]": {abs_max: 3000.0, meaning: "rear actuator force beyond u_max"}
