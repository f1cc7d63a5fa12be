# yaml-language-server: $schema=scenario.schema.json
# seed 000 Fig. 4 (pulse road, 40 km/h, e_r = 10 %) with the linear vehicle of the paper and the
# nonlinear one (unilateral tyres, bump stops; docs/nonlinear.md) overlaid, passive and active;
# plus the active case with a 20 Hz first-order actuator lag. Options: base/halfcar.yaml.
name: bump40_nonlinear
extends: bump40.yaml
description: "seed 000 Fig. 4, linear vs nonlinear vehicle (unilateral tyres, bump stops), actuator lag"
cases:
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
