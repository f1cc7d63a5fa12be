# yaml-language-server: $schema=scenario.schema.json
# seed 000 Fig. 4 (pulse road, 40 km/h, e_r = 10 %) with the linear vehicle of the paper and the
# nonlinear one (unilateral tyres, bump stops; docs/nonlinear.md) overlaid, passive and active;
# plus the active case with a 20 Hz first-order actuator lag. Options: base/halfcar.yaml.
# The linear cases are those of bump40.yaml with the LMI design gains/seed000_hinf.json (listed
# here: bump40.yaml also runs the refined design since issue 11).
name: bump40_nonlinear
extends: base/halfcar.yaml
description: "seed 000 Fig. 4, linear vs nonlinear vehicle (unilateral tyres, bump stops), actuator lag"
parameters:
  road:        {speed: {value: 40, unit: km/h}}
  motor_front: {speed: {value: 40, unit: km/h}, e_r: 0.1}
  motor_rear:  {speed: {value: 40, unit: km/h}, e_r: 0.1}
cases:
  passive:
    label: passive
  active:
    label: "active (H-inf state feedback)"
    parameters:
      ctrl: {gains: ../gains/seed000_hinf.json}
  passive_nl:
    label: "passive, nonlinear"
    options: {tyre_contact: unilateral, bump_stops: rubber}
  active_nl:
    label: "active, nonlinear"
    options: {tyre_contact: unilateral, bump_stops: rubber}
    parameters:
      ctrl: {gains: ../gains/seed000_hinf.json}
  active_nl_lag:
    label: "active, nonlinear, 20 Hz actuator"
    options: {tyre_contact: unilateral, bump_stops: rubber, actuator: lag_20hz}
    parameters:
      ctrl: {gains: ../gains/seed000_hinf.json}
