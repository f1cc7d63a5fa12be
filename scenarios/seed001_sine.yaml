# yaml-language-server: $schema=scenario.schema.json
# seed 001 Fig. 2 checked by co-simulation: sine road (Road profile 4) at a few frequencies, the
# steady-state amplitude of body acceleration, travel and tyre load over the amplitude of
# w = dz_r (2 pi f A) is compared with |G(j 2 pi f)| of the linear model (docs/reproduce.md).
# 10 s per run: the slowest closed-loop pole of every design decays at >= 1.18 1/s, so after 8 s
# the transient is below 1e-4 of its start; the amplitude is fitted on 8..10 s.
# Output feedback designs on y = [z_s - z_u, dz_s, dz_u]; state feedback: seed001_sine_sf.yaml.
name: seed001_sine
extends: base/quartercar.yaml
description: "seed 001 Fig. 2 check: steady-state gain from w = dz_r at sine road frequencies, SOF designs"
parameters:
  road: {profile: 4, sine_amplitude: 0.001}
experiment: {stop: 10.0}
record: [road.dq_front, body.body_acc, body.travel, body.tyre_load_ratio]
sweep:
  name: frequency
  values: [1.0, 1.16, 2.0, 4.0, 6.0, 8.0, 11.25, 15.0]   # 1.16 Hz: passive body-acc peak; 11.25 Hz: tyre hop (invariant point)
  targets: [road.sine_frequency]
plots:
  time_histories: [body.body_acc, body.travel, body.tyre_load_ratio]
  sweep_indices: [body.body_acc, body.travel, body.tyre_load_ratio]
  sweep_metric: peak_abs
cases:
  paper_K_e:
    label: "paper K_e (full-frequency SOF, as printed)"
    parameters:
      ctrl: {"K[1,1]": 15253.05, "K[1,2]": -559.35, "K[1,3]": -689.1}    # 1500 * [10.1687, -0.3729, -0.4594]
  paper_K_f:
    label: "paper K_f (finite-frequency SOF, as printed)"
    parameters:
      ctrl: {"K[1,1]": 9995.55, "K[1,2]": -2335.05, "K[1,3]": -523.5}    # 1500 * [6.6637, -1.5567, -0.3490]
