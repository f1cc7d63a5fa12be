model_identifier: Controller
description: >-
  Static gain controller u = K y with optional symmetric saturation at +-u_max. Up to 8 measured
  inputs and 2 force outputs: 2x8 state feedback for the half car (seed 000 eq. 26), 1x3 static
  output feedback on y = [z_s - z_u, dz_s, dz_u] for the quarter car (seed 001 eq. 4; unused
  entries stay zero). All-zero gains = passive suspension.
default_experiment: {start: 0.0, stop: 1.0, step: 1.0e-4}
internal:
  - "double u_lag[2]"        # actuator-lag state (issue 8): force delivered by each actuator
variables:
  - {name: K, shape: [2, 8], vr: 1, type: Real, causality: parameter, variability: fixed, start: 0.0,
     generic_unit: "N per unit of y[j]: y[j] is whatever the scenario wires to it (README: generic ports)",
     description: "gain matrix, u[i] = sum_j K[i,j] y[j] (units: N per unit of y[j])"}
  - {name: u_max,      vr: 101, type: Real,    causality: parameter, variability: fixed, unit: N, start: 1500.0, min: 0.0, min_exclusive: true, description: "actuator force limit (seed 000 sec. 4.1, seed 001 sec. 3)"}
  - {name: saturation, vr: 102, type: Boolean, causality: parameter, variability: fixed, start: false, description: "clip u to [-u_max, u_max] when true"}
  - {name: y, shape: [8], vr: 201, type: Real, causality: input, variability: continuous, start: 0.0,
     generic_unit: "a measurement of any unit (half car: x[1..8], m and m/s; quarter car: [z_s-z_u, dz_s, dz_u]); README: generic ports",
     description: "measurements"}
  - {name: u, shape: [2], vr: 301, type: Real, causality: output, variability: continuous, unit: N, start: 0.0, depends_on: [y], description: "actuator forces (with actuator_bandwidth > 0: the lagged force, a state; depends_on kept conservative)"}
  - {name: u_unsat, shape: [2], vr: 311, type: Real, causality: output, variability: continuous, unit: N, start: 0.0, depends_on: [y], description: "K y before saturation (for constraint checks)"}
  - {name: u_cmd, shape: [2], vr: 321, type: Real, causality: output, variability: continuous, unit: N, start: 0.0, depends_on: [y], description: "commanded force sat(K y) entering the actuator lag (= u without lag)"}
  - {name: actuator_bandwidth, vr: 103, type: Real, causality: parameter, variability: fixed, unit: rad/s, start: 0.0, min: 0.0,
     description: "first-order actuator lag du/dt = w_a (sat(K y) - u): bandwidth w_a; 0 = no lag (u follows K y instantly)"}
