# yaml-language-server: $schema=scenario.schema.json
# seed 001 Tables 2-4: ISO 8608 random road classes B..E (iso_class 2..5) at 25 m/s, 10 s;
# RMS of body acceleration, travel ratio and tyre load ratio, passive vs the two SOF designs.
name: seed001_random
extends: base/quartercar.yaml
parameters:
  road: {profile: 3, seed: 1}
sweep:
  name: iso_class
  values: [2, 3, 4, 5]        # B, C, D, E
  targets: [road.iso_class]
# The paper's published normalized gains (seed 001 sec. 3) simulated as printed: physical
# K = u_max * K_normalized, u_max = 1500 N, on y = [z_s - z_u, dz_s, dz_u].
cases:
  paper_K_e:
    label: "paper K_e (full-frequency SOF, as printed)"
    parameters:
      ctrl: {"K[1,1]": 15253.05, "K[1,2]": -559.35, "K[1,3]": -689.1}    # 1500 * [10.1687, -0.3729, -0.4594]
  paper_K_f:
    label: "paper K_f (finite-frequency SOF, as printed)"
    parameters:
      ctrl: {"K[1,1]": 9995.55, "K[1,2]": -2335.05, "K[1,3]": -523.5}    # 1500 * [6.6637, -1.5567, -0.3490]
