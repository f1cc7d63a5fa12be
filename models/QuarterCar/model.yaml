model_identifier: QuarterCar
description: >-
  Quarter-car active suspension of seed 001 eq. (31); state x = [z_s - z_u, dz_s, z_u - z_r, dz_u]
  (eq. 32), disturbance w = dz_r, actuator force u in newtons.
default_experiment: {start: 0.0, stop: 1.0, step: 1.0e-4}
internal:
  - "double xs[4]"         # state of eq. (32) (outputs x[1..4] are copies of it)
  - "double Phi[4][4]"
  - "double Gam[4][2]"      # inputs [dz_r, u]
  - "double h_cached"
  # ---- piecewise-linear (nonlinear) path (issue 8): contact mode and its cached map
  - "int airborne"          # 1 = wheel off the ground (tyre_contact = 1 only)
  - "int stop"              # bump stop: +1 extension, -1 compression, 0 free
  - "int mode_cached"       # mode code of Phi_m/Gam_m (-1 = invalid)
  - "double Phi_m[4][4]"
  - "double Gam_m[4][3]"    # inputs [dz_r, u, 1]
  - "double hm_cached"
  - "int n_events"
variables:
  - {name: m_s,   vr: 1, type: Real, causality: parameter, variability: fixed, unit: kg,    start: 320.0,    min: 0.0, min_exclusive: true, description: "sprung mass (seed 001 Table 1)"}
  - {name: m_u,   vr: 2, type: Real, causality: parameter, variability: fixed, unit: kg,    start: 40.0,     min: 0.0, min_exclusive: true, description: "unsprung mass (seed 001 Table 1)"}
  - {name: k_s,   vr: 3, type: Real, causality: parameter, variability: fixed, unit: N/m,   start: 18000.0,  min: 0.0, description: "suspension stiffness (seed 001 Table 1)"}
  - {name: k_u,   vr: 4, type: Real, causality: parameter, variability: fixed, unit: N/m,   start: 200000.0, min: 0.0, min_exclusive: true, description: "tyre stiffness (seed 001 Table 1)"}
  - {name: c_s,   vr: 5, type: Real, causality: parameter, variability: fixed, unit: N.s/m, start: 1000.0,   min: 0.0, description: "suspension damping (seed 001 Table 1; the extraction swaps c_s and z_max)"}
  - {name: z_max, vr: 6, type: Real, causality: parameter, variability: fixed, unit: m,     start: 0.08,     min: 0.0, min_exclusive: true, description: "maximum suspension travel (seed 001 Table 1)"}
  - {name: g,     vr: 7, type: Real, causality: parameter, variability: fixed, unit: m/s2,  start: 9.81,     min: 0.0, min_exclusive: true, description: "gravity, for the static tyre load (m_s + m_u) g (eq. 34)"}
  - {name: tyre_contact, vr: 8, type: Integer, causality: parameter, variability: fixed, start: 0, min: 0, max: 1,
     description: "tyre model: 0 = linear (bilateral, seed 001), 1 = unilateral (the wheel leaves the ground when k_u (z_u - z_r) > (m_s + m_u) g)"}
  - {name: bump_stops, vr: 9, type: Boolean, causality: parameter, variability: fixed, start: false,
     description: "true: a spring-damper bump stop acts beyond |travel| = z_max"}
  - {name: bump_stop_stiffness, vr: 10, type: Real, causality: parameter, variability: fixed, unit: N/m, start: 200000.0, min: 0.0,
     description: "bump-stop spring rate beyond z_max (not in the paper: about 10 k_s)"}
  - {name: bump_stop_damping, vr: 11, type: Real, causality: parameter, variability: fixed, unit: N.s/m, start: 2000.0, min: 0.0,
     description: "bump-stop damping while engaged (not in the paper)"}
  - {name: z_r,  vr: 101, type: Real, causality: input, variability: continuous, unit: m,   start: 0.0, description: "road displacement"}
  - {name: dz_r, vr: 102, type: Real, causality: input, variability: continuous, unit: m/s, start: 0.0, description: "road vertical velocity (w of eq. 1)"}
  - {name: u,    vr: 103, type: Real, causality: input, variability: continuous, unit: N,   start: 0.0, description: "actuator force (physical; the paper's normalized input times u_max)"}
  - {name: x, shape: [4], vr: 201, type: Real, causality: output, variability: continuous, start: 0.0, depends_on: [],
     unit: [m, m/s, m, m/s], description: "state of eq. (32): [z_s-z_u, dz_s, z_u-z_r, dz_u]"}
  - {name: body_acc,        vr: 301, type: Real, causality: output, variability: continuous, unit: m/s2, start: 0.0, depends_on: [u], description: "body vertical acceleration ddz_s (controlled output z1)"}
  - {name: travel,          vr: 302, type: Real, causality: output, variability: continuous, unit: m,    start: 0.0, depends_on: [], description: "suspension travel z_s - z_u"}
  - {name: travel_ratio,    vr: 303, type: Real, causality: output, variability: continuous, unit: "1",  start: 0.0, depends_on: [], description: "(z_s - z_u) / z_max (eq. 34, first constraint)"}
  - {name: tyre_load_ratio, vr: 304, type: Real, causality: output, variability: continuous, unit: "1",  start: 0.0, depends_on: [], description: "k_u (z_u - z_r) / ((m_s + m_u) g) (eq. 34, second constraint); exactly 1 while the wheel is airborne (tyre_contact = 1)"}
  - {name: z_s,             vr: 305, type: Real, causality: output, variability: continuous, unit: m,    start: 0.0, depends_on: [z_r], description: "body displacement"}
  - {name: z_u,             vr: 306, type: Real, causality: output, variability: continuous, unit: m,    start: 0.0, depends_on: [z_r], description: "wheel displacement"}
  - {name: wheel_lift,      vr: 307, type: Real, causality: output, variability: continuous, unit: m, start: 0.0, depends_on: [],
     description: "max(0, z_u - z_r - G/k_u), G = (m_s + m_u) g: wheel height above tyre contact; > 0 = lift-off (linear tyre: tyre in tension)"}
  - {name: stop_deflection, vr: 308, type: Real, causality: output, variability: continuous, unit: m, start: 0.0, depends_on: [],
     description: "travel beyond +-z_max (signed; 0 inside): bump-stop contact when nonzero"}
  - {name: contact_events,  vr: 309, type: Integer, causality: output, variability: discrete, start: 0, depends_on: [],
     description: "number of contact-mode changes located inside steps since initialization"}
