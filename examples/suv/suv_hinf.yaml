# A mid-size electric SUV with in-wheel motors: the half car of docs/design-your-own.md.
name: suv_hinf
description: "1450 kg SUV half car, in-wheel motors, 3000 N actuators: H-inf state feedback"
plant:
  model: HalfCar
  parameters:
    m_s:  {value: 1450, unit: kg}      # sprung mass (half car: the whole body)
    I_s:  {value: 2300, unit: kg.m2}   # pitch inertia, radius of gyration 1.26 m
    m_uf: {value: 85, unit: kg}        # wheel, tyre, brake and hub motor
    m_ur: {value: 85, unit: kg}
    L_f:  {value: 1.35, unit: m}       # CG to front axle (wheelbase 2.9 m)
    L_r:  {value: 1.55, unit: m}
    k_sf: {value: 52000, unit: N/m}    # 1.30 Hz front ride frequency
    k_sr: {value: 56000, unit: N/m}    # 1.45 Hz rear (flat ride)
    c_sf: {value: 3200, unit: N.s/m}   # damping ratio 0.25
    c_sr: {value: 3100, unit: N.s/m}
    k_tf: {value: 280000, unit: N/m}   # SUV tyre
    k_tr: {value: 280000, unit: N/m}
method:
  name: sf_hinf_peak
  kappa: 2.0
  w_max: 1.0e-3
  w_u: 0.05                 # energy bound of (25); 0.042 (seed 000) needs 3152 N here
  body_weight: 1.75
constraints:
  actuator_force: {value: 3000, unit: N}
  travel_front: {value: 0.12, unit: m}
  travel_rear: {value: 0.12, unit: m}
  tyre_load: 1.0
certificate:
  speeds: {start: 10, stop: 60, step: 2, unit: km/h}
