model_identifier: HalfCar
description: >-
  Half-car (pitch-plane) 4-DOF vehicle body with in-wheel-motor unsprung masses,
  seed 000 eqs. (5)-(8) and state space (9) with the printed typos corrected
  (A row 8 uses k_sr; B1 has 8 rows). States measured from static equilibrium.
default_experiment: {start: 0.0, stop: 1.0, step: 1.0e-4}
internal:
  - "double xs[8]"         # state of eq. (9) (outputs x[1..8] are copies of it)
  - "double Phi[8][8]"      # ZOH discretization for the cached step
  - "double Gam[8][6]"      # inputs [dq_front, dq_rear, F_motor_front, F_motor_rear, F_act_front, F_act_rear]
  - "double h_cached"
  # ---- piecewise-linear (nonlinear) path: contact modes and the cached map of the current mode
  - "int airborne[2]"       # 1 = front/rear wheel off the ground (tyre_contact = 1 only)
  - "int stop[2]"           # front/rear bump stop: +1 extension stop, -1 compression stop, 0 free
  - "int mode_cached"       # mode code of Phi_m/Gam_m (-1 = invalid)
  - "double Phi_m[8][8]"    # ZOH map of the current contact mode
  - "double Gam_m[8][7]"    # inputs as Gam plus a constant 1 (affine force of the mode)
  - "double hm_cached"
  - "int n_events"          # contact events located since initialization (diagnostics)
variables:
  # ---- parameters: seed 000 Table 1 ----
  - {name: m_s,  vr: 1,  type: Real, causality: parameter, variability: fixed, unit: kg, start: 690.0, min: 0.0, min_exclusive: true, description: "sprung mass (seed 000 Table 1)"}
  - {name: I_s,  vr: 2,  type: Real, causality: parameter, variability: fixed, unit: kg.m2, start: 1222.0, min: 0.0, min_exclusive: true, description: "sprung pitch moment of inertia I_sL (seed 000 Table 1)"}
  - {name: m_uf, vr: 3,  type: Real, causality: parameter, variability: fixed, unit: kg, start: 70.0, min: 0.0, min_exclusive: true, description: "front unsprung mass incl. hub motor (seed 000 Table 1)"}
  - {name: m_ur, vr: 4,  type: Real, causality: parameter, variability: fixed, unit: kg, start: 75.0, min: 0.0, min_exclusive: true, description: "rear unsprung mass incl. hub motor (seed 000 Table 1)"}
  - {name: c_sf, vr: 5,  type: Real, causality: parameter, variability: fixed, unit: N.s/m, start: 1000.0, min: 0.0, description: "front suspension damping (seed 000 Table 1)"}
  - {name: c_sr, vr: 6,  type: Real, causality: parameter, variability: fixed, unit: N.s/m, start: 1000.0, min: 0.0, description: "rear suspension damping (seed 000 Table 1)"}
  - {name: k_sf, vr: 7,  type: Real, causality: parameter, variability: fixed, unit: N/m, start: 18000.0, min: 0.0, description: "front suspension stiffness (seed 000 Table 1)"}
  - {name: k_sr, vr: 8,  type: Real, causality: parameter, variability: fixed, unit: N/m, start: 22000.0, min: 0.0, description: "rear suspension stiffness (seed 000 Table 1)"}
  - {name: k_tf, vr: 9,  type: Real, causality: parameter, variability: fixed, unit: N/m, start: 200000.0, min: 0.0, min_exclusive: true, description: "front tyre stiffness (seed 000 Table 1)"}
  - {name: k_tr, vr: 10, type: Real, causality: parameter, variability: fixed, unit: N/m, start: 200000.0, min: 0.0, min_exclusive: true, description: "rear tyre stiffness (seed 000 Table 1)"}
  - {name: L_f,  vr: 11, type: Real, causality: parameter, variability: fixed, unit: m, start: 1.3, min: 0.0, min_exclusive: true, description: "CG to front axle (seed 000 Table 1)"}
  - {name: L_r,  vr: 12, type: Real, causality: parameter, variability: fixed, unit: m, start: 1.5, min: 0.0, min_exclusive: true, description: "CG to rear axle (seed 000 Table 1)"}
  - {name: g,    vr: 13, type: Real, causality: parameter, variability: fixed, unit: m/s2, start: 9.81, min: 0.0, min_exclusive: true, description: "gravity, for the static tyre loads G_f, G_r (seed 000 eq. 18)"}
  # ---- nonlinear options (issue 8); the defaults keep the linear model of seed 000 ----
  - {name: tyre_contact, vr: 14, type: Integer, causality: parameter, variability: fixed, start: 0, min: 0, max: 1,
     description: "tyre model: 0 = linear (bilateral, seed 000), 1 = unilateral (tyre force >= 0: the wheel leaves the ground when k_t (z_u - q) > G)"}
  - {name: bump_stops, vr: 15, type: Boolean, causality: parameter, variability: fixed, start: false,
     description: "true: a spring-damper bump stop acts on each suspension beyond |travel| = travel_limit"}
  - {name: travel_limit, vr: 16, type: Real, causality: parameter, variability: fixed, unit: m, start: 0.1, min: 0.0, min_exclusive: true,
     description: "suspension travel where the bump stops engage (seed 000 sec. 3.2 travel bound 0.1 m); also used by stop_deflection_*"}
  - {name: bump_stop_stiffness, vr: 17, type: Real, causality: parameter, variability: fixed, unit: N/m, start: 200000.0, min: 0.0,
     description: "bump-stop spring rate beyond travel_limit (not in the paper: about 10 k_s)"}
  - {name: bump_stop_damping, vr: 18, type: Real, causality: parameter, variability: fixed, unit: N.s/m, start: 2000.0, min: 0.0,
     description: "bump-stop damping while engaged (not in the paper)"}
  # ---- inputs ----
  - {name: q_front,       vr: 101, type: Real, causality: input, variability: continuous, unit: m,   start: 0.0, description: "road displacement under the front wheel"}
  - {name: q_rear,        vr: 102, type: Real, causality: input, variability: continuous, unit: m,   start: 0.0, description: "road displacement under the rear wheel"}
  - {name: dq_front,      vr: 103, type: Real, causality: input, variability: continuous, unit: m/s, start: 0.0, description: "road vertical velocity under the front wheel (w1 of eq. 9)"}
  - {name: dq_rear,       vr: 104, type: Real, causality: input, variability: continuous, unit: m/s, start: 0.0, description: "road vertical velocity under the rear wheel (w2 of eq. 9)"}
  - {name: F_motor_front, vr: 105, type: Real, causality: input, variability: continuous, unit: N,   start: 0.0, description: "front hub-motor vertical force F_vf (w3 of eq. 9)"}
  - {name: F_motor_rear,  vr: 106, type: Real, causality: input, variability: continuous, unit: N,   start: 0.0, description: "rear hub-motor vertical force F_vr (w4 of eq. 9)"}
  - {name: F_act_front,   vr: 107, type: Real, causality: input, variability: continuous, unit: N,   start: 0.0, description: "front actuator force F_af (u1 of eq. 9)"}
  - {name: F_act_rear,    vr: 108, type: Real, causality: input, variability: continuous, unit: N,   start: 0.0, description: "rear actuator force F_ar (u2 of eq. 9)"}
  # ---- outputs ----
  - {name: x, shape: [8], vr: 201, type: Real, causality: output, variability: continuous, start: 0.0, depends_on: [],
     unit: [m, m, m, m, m/s, m/s, m/s, m/s],
     description: "state of eq. (9): [z_sf-z_uf, z_sr-z_ur, z_uf-q_f, z_ur-q_r, dz_sf, dz_sr, dz_uf, dz_ur]"}
  - {name: z_s_ddot,        vr: 301, type: Real, causality: output, variability: continuous, unit: m/s2,   start: 0.0, depends_on: [F_act_front, F_act_rear], description: "body vertical acceleration at the CG (z_u1 of eq. 16)"}
  - {name: phi_ddot,        vr: 302, type: Real, causality: output, variability: continuous, unit: rad/s2, start: 0.0, depends_on: [F_act_front, F_act_rear], description: "body pitch acceleration (z_u2 of eq. 16)"}
  - {name: travel_front,    vr: 303, type: Real, causality: output, variability: continuous, unit: m,      start: 0.0, depends_on: [], description: "front suspension travel z_sf - z_uf"}
  - {name: travel_rear,     vr: 304, type: Real, causality: output, variability: continuous, unit: m,      start: 0.0, depends_on: [], description: "rear suspension travel z_sr - z_ur"}
  - {name: tyre_load_front, vr: 305, type: Real, causality: output, variability: continuous, unit: "1",    start: 0.0, depends_on: [], description: "front relative dynamic tyre load k_tf (z_uf - q_f) / G_f (eq. 18); exactly 1 while the wheel is airborne (tyre_contact = 1)"}
  - {name: tyre_load_rear,  vr: 306, type: Real, causality: output, variability: continuous, unit: "1",    start: 0.0, depends_on: [], description: "rear relative dynamic tyre load k_tr (z_ur - q_r) / G_r (eq. 18); exactly 1 while the wheel is airborne (tyre_contact = 1)"}
  - {name: z_s,             vr: 307, type: Real, causality: output, variability: continuous, unit: m,      start: 0.0, depends_on: [q_front, q_rear], description: "body heave at the CG"}
  - {name: phi,             vr: 308, type: Real, causality: output, variability: continuous, unit: rad,    start: 0.0, depends_on: [q_front, q_rear], description: "body pitch angle (z_sf = z_s - L_f phi, z_sr = z_s + L_r phi)"}
  - {name: wheel_lift_front, vr: 309, type: Real, causality: output, variability: continuous, unit: m, start: 0.0, depends_on: [],
     description: "max(0, z_uf - q_f - G_f/k_tf): front wheel height above tyre contact; > 0 = lift-off (linear tyre: tyre in tension)"}
  - {name: wheel_lift_rear,  vr: 310, type: Real, causality: output, variability: continuous, unit: m, start: 0.0, depends_on: [],
     description: "max(0, z_ur - q_r - G_r/k_tr): rear wheel height above tyre contact; > 0 = lift-off (linear tyre: tyre in tension)"}
  - {name: stop_deflection_front, vr: 311, type: Real, causality: output, variability: continuous, unit: m, start: 0.0, depends_on: [],
     description: "front travel beyond +-travel_limit (signed; 0 inside): bump-stop contact when nonzero"}
  - {name: stop_deflection_rear,  vr: 312, type: Real, causality: output, variability: continuous, unit: m, start: 0.0, depends_on: [],
     description: "rear travel beyond +-travel_limit (signed; 0 inside): bump-stop contact when nonzero"}
  - {name: contact_events, vr: 313, type: Integer, causality: output, variability: discrete, start: 0, depends_on: [],
     description: "number of contact-mode changes (lift-off, touch-down, bump-stop engage/release) located inside steps since initialization"}
