"""The hand-written mutants of ``run_mutants.py`` (one line each; docs/mutation.md).

``set``: ``certificate`` (weakened certificate checks, issue "every certificate check is shown to
fail") or ``c`` (the C framework and blocks). ``old`` is the full text of the line without its
indentation (it must occur exactly once in ``file``), ``new`` its replacement, ``tests`` what
``pytest`` runs, ``block`` (C mutants) the block rebuilt first.
"""
from __future__ import annotations

_CERT_TESTS = ["tests/test_certificate_checks.py"]


def _cert(mid, file, old, new):
    return {"set": "certificate", "id": mid, "file": file, "old": old, "new": new,
            "tests": _CERT_TESTS}


S0, S1 = "synthesis/seed000.py", "synthesis/seed001.py"

MUTANTS = [
    # --- the seven weakenings listed in the issue (margins with the wrong sign, a bound relaxed
    # to 1.5x or 2x)
    _cert("s0_solver_margin_sign", S0,
          'cert.add("lmi_solver_form_margin", worst <= bound,',
          'cert.add("lmi_solver_form_margin", worst <= -bound,'),
    _cert("s0_published_relaxed_1.5", S0,
          'cert.add("lmi_published_form_definite", max(rel.values()) < -PUBLISHED_REL_MARGIN,',
          'cert.add("lmi_published_form_definite", max(rel.values()) < -PUBLISHED_REL_MARGIN / 1.5,'),
    _cert("s0_hinf_relaxed_2", S0,
          'cert.add("hinf_hamiltonian_le_gamma", pk_h <= gamma * (1 + gain_tol),',
          'cert.add("hinf_hamiltonian_le_gamma", pk_h <= 2 * gamma * (1 + gain_tol),'),
    _cert("s0_travel_relaxed_1.5", S0,
          'cert.add("sim_bump_travel", met["max_travel"] <= zmax,',
          'cert.add("sim_bump_travel", met["max_travel"] <= 1.5 * zmax,'),
    _cert("s1_lmi_margin_sign", S1,
          "tol = -LMI_FRACTION * so.EPS",
          "tol = LMI_FRACTION * so.EPS"),
    _cert("s1_band_relaxed_2", S1,
          'c.add("gain_design_band", bpk <= gamma * (1 + GAIN_RTOL),',
          'c.add("gain_design_band", bpk <= 2 * gamma * (1 + GAIN_RTOL),'),
    _cert("s1_agreement_relaxed_1.5", S1,
          'c.add("hinf_consistency", sweep <= hinf * (1 + CONSISTENCY_RTOL),',
          'c.add("hinf_consistency", sweep <= 1.5 * hinf * (1 + CONSISTENCY_RTOL),'),
    # --- one more for every other check (tolerances relaxed 1.5x, bounds 1.5x, a sense flipped)
    _cert("s0_status_any", S0,
          'cert.add("solver_status", sol["solver"]["status"] == "optimal",',
          'cert.add("solver_status", sol["solver"]["status"].startswith("optimal"),'),
    _cert("s0_k_rtol_1.5", S0,
          'cert.add("K_equals_NQinv", np.allclose(Kq, K, rtol=K_RTOL, atol=K_RTOL * np.abs(K).max()),',
          'cert.add("K_equals_NQinv", np.allclose(Kq, K, rtol=1.5 * K_RTOL, atol=1.5 * K_RTOL * np.abs(K).max()),'),
    _cert("s0_hurwitz_margin", S0,
          'ok = figs["max_real_part"] < -HURWITZ_MARGIN',
          'ok = figs["max_real_part"] < 0.01'),
    _cert("s0_hinf_tol_1.5", S0,
          'cert.add("hinf_hamiltonian_le_gamma", pk_h <= gamma * (1 + gain_tol),',
          'cert.add("hinf_hamiltonian_le_gamma", pk_h <= gamma * (1 + 1.5 * gain_tol),'),
    _cert("s0_sweep_relaxed_1.5", S0,
          'cert.add("hinf_sweep_le_gamma", pk_s <= gamma * (1 + gain_tol),',
          'cert.add("hinf_sweep_le_gamma", pk_s <= 1.5 * gamma * (1 + gain_tol),'),
    _cert("s0_agree_below_1.5", S0,
          "pk_s <= pk_h * (1 + AGREE_ABOVE) and pk_s >= pk_h * (1 - AGREE_BELOW),",
          "pk_s <= pk_h * (1 + AGREE_ABOVE) and pk_s >= pk_h * (1 - 1.5 * AGREE_BELOW),"),
    _cert("s0_agree_above_1.5", S0,
          "pk_s <= pk_h * (1 + AGREE_ABOVE) and pk_s >= pk_h * (1 - AGREE_BELOW),",
          "pk_s <= pk_h * (1 + 1.5 * AGREE_ABOVE) and pk_s >= pk_h * (1 - AGREE_BELOW),"),
    _cert("s0_force_relaxed_1.5", S0,
          'cert.add("sim_bump_force", met["max_u"] <= plant.limits["F_max"],',
          'cert.add("sim_bump_force", met["max_u"] <= 1.5 * plant.limits["F_max"],'),
    _cert("s0_energy_relaxed_1.5", S0,
          'cert.add("sim_energy_w_max_constraints", z2 <= Z2_MAX,',
          'cert.add("sim_energy_w_max_constraints", z2 <= 1.5 * Z2_MAX,'),
    _cert("s0_energy_u_relaxed_1.5", S0,
          'cert.add("sim_energy_w_u_force", uu <= plant.limits["F_max"],',
          'cert.add("sim_energy_w_u_force", uu <= 1.5 * plant.limits["F_max"],'),
    _cert("s1_status_any", S1,
          '''c.add("solver_status", status == "optimal", f"solver status '{status}'", status=status)''',
          '''c.add("solver_status", status.startswith("optimal"), f"solver status '{status}'", status=status)'''),
    _cert("s1_lmi_sense_flipped", S1,
          'worst[label] = float(ev[-1]) if sense == "<0" else float(-ev[0])',
          'worst[label] = float(ev[-1]) if sense == "<0" else float(-ev[-1])'),
    _cert("s1_lmi_empty_passes", S1,
          'c.add("lmi_rebuild_definite", bool(worst) and all(v <= tol for v in worst.values()),',
          'c.add("lmi_rebuild_definite", all(v <= tol for v in worst.values()),'),
    _cert("s1_cov_relaxed_1.5", S1,
          'c.add("change_of_variables", all(v <= COV_TOL for v in identities.values()),',
          'c.add("change_of_variables", all(v <= 1.5 * COV_TOL for v in identities.values()),'),
    _cert("s1_hurwitz_margin", S1,
          'c.add("closed_loop_hurwitz", figs["max_real_part"] < -cert.HURWITZ_MARGIN,',
          'c.add("closed_loop_hurwitz", figs["max_real_part"] < 0.01,'),
    _cert("s1_full_band_relaxed_1.5", S1,
          'c.add("gain_full_band", hinf <= gamma * (1 + GAIN_RTOL), "H-inf norm (Hamiltonian) <= gamma",',
          'c.add("gain_full_band", hinf <= 1.5 * gamma * (1 + GAIN_RTOL), "H-inf norm (Hamiltonian) <= gamma",'),
    _cert("s1_travel_relaxed_1.5", S1,
          'okb = all(s["travel_ratio"] <= BUMP_LIMIT and s["tyre_load_ratio"] < BUMP_LIMIT',
          'okb = all(s["travel_ratio"] <= 1.5 * BUMP_LIMIT and s["tyre_load_ratio"] < BUMP_LIMIT'),
    _cert("s1_tyre_relaxed_1.5", S1,
          'okb = all(s["travel_ratio"] <= BUMP_LIMIT and s["tyre_load_ratio"] < BUMP_LIMIT',
          'okb = all(s["travel_ratio"] <= BUMP_LIMIT and s["tyre_load_ratio"] < 1.5 * BUMP_LIMIT'),
    _cert("s1_force_relaxed_1.5", S1,
          'and s["u_peak_N"] <= BUMP_LIMIT * u_max for s in sims.values())',
          'and s["u_peak_N"] <= 1.5 * BUMP_LIMIT * u_max for s in sims.values())'),
]


# --- C: the framework and the blocks (the block is rebuilt first, then its tests run)
FW, PWL, LA = ("models/framework/framework.c", "models/framework/pwl.c",
               "models/framework/linalg.c")
_FW_TESTS = ["tests/test_fmi_framework.py"]
_CTRL_TESTS = ["tests/test_controller.py", "tests/test_nonlinear_controller.py"]


def _c(mid, file, block, old, new, tests):
    return {"set": "c", "id": mid, "file": file, "block": block, "old": old, "new": new,
            "tests": tests}


MUTANTS += [
    # framework: time, step checks (every block links it; QuarterCar is rebuilt and tested)
    _c("fw_time_accumulated", FW, "QuarterCar",
       "m->time = t + h; /* from the master's communication point: no accumulated rounding */",
       "m->time = m->time + h;", _FW_TESTS),
    _c("fw_time_check_loose", FW, "QuarterCar",
       "if (fabs(t - m->time) > tolerance(m->time))",
       "if (fabs(t - m->time) > 1.0)", _FW_TESTS),
    _c("fw_stop_time_ignored", FW, "QuarterCar",
       "if (m->stopTimeDefined && t + h > m->stopTime + tolerance(m->stopTime))",
       "if (0 && m->stopTimeDefined && t + h > m->stopTime + tolerance(m->stopTime))", _FW_TESTS),
    _c("fw_zero_step_accepted", FW, "QuarterCar",
       "if (!isfinite(h) || !(h > 0.0))",
       "if (!isfinite(h) || !(h >= 0.0))", _FW_TESTS),
    # framework: the exact ZOH map and its cache, the event location
    _c("la_one_squaring_short", LA, "QuarterCar",
       "for (; s > 0; s--) {", "for (; s > 1; s--) {", ["tests/test_linalg.py"]),
    _c("pwl_cache_ignores_h", PWL, "QuarterCar",
       "if (!(*c->h_cached > 0.0) || fabs(h - *c->h_cached) > PWL_H_REL_TOL * h) {",
       "if (!(*c->h_cached > 0.0)) {", ["tests/test_quartercar.py", "tests/test_fmi_framework.py"]),
    _c("pwl_no_illinois", PWL, "QuarterCar",
       "if (side == 1) flo *= 0.5; /* Illinois: halve the retained end */",
       "if (side == 1) flo *= 1.0;", ["tests/test_nonlinear_quartercar.py"]),
    # QuarterCar equations and outputs
    _c("qc_damping_sign", "models/QuarterCar/model.c", "QuarterCar",
       "A[1][0] = -ks / ms;   A[1][1] = -cs / ms;   A[1][3] = cs / ms;   B[1][1] = 1.0 / ms;",
       "A[1][0] = -ks / ms;   A[1][1] = -cs / ms;   A[1][3] = -cs / ms;   B[1][1] = 1.0 / ms;",
       ["tests/test_quartercar.py"]),
    _c("qc_body_acc_mass", "models/QuarterCar/model.c", "QuarterCar",
       "d->body_acc = F / d->m_s;", "d->body_acc = F / d->m_u;", ["tests/test_quartercar.py"]),
    _c("qc_tyre_load_norm", "models/QuarterCar/model.c", "QuarterCar",
       "d->tyre_load_ratio = d->airborne ? 1.0 : d->k_u * x[2] / static_load(d);",
       "d->tyre_load_ratio = d->airborne ? 1.0 : d->k_u * x[2] / (d->m_s * d->g);",
       ["tests/test_quartercar.py"]),
    _c("qc_z_s_reference", "models/QuarterCar/model.c", "QuarterCar",
       "d->z_s = x[0] + d->z_u;", "d->z_s = x[0] + d->z_r;", ["tests/test_quartercar.py"]),
    # HalfCar
    _c("hc_rear_unsprung_mass", "models/HalfCar/model.c", "HalfCar",
       "c.a5 = 1.0 / d->m_ur;", "c.a5 = 1.0 / d->m_uf;", ["tests/test_halfcar.py"]),
    _c("hc_pitch_sign", "models/HalfCar/model.c", "HalfCar",
       "d->phi_ddot = (-d->L_f * F_f + d->L_r * F_r) / d->I_s;",
       "d->phi_ddot = (d->L_f * F_f + d->L_r * F_r) / d->I_s;", ["tests/test_halfcar.py"]),
    # Road
    _c("road_rear_ahead", "models/Road/model.c", "Road",
       "profile_at(d, t - d->t_delay, &d->q_rear, &d->dq_rear); /* seed 000 eq. (2) */",
       "profile_at(d, t + d->t_delay, &d->q_rear, &d->dq_rear);", ["tests/test_road.py"]),
    _c("road_velocity_right_limit", "models/Road/model.c", "Road",
       "if (t > t0 + tol && t <= b1 + tol) *dq = slope;",
       "if (t >= t0 - tol && t <= b1 + tol) *dq = slope;", ["tests/test_road.py"]),
    _c("road_sine_velocity", "models/Road/model.c", "Road",
       "*dq = (s > on_break_tol(t)) ? d->sine_amplitude * w * cos(w * s) : 0.0;",
       "*dq = (s > on_break_tol(t)) ? d->sine_amplitude * w * sin(w * s) : 0.0;", ["tests/test_road.py"]),
    _c("road_iso_phase_half", "models/Road/model.c", "Road",
       "d->phase[j] = TWO_PI * uniform01(&d->rng_state);",
       "d->phase[j] = 0.5 * TWO_PI * uniform01(&d->rng_state);", ["tests/test_road.py"]),
    # Controller (static map and the actuator lag)
    _c("ctrl_saturation_sign", "models/Controller/model.c", "Controller",
       "if (s > d->u_max) s = d->u_max;", "if (s > d->u_max) s = -d->u_max;",
       _CTRL_TESTS),
    _c("ctrl_lag_decay", "models/Controller/model.c", "Controller",
       "d->u_lag[i] = c + (d->u_lag[i] - c) * decay; /* exact for c held over [t, t+h] */",
       "d->u_lag[i] = c + (d->u_lag[i] - c) * (1.0 - decay);", _CTRL_TESTS),
    _c("ctrl_unsat_sign", "models/Controller/model.c", "Controller",
       "if (unsat) *unsat = s;", "if (unsat) *unsat = -s;", _CTRL_TESTS),
    # HubMotor
    _c("motor_eccentric_gap", "models/HubMotor/model.c", "HubMotor",
       "d->ecc = d->gap0 * d->e_r;                                  /* seed 000 sec. 4.2 */",
       "d->ecc = 0.5 * d->gap0 * d->e_r;", ["tests/test_hubmotor.py"]),
]


# --- Python: mutmut survivors whose killing tests are outside its (fast) selection, checked here
_FMI3 = ["tests/test_orchestrator_fmi3.py"]


def _py(mid, file, old, new, tests):
    return {"set": "python", "id": mid, "file": file, "old": old, "new": new, "tests": tests}


MUTANTS += [
    _py("py_fmi3_op_offset", "orchestrator/master.py",
        "return kind + (fmiapi.OP_FMI3 if v == 3 else 0)", "return kind", _FMI3),
    _py("py_fmi3_program_versions", "orchestrator/master.py",
        'pr = _Program(getattr(i, "fmi_version", 2) for i in plan.instances)',
        "pr = _Program(2 for i in plan.instances)", _FMI3),
    _py("py_fmi3_plan_version", "orchestrator/plan.py",
        "infos[n].fmi_version)", ")", _FMI3),
]
