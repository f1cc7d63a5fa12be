# yaml-language-server: $schema=scenario.schema.json
# seed 000 sec. 4.3, Fig. 4: pulse road at 40 km/h, 10 % eccentricity of both hub motors,
# passive vs active: the best certified design (gains/seed000_refined.json, the paper's LMI
# design refined on the GB/T 4970 sweep metric, docs/seed000.md) and the paper's LMI method
# alone (gains/seed000_hinf.json).
name: bump40
extends: base/halfcar.yaml
description: "seed 000 Fig. 4: pulse road, 40 km/h, e_r = 10 % front and rear, passive vs active"
parameters:
  road:        {speed: {value: 40, unit: km/h}}
  motor_front: {speed: {value: 40, unit: km/h}, e_r: 0.1}
  motor_rear:  {speed: {value: 40, unit: km/h}, e_r: 0.1}
cases:
  passive:
    label: passive
  active:
    label: "refined H-inf state feedback (seed000_refined)"
    parameters:
      ctrl: {gains: ../gains/seed000_refined.json}
  hinf:
    label: "LMI H-inf state feedback (seed000_hinf)"
    parameters:
      ctrl: {gains: ../gains/seed000_hinf.json}
