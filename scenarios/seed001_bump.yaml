# yaml-language-server: $schema=scenario.schema.json
# seed 001 Figs. 3-4: bump road of eq. (35), h = 0.05 m, L = 5 m, V = 25 m/s,
# "0 <= t <= 5 s" (a train of 25 bumps), passive vs full-frequency vs finite-frequency SOF.
name: seed001_bump
extends: base/quartercar.yaml
parameters:
  road: {profile: 2, cosine_height: 0.05, cosine_length: 5.0, cosine_count: 25, cosine_t_start: 0.0}
experiment: {stop: 6.0}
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
