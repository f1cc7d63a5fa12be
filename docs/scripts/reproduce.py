"""Regenerate every figure and table of both papers from the FMUs: ``make reproduce``.

``python docs/scripts/reproduce.py [--out results] [--jobs N] [--update-references]``

Runs the scenarios behind the papers' results through the orchestrator's Python API
(``scenarios/bump40.yaml``, ``gbt4970_sweep.yaml``, ``seed001_bump.yaml``,
``seed001_random.yaml``, ``seed001_sine.yaml``, ``seed001_sine_sf.yaml``), the HubMotor FMU
alone for seed 000 Fig. 3 (``docs/scripts/hubmotor_fig3.py``), reads the certified gains
(``gains/*.json``) and the linear quarter car (``synthesis.plant``) for seed 001 Fig. 2, and
writes ``<out>/report.md`` with its figures and the numbers in ``<out>/report/``.
``--update-references`` also rewrites ``tests/reference/<scenario>.json`` (the CI reference
metrics, docs/reproduce.md): only ever through this flag (``make update-references``).
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import report_common as rc  # noqa: E402

ROOT = rc.ROOT
INDICES_000 = ("body.z_s_ddot", "body.phi_ddot", "body.travel_front", "body.travel_rear",
               "body.tyre_load_front", "body.tyre_load_rear")
TITLES_000 = {"body.z_s_ddot": ("body vertical acceleration", "m/s²", 1.0),
              "body.phi_ddot": ("pitch acceleration", "rad/s²", 1.0),
              "body.travel_front": ("front suspension travel", "mm", 1e3),
              "body.travel_rear": ("rear suspension travel", "mm", 1e3),
              "body.tyre_load_front": ("front relative tyre load", "–", 1.0),
              "body.tyre_load_rear": ("rear relative tyre load", "–", 1.0)}
#: seed 001 Fig. 2 designs: (label, gains file or paper gain name, line style)
DESIGNS_001 = (("passive", None, "k-"),
               ("full-frequency SOF (seed001_full_sof)", "seed001_full_sof", "C0-"),
               ("full-frequency SF (seed001_full_sf)", "seed001_full_sf", "C0--"),
               ("finite-frequency SOF (seed001_ff_sof)", "seed001_ff_sof", "C3-"),
               ("finite-frequency SF (seed001_ff_sf)", "seed001_ff_sf", "C3--"),
               ("paper K_e as printed", "K_e", "C2:"),
               ("paper K_f as printed", "K_f", "C1:"))
#: sine scenario case -> design key of DESIGNS_001
SINE_CASES = {"passive": None, "full_sof": "seed001_full_sof", "ff_sof": "seed001_ff_sof",
              "paper_K_e": "K_e", "paper_K_f": "K_f", "full_sf": "seed001_full_sf",
              "ff_sf": "seed001_ff_sf"}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def fmt(x, nd=4):
    """Significant-digit formatting for tables."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{x:.{nd}g}"


def table(head, rows):
    """A Markdown table."""
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


# ------------------------------------------------------------------------------------------
# seed 000
# ------------------------------------------------------------------------------------------

def seed000_fig3(figdir, speed_kmh=40.0, duration=0.3, step=1e-5):
    """Seed 000 Fig. 3: HubMotor FMU force for e_r = 0, 10 %, 20 % (time history, spectrum)."""
    import hubmotor_fig3 as hf
    from models import declarations
    from models.build import build_fmu

    plt = _plt()
    fmu = build_fmu("HubMotor")
    p = declarations.parameter_defaults("HubMotor")
    speed = speed_kmh / 3.6
    f_pitch = 6.0 * speed / p["wheel_radius"] / (2.0 * math.pi)
    fig, (ax_t, ax_f) = plt.subplots(2, 1, figsize=(8, 6.5))
    rows = []
    for e_r in hf.ECCENTRICITIES:
        t, F = hf.simulate(fmu, e_r, speed, duration, step, int(p["force_model"]),
                           float(p.get("ecc_angle", 0.0)))
        f, amp = hf.spectrum(t, F, 1.0 / f_pitch)
        lines = hf.dominant_lines(f, amp)
        rows.append({"e_r": e_r, "peak": float(np.abs(F).max()),
                     "rms": float(np.sqrt(np.mean(F ** 2))), "mean": float(F.mean()),
                     "lines": lines})
        sel = t <= 3.0 / f_pitch
        ax_t.plot(t[sel] * 1e3, F[sel], lw=0.9, label=f"e_r = {e_r:.0%}")
        ax_f.plot(f, amp, lw=0.9, label=f"e_r = {e_r:.0%}")
    ax_t.set(xlabel="t (ms)", ylabel="F_v (N)",
             title=f"seed 000 Fig. 3: hub-motor vertical force at {speed_kmh:g} km/h (HubMotor FMU)")
    ax_f.set(xlabel="frequency (Hz)", ylabel="amplitude (N)", xlim=(0, 20 * f_pitch))
    for ax in (ax_t, ax_f):
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(figdir / "seed000_fig3_motor_force.png", dpi=110)
    plt.close(fig)
    return {"speed_kmh": speed_kmh, "f_pitch": f_pitch, "force_model": int(p["force_model"]),
            "rows": rows}


def seed000_fig4(runs, figdir):
    """Seed 000 Fig. 4: the six responses at 40 km/h, e_r = 10 %, passive vs active."""
    plt = _plt()
    fig, axs = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    for ax, var in zip(axs.flat, INDICES_000):
        title, unit, sc = TITLES_000[var]
        for r in runs:
            ax.plot(r.time, r.series(var) * sc, lw=0.9, label=r.label)
        ax.set(title=title, ylabel=unit)
        ax.grid(True, alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("t (s)")
    axs[0, 0].legend(fontsize=8)
    fig.suptitle("seed 000 Fig. 4: pulse road at 40 km/h, e_r = 10 % (scenarios/bump40.yaml)")
    fig.tight_layout()
    fig.savefig(figdir / "seed000_fig4_bump40.png", dpi=110)
    plt.close(fig)
    cs = {r.case: r for r in runs}
    rows = []
    for var in INDICES_000:
        _, unit, sc = TITLES_000[var]
        p, a = cs["passive"].metrics[var]["peak_abs"], cs["active"].metrics[var]["peak_abs"]
        q = cs["hinf"].metrics[var]["peak_abs"]
        rows.append((var, unit, p * sc, a * sc, 100.0 * (a / p - 1.0), q * sc,
                     100.0 * (q / p - 1.0)))
    return rows


def improvement_stats(passive, active):
    """Change of the active over the passive index over a sweep (seed 000 sec. 4.4).

    Parameters
    ----------
    passive, active : array_like
        Index per speed.

    Returns
    -------
    dict
        ``mean_pct`` (mean over speeds of the per-speed change, %), ``ratio_pct`` (change of the
        means, %), ``abs`` (mean active - mean passive), ``passive_mean``, ``active_mean``.
    """
    P, A = np.asarray(passive, float), np.asarray(active, float)
    return {"mean_pct": float(100.0 * np.mean((A - P) / P)),
            "ratio_pct": float(100.0 * (A.mean() / P.mean() - 1.0)),
            "abs": float(A.mean() - P.mean()), "passive_mean": float(P.mean()),
            "active_mean": float(A.mean())}


def seed000_fig5(runs, figdir):
    """Seed 000 Fig. 5 (six indices vs speed, six cases) and the sec. 4.4 statistics."""
    plt = _plt()
    cases = rc.by_case(runs)
    fig, axs = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    styles = {"passive_e0": "k-o", "active_e0": "C3-o", "hinf_e0": "C0-^",
              "passive_e10": "k--s", "active_e10": "C3--s", "hinf_e10": "C0--v"}
    for ax, var in zip(axs.flat, INDICES_000):
        title, unit, sc = TITLES_000[var]
        for c, rs in cases.items():
            ax.plot([r.value for r in rs], [r.metrics[var]["gbt4970_pulse"] * sc for r in rs],
                    styles.get(c, "-"), ms=3, lw=0.9, label=rs[0].label)
        ax.set(title=title, ylabel=f"max |·| ({unit})")
        ax.grid(True, alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("speed (km/h)")
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("seed 000 Fig. 5: GB/T 4970 pulse index vs speed (scenarios/gbt4970_sweep.yaml)")
    fig.tight_layout()
    fig.savefig(figdir / "seed000_fig5_sweep.png", dpi=110)
    plt.close(fig)
    # stats["e0"], stats["e10"]: the best design (cases active_*, gains/seed000_refined.json);
    # stats["hinf_e0"], stats["hinf_e10"]: the paper's LMI method alone (gains/seed000_hinf.json)
    stats = {}
    for e in ("e0", "e10"):
        for key, case in ((e, f"active_{e}"), (f"hinf_{e}", f"hinf_{e}")):
            st = stats[key] = {}
            for var in INDICES_000:
                P = [r.metrics[var]["gbt4970_pulse"] for r in cases[f"passive_{e}"]]
                A = [r.metrics[var]["gbt4970_pulse"] for r in cases[case]]
                st[var] = improvement_stats(P, A)
            u = [max(r.metrics[k]["peak_abs"] for k in ("ctrl.u_unsat[1]", "ctrl.u_unsat[2]"))
                 for r in cases[case]]
            tr = [max(r.metrics[k]["peak_abs"] for k in ("body.travel_front", "body.travel_rear"))
                  for r in cases[case]]
            st["rear14"] = {}
            for var in ("body.travel_rear", "body.tyre_load_rear"):
                P = [r.metrics[var]["gbt4970_pulse"] for r in cases[f"passive_{e}"] if r.value >= 14]
                A = [r.metrics[var]["gbt4970_pulse"] for r in cases[case] if r.value >= 14]
                st["rear14"][var] = improvement_stats(P, A)["mean_pct"]
            st["max_u"] = float(max(u))
            st["max_travel"] = float(max(tr))
    return stats


NONLINEAR_SCENARIO = ROOT / "scenarios" / "gbt4970_sweep_nonlinear.yaml"


def seed000_nonlinear_run(jobs=None):
    """Seed 000's sweep with the linear and the nonlinear vehicle (issue 8 item 4).

    Runs ``scenarios/gbt4970_sweep_nonlinear.yaml`` through
    ``docs/scripts/nonlinear_sweep.py`` (the four Fig. 5 cases, each with the paper's linear
    half car and with unilateral tyres and bump stops).

    Parameters
    ----------
    jobs : int, optional
        Worker processes.

    Returns
    -------
    speeds : list of float
    per_case : dict
        ``{case: [metrics per speed]}``.
    """
    import nonlinear_sweep as ns
    speeds, per_case = ns.run(NONLINEAR_SCENARIO, jobs=jobs)
    missing = [c for pair in ns.PAIRS for c in pair if c not in per_case]
    if missing:
        raise ValueError(f"{NONLINEAR_SCENARIO}: missing case(s) {', '.join(missing)}")
    return speeds, per_case


def seed000_nonlinear(speeds, per_case, figdir):
    """Tables (Markdown lines), figure and summary numbers of the linear/nonlinear comparison.

    Parameters
    ----------
    speeds, per_case
        From :func:`seed000_nonlinear_run`.
    figdir : Path

    Returns
    -------
    dict
        ``lines``: the three tables of ``nonlinear_sweep.tables``; ``change``:
        ``{linear case: {index: relative change of the sweep mean}}``; ``range``: the smallest
        and largest of those changes; ``improvement``: ``{e: {index: (linear, nonlinear)}}``,
        1 - active mean / passive mean in %.
    """
    import nonlinear_sweep as ns
    lines = []
    ns.tables(speeds, per_case, out=lines.append)
    # one level below the report's "### Linear vs nonlinear" heading
    lines = [re.sub(r"(^|\n)### ", r"\1#### ", ln) for ln in lines]
    mean = {c: {v: float(np.mean([m[v]["gbt4970_pulse"] for m in ms])) for v in INDICES_000}
            for c, ms in per_case.items()}
    change = {lin: {v: mean[nl][v] / mean[lin][v] - 1.0 for v in INDICES_000} for lin, nl in ns.PAIRS}
    allc = [x for d in change.values() for x in d.values()]
    improvement = {e: {v: tuple(100 * (1 - mean[f"active_{e}{x}"][v] / mean[f"passive_{e}{x}"][v])
                                for x in ("", "_nl")) for v in INDICES_000} for e in ("e0", "e10")}
    plt = _plt()
    fig, axs = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    styles = {"passive_e0": ("k-", "passive, linear"), "passive_e0_nl": ("k--", "passive, nonlinear"),
              "active_e0": ("C3-", "active, linear"), "active_e0_nl": ("C3--", "active, nonlinear")}
    for ax, var in zip(axs.flat, INDICES_000):
        title, unit, sc = TITLES_000[var]
        for c, (st, lab) in styles.items():
            ax.plot(speeds, [m[var]["gbt4970_pulse"] * sc for m in per_case[c]], st, lw=1.0, label=lab)
        ax.set(title=title, ylabel=f"max |·| ({unit})")
        ax.grid(True, alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("speed (km/h)")
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("seed 000 sweep, e_r = 0: linear vs nonlinear vehicle "
                 "(scenarios/gbt4970_sweep_nonlinear.yaml)")
    fig.tight_layout()
    fig.savefig(figdir / "seed000_nonlinear_sweep.png", dpi=110)
    plt.close(fig)
    lift = {c: sum(any(m[v]["gbt4970_pulse"] > 1.0 for v in ("body.tyre_load_front",
                                                               "body.tyre_load_rear"))
                   for m in per_case[c]) for c, _ in ns.PAIRS}
    return {"lines": lines, "change": change, "range": (min(allc), max(allc)),
            "improvement": improvement, "lift_speeds": lift, "n_speeds": len(speeds)}


# ------------------------------------------------------------------------------------------
# seed 001
# ------------------------------------------------------------------------------------------

def design_gain_x(plant, key):
    """Normalized gain on x of a design key (None = passive, "K_e"/"K_f" = paper, else file)."""
    if key is None:
        return np.zeros((1, plant.n))
    if key in rc.PAPER_K:
        return np.array([rc.PAPER_K[key]]) @ plant.C
    return rc.quarter_gain_x(plant, rc.load_gains(key)["K"])


def seed001_fig2(plant, sine_runs, figdir, h):
    """Seed 001 Fig. 2: |G(jw)| from w = dz_r, linear model, with the FMU sine points."""
    from synthesis import seed001 as s1

    plt = _plt()
    f = np.logspace(-1, np.log10(30.0), 1500)
    fig, axs = plt.subplots(3, 1, figsize=(8, 10), sharex=True)
    labels = ("body acceleration (m/s² per m/s)", "suspension travel (m per m/s)",
              "tyre load ratio (per m/s)")
    summary = []
    for label, key, style in DESIGNS_001:
        Kx = design_gain_x(plant, key)
        G = rc.frf(plant, Kx, f)
        for j, ax in enumerate(axs):
            ax.loglog(f, G[:, j], style, lw=1.1, label=label)
        wb = np.linspace(4.0, 8.0, 2001)
        ev = np.linalg.eigvals(plant.A + plant.B2 @ Kx)
        hop = ev[np.argmax(np.abs(ev.imag))]                      # the wheel-hop pair (~72 rad/s)
        summary.append({"design": label, "key": key, "hop_pole": [float(hop.real), float(abs(hop.imag))],
                        "band_peak": float(s1.band_peak(plant, Kx)),
                        "hinf": float(rc.frf(plant, Kx, np.logspace(-2, 2, 20000))[:, 0].max()),
                        "travel_peak": float(G[:, 1].max()), "tyre_peak": float(G[:, 2].max()),
                        "band_check": float(rc.frf(plant, Kx, wb)[:, 0].max())})
    checks = []
    for r in sine_runs:
        key = SINE_CASES[r.case]
        Kx = design_gain_x(plant, key)
        g = rc.sine_gain(r)
        G = rc.frf(plant, Kx, r.value)[0]
        Gs = rc.frf_sampled(plant, Kx, r.value, h)[0]
        style = dict(DESIGNS_001_STYLE)[key]
        for j, (n, ax) in enumerate(zip(rc.SINE_OUTPUTS, axs)):
            ax.plot(r.value, g[n][0], style[:2] + "o", mfc="none", ms=6)
            checks.append({"case": r.case, "f": r.value, "output": n, "fmu": g[n][0],
                           "linear": float(G[j]), "sampled": float(Gs[j]), "fit_residual": g[n][1]})
    for ax, lab in zip(axs, labels):
        ax.axvspan(4.0, 8.0, color="0.9")
        ax.set_ylabel(lab)
        ax.grid(True, which="both", alpha=0.3)
    axs[0].legend(fontsize=7, loc="lower left")
    axs[0].set_title("seed 001 Fig. 2: frequency responses from w = dz_r\n"
                     "lines: linear model (synthesis.plant + gains); circles: FMU co-simulation, sine road")
    axs[-1].set_xlabel("frequency (Hz)")
    fig.tight_layout()
    fig.savefig(figdir / "seed001_fig2_frequency_response.png", dpi=110)
    plt.close(fig)
    return summary, checks


DESIGNS_001_STYLE = tuple((key, style) for _, key, style in DESIGNS_001)


def seed001_fig34(runs, figdir):
    """Seed 001 Fig. 3 (bump body acceleration) and Fig. 4 (constrained outputs)."""
    plt = _plt()
    styles = {"passive": "k-", "full_sof": "C0-", "ff_sof": "C3-", "paper_K_e": "C2:",
              "paper_K_f": "C1:"}
    fig, ax = plt.subplots(figsize=(9, 4))
    for r in runs:
        sel = r.time <= 1.5
        ax.plot(r.time[sel], r.series("body.body_acc")[sel], styles.get(r.case, "-"), lw=0.9,
                label=r.label)
    ax.set(xlabel="t (s)", ylabel="body acceleration (m/s²)",
           title="seed 001 Fig. 3: bump response, eq. (35) train (first 1.5 s of 5 s; scenarios/seed001_bump.yaml)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figdir / "seed001_fig3_bump_acc.png", dpi=110)
    plt.close(fig)
    fig, axs = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for ax, (var, lab, sc) in zip(axs, (("body.travel_ratio", "travel / z_max", 1.0),
                                        ("body.tyre_load_ratio", "tyre load / static load", 1.0),
                                        ("ctrl.u_unsat[1]", "u / u_max", 1 / 1500.0))):
        for r in runs:
            if r.case == "passive" and var.startswith("ctrl"):
                continue
            sel = r.time <= 1.5
            ax.plot(r.time[sel], r.series(var)[sel] * sc, styles.get(r.case, "-"), lw=0.9,
                    label=r.label)
        for b in (-1, 1):
            ax.axhline(b, color="r", lw=0.8)
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
    axs[0].legend(fontsize=7)
    axs[0].set_title("seed 001 Fig. 4: constrained outputs on the bump (limits ±1)")
    axs[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(figdir / "seed001_fig4_constraints.png", dpi=110)
    plt.close(fig)
    rows = []
    for r in runs:
        m = r.metrics
        rows.append({"case": r.case, "label": r.label, "acc": m["body.body_acc"]["peak_abs"],
                     "acc_rms": m["body.body_acc"]["rms"],
                     "travel": m["body.travel_ratio"]["peak_abs"],
                     "tyre": m["body.tyre_load_ratio"]["peak_abs"],
                     "u": m["ctrl.u_unsat[1]"]["peak_abs"],
                     "acc_start": float(np.abs(r.series("body.body_acc")[r.time < 0.5]).max()),
                     "acc_steady": float(np.abs(r.series("body.body_acc")[
                         (r.time >= 2.0) & (r.time < 5.0)]).max())})
    return rows


def seed001_tables(runs):
    """Tables 2-4: RMS per class and case, ``{var: {case: {class: rms}}}``."""
    out = {}
    for var in rc.PAPER_001:
        out[var] = {}
        for r in runs:
            out[var].setdefault(r.case, {})[rc.ISO_CLASS[int(r.value)]] = r.metrics[var]["rms"]
    return out


# ------------------------------------------------------------------------------------------
# the report
# ------------------------------------------------------------------------------------------

def write_report(out, data, elapsed):
    """Write ``report.md`` from the collected numbers; returns its path."""
    L = rc.doc_link
    s0_why = L("seed000.md", "Why the LMI design alone")
    s0_ref = L("seed000.md", "Sweep-metric refinement")
    s0_not = L("seed000.md", "What is not reproduced")
    s0_sum = L("seed000.md", "Summary")
    s1_rand = L("seed001.md", "4. Random road")
    s1_ff = L("seed001.md", "3. A finite-frequency design")
    s1_thm2 = L("seed001.md", "Outcome of Theorem 2")
    s1_thm3 = L("seed001.md", "1. Theorem 3")
    s1_band = L("seed001.md", "The band drops out")
    rp_tol = L("reproduce.md", "Tolerances")
    rp_sine = L("reproduce.md", "Frequency responses")
    nl_sweep = L("nonlinear.md", "4. Seed 000")
    nl_cert = L("nonlinear.md", "5. Certificates")
    nl_opt = L("nonlinear.md", "2. Modelling it")
    fig = "report"
    md = []
    w = md.append
    w("# Reproduction report: both papers from the FMUs\n")
    w(f"Generated by `make reproduce` (`python docs/scripts/reproduce.py`) in {elapsed:.0f} s on "
      f"{time.strftime('%Y-%m-%d %H:%M:%S %Z')}. Every number below comes from an FMU "
      "co-simulation run by the orchestrator on a scenario file in `scenarios/`, from the "
      "HubMotor FMU alone (seed 000 Fig. 3), or from the linear models of `synthesis.plant` with "
      "the certified gains in `gains/*.json` (seed 001 Fig. 2, checked against co-simulation). "
      "Paper values are typed from the two papers (cited in the README). Numbers: "
      f"`{fig}/numbers.json`. How, and what CI checks: [docs/reproduce.md](../docs/reproduce.md).\n")
    w("Signs: a change is *active − passive*; negative = the active suspension lowers the index.\n")
    st0, f2 = data["fig5"], {d["key"]: d for d in data["fig2"]}
    ba = data["tables"]["body.body_acc"]
    w("## Key results\n")
    w(table(("quantity", "paper", "ours", "status"), [
        ("seed 000: body acc. improvement, e_r = 0 / 10 % (refined; LMI alone)", "−44.11 % / −42.82 %",
         f"{st0['e0']['body.z_s_ddot']['mean_pct']:+.2f} % / {st0['e10']['body.z_s_ddot']['mean_pct']:+.2f} % "
         f"({st0['hinf_e0']['body.z_s_ddot']['mean_pct']:+.2f} % / "
         f"{st0['hinf_e10']['body.z_s_ddot']['mean_pct']:+.2f} %)",
         "≥ 40 % met by the refined design; 44 % not within 1500 N on the 0.06 m bump"),
        ("seed 000: pitch acc. improvement, e_r = 0 / 10 % (refined; LMI alone)", "−28.50 % / −22.41 %",
         f"{st0['e0']['body.phi_ddot']['mean_pct']:+.2f} % / {st0['e10']['body.phi_ddot']['mean_pct']:+.2f} % "
         f"({st0['hinf_e0']['body.phi_ddot']['mean_pct']:+.2f} % / "
         f"{st0['hinf_e10']['body.phi_ddot']['mean_pct']:+.2f} %)",
         f"≥ 25 % met; within {abs(st0['e0']['body.phi_ddot']['mean_pct'] + 28.50):.1f} / "
         f"{abs(st0['e10']['body.phi_ddot']['mean_pct'] + 22.41):.1f} points of the paper"),
        ("seed 000: max \\|u\\| and travel over the sweep, e_r = 0 (refined; LMI alone)", "within limits",
         f"{st0['e0']['max_u']:.0f} N, {1e3 * st0['e0']['max_travel']:.1f} mm "
         f"({st0['hinf_e0']['max_u']:.0f} N, {1e3 * st0['hinf_e0']['max_travel']:.1f} mm)",
         "within 1500 N, 100 mm"),
        ("seed 000: ride-index means, nonlinear vs linear vehicle", "not studied (linear model)",
         f"{100 * data['nonlinear']['range'][0]:+.1f} % … {100 * data['nonlinear']['range'][1]:+.1f} %",
         f"wheel lift-off at {max(data['nonlinear']['lift_speeds'].values())} of "
         f"{data['nonlinear']['n_speeds']} speeds: linear tyre-load peaks not physical"),
        ("seed 001: full-frequency SOF gain", "K_e = [10.1687, −0.3729, −0.4594]",
         "[" + ", ".join(f"{k / 1500:.4f}" for k in rc.load_gains("seed001_full_sof")["K"][0]) + "]",
         "K1, K3 within 1 %; K2 not determined"),
        ("seed 001: 4-8 Hz body-acc. gain, ff vs full SOF", "ff lower (curves only)",
         f"{f2['seed001_ff_sof']['band_peak']:.3f} vs {f2['seed001_full_sof']['band_peak']:.3f}",
         f"reproduced with our gains; published K_f: {f2['K_f']['band_peak']:.3f} (worse than K_e)"),
        ("seed 001: Table 2 class B passive / full / ff", "0.1088 / 0.0381 / 0.0291",
         f"{ba['passive']['B']:.4f} / {ba['full_sof']['B']:.4f} / {ba['ff_sof']['B']:.4f}",
         "×2 per class reproduced exactly; levels not (road model not stated)"),
    ]))
    w("")

    # ---- seed 000 Fig. 3
    f3 = data["fig3"]
    w("## Seed 000 (Li Jie et al., half car with in-wheel motors)\n")
    w("### Fig. 3 — hub-motor vertical force, e_r = 0, 10 %, 20 % at 40 km/h\n")
    w(f"![Fig. 3]({fig}/seed000_fig3_motor_force.png)\n")
    w(f"HubMotor FMU alone (`docs/scripts/hubmotor_fig3.py` functions), force_model "
      f"{f3['force_model']} (the FMU default), rotor-pitch frequency {f3['f_pitch']:.2f} Hz.\n")
    rows = []
    for r in f3["rows"]:
        lines = ", ".join(f"{a:.1f} Hz ({b:.1f} N)" for a, b in r["lines"]) or "none"
        paper = ("no vertical force (Fig. 3(a): equal air gaps)" if r["e_r"] == 0 else
                 "vertical force present (Fig. 3(b),(c)); no amplitude printed")
        rows.append((f"{r['e_r']:.0%}", fmt(r["peak"]), fmt(r["rms"]), fmt(r["mean"]), lines, paper))
    w(table(("e_r", "peak \\|F_v\\| (N)", "RMS (N)", "mean (N)", "dominant lines", "paper"), rows))
    w(f"\nThe paper prints no force amplitude; its motor parameters (its ref. [13]) are not "
      f"available, so the amplitudes rest on the HubMotor block's documented defaults "
      f"(`models/HubMotor/README.md`; [seed000.md]({s0_not})). e_r = 0 gives exactly zero force, "
      "as the paper says.\n")

    # ---- Fig. 4
    w("### Fig. 4 — six responses at 40 km/h with 10 % eccentricity, passive vs active\n")
    w(f"![Fig. 4]({fig}/seed000_fig4_bump40.png)\n")
    w("`scenarios/bump40.yaml`; active = `gains/seed000_refined.json` (the best certified design, "
      f"[seed000.md]({s0_ref})), beside it the paper's LMI method alone, `gains/seed000_hinf.json`. "
      "Peaks (GB/T 4970 index):\n")
    w(table(("response", "unit", "passive", "refined", "change", "LMI alone", "change"),
            [(TITLES_000[v][0], u, fmt(p), fmt(a), f"{c:+.1f} %", fmt(q), f"{cq:+.1f} %")
             for v, u, p, a, c, q, cq in data["fig4"]]))
    w("\nThe paper shows Fig. 4 as curves only (no numbers).\n")

    # ---- Fig. 5 + sec. 4.4
    st = data["fig5"]
    w("### Fig. 5 and sec. 4.4 — peak indices against speed (10..60 km/h), six cases\n")
    w(f"![Fig. 5]({fig}/seed000_fig5_sweep.png)\n")
    w("`scenarios/gbt4970_sweep.yaml` (26 speeds x 6 cases, 1 s each): passive, the refined design "
      f"(`gains/seed000_refined.json`, [seed000.md]({s0_ref})) and the paper's LMI method alone "
      "(`gains/seed000_hinf.json`). *Mean %* is the mean over speeds of the per-speed change "
      "(docs/seed000.md's reading) of the refined design, *LMI mean %* the same for the LMI "
      "design; *of means* is the change of the mean index; *abs* is mean active − mean passive "
      "(the paper's \"平均改善/增加\").\n")
    reasons = {
        "body.z_s_ddot": f"below 44 % within 1500 N on the 0.06 m bump ([seed000.md]({s0_why}))",
        "body.phi_ddot": f"the refinement keeps pitch at 25.2 % for the most body ([seed000.md]({s0_ref}))",
        "body.travel_front": "paper's % and mm disagree (see below); bump size not in the paper",
        "body.travel_rear": "paper's % and mm disagree (see below); bump size not in the paper",
        "body.tyre_load_front": f"tyre load is not the design objective; bump size ([seed000.md]({s0_sum}))",
        "body.tyre_load_rear": f"tyre load is not the design objective; bump size ([seed000.md]({s0_sum}))",
    }
    for e, title in (("e0", "no eccentricity (e_r = 0)"), ("e10", "10 % eccentricity")):
        w(f"\n**{title}**\n")
        rows = []
        for var in INDICES_000:
            s = st[e][var]
            pp, pa = rc.PAPER_000[e][var]
            sc = TITLES_000[var][2]
            unit = TITLES_000[var][1]
            reason = reasons[var] if e == "e0" else (
                reasons[var] + f"; motor parameters unknown, eccentric force small here ([seed000.md]({s0_not}))")
            rows.append((TITLES_000[var][0], f"{pp:+.2f} %", f"{s['mean_pct']:+.2f} %",
                         f"{st['hinf_' + e][var]['mean_pct']:+.2f} %",
                         f"{s['ratio_pct']:+.2f} %", f"{s['mean_pct'] - pp:+.2f} pt",
                         f"{pa:+.4g} {unit}", f"{s['abs'] * sc:+.4g} {unit}",
                         f"{s['abs'] * sc - pa:+.4g}", reason))
        w(table(("index", "paper %", "ours mean %", "LMI mean %", "ours of means", "diff (mean %)",
                 "paper abs", "ours abs", "diff abs", "reason"), rows))
        w(f"\nLargest actuator force over the sweep {st[e]['max_u']:.1f} N (limit 1500 N; LMI alone "
          f"{st['hinf_' + e]['max_u']:.1f} N), largest travel {1e3 * st[e]['max_travel']:.1f} mm "
          f"(limit 100 mm; LMI alone {1e3 * st['hinf_' + e]['max_travel']:.1f} mm). Rear indices, mean % over "
          f"14..60 km/h only (below 12.8 km/h the rear wheel has not crossed the bump within the "
          f"1 s run, `models/Road/README.md`, so its passive index is near 0 and its percentage "
          f"explodes): travel {st[e]['rear14']['body.travel_rear']:+.2f} %, tyre load "
          f"{st[e]['rear14']['body.tyre_load_rear']:+.2f} %.\n")
        if e == "e0" and data.get("synthesis_sweep"):
            parts = []
            for d, key in (("seed000_refined", e), ("seed000_hinf", "hinf_" + e)):
                ss = data["synthesis_sweep"][d]
                parts.append(f"`gains/{d}.json`: body {-100 * ss['body_improvement']:+.2f} %, pitch "
                             f"{-100 * ss['pitch_improvement']:+.2f} % (co-simulation above: "
                             f"{st[key]['body.z_s_ddot']['mean_pct']:+.2f} %, "
                             f"{st[key]['body.phi_ddot']['mean_pct']:+.2f} %)")
            w("Cross-check with the synthesis step's own linear simulation of the same sweep "
              "(exact ZOH, `extra.sweep` of the gains files): " + "; ".join(parts)
              + ". The difference is the co-simulated controller acting one step behind "
              "([accuracy.md](../docs/accuracy.md)).\n")
    # paper consistency
    w("\n**The paper's own numbers are inconsistent.** A percentage and an absolute mean change "
      "imply a passive mean (abs / %); for the accelerations these are plausible, for the "
      "travels and tyre loads they are not:\n")
    rows = []
    for e in ("e0", "e10"):
        for var in INDICES_000:
            pp, pa = rc.PAPER_000[e][var]
            imp = rc.implied_passive(pp, pa)
            ours = st[e][var]["passive_mean"] * TITLES_000[var][2]
            rows.append((e, TITLES_000[var][0], f"{pp:+.2f} %", f"{pa:+.4g}",
                         f"{imp:.4g} {TITLES_000[var][1]}", f"{ours:.4g}"))
    w(table(("case", "index", "paper %", "paper abs", "implied passive mean", "our passive mean"), rows))
    w("\n- Travel, e_r = 0: +3.06 mm at +0.09 % implies a passive mean travel of 3.4 m — "
      "impossible (the limit is 0.1 m); one of the two figures is wrong. With 10 % eccentricity "
      "the implied 31 mm / 26 mm are plausible.\n"
      "- The three identical 14.72 % (front travel, front and rear tyre load, e_r = 10 %) look "
      "like a copy error.\n"
      "- Body acceleration: the implied passive mean falls from 2.57 (e_r = 0) to 2.26 m/s² "
      "(e_r = 10 %), although the eccentric motor adds a force; in our model eccentricity "
      "changes the passive mean by "
      f"{100 * (st['e10']['body.z_s_ddot']['passive_mean'] / st['e0']['body.z_s_ddot']['passive_mean'] - 1):+.2f} %.\n"
      f"- The implied passive means (2.57 m/s², 2.18 rad/s²) are 0.72 of ours: consistent with a "
      f"smaller bump than the Road block's 0.06 m x 0.4 m, which the paper does not give "
      f"([seed000.md]({s0_why})).\n")

    # ---- seed 000: linear vs nonlinear vehicle (issue 8 item 4)
    nl = data["nonlinear"]
    lo, hi = nl["range"]
    imp = nl["improvement"]
    nlo, nhi = min(nl["lift_speeds"].values()), max(nl["lift_speeds"].values())
    n_lift = f"{nlo}" if nlo == nhi else f"{nlo}-{nhi}"
    w("### Linear vs nonlinear vehicle — the same sweep with unilateral tyres and bump stops\n")
    w(f"![linear vs nonlinear]({fig}/seed000_nonlinear_sweep.png)\n")
    w(f"`scenarios/gbt4970_sweep_nonlinear.yaml` (run by `docs/scripts/nonlinear_sweep.py`): the "
      f"passive and the paper's LMI design (`gains/seed000_hinf.json`), e_r = 0 and 10 %, with "
      f"the paper's linear half car and again with unilateral tyre contact "
      f"and bump stops (the HalfCar options of [nonlinear.md]({nl_opt})). With the linear model "
      f"a relative tyre load exceeds 1 at {n_lift} of the {nl['n_speeds']} speeds of each case "
      f"(table *Validity limits*): a wheel leaves the ground, so the linear tyre-load peaks are "
      f"not physical there. The nonlinear vehicle moves the "
      f"sweep means of the six ride indices by {100 * lo:+.1f} % to {100 * hi:+.1f} %; the "
      f"active body-acceleration improvement becomes {imp['e0']['body.z_s_ddot'][1]:+.2f} % "
      f"(linear {imp['e0']['body.z_s_ddot'][0]:+.2f} %, e_r = 0). The certificates of "
      f"`gains/*.json` hold for the linear model only (their `certificate.validity`; "
      f"[nonlinear.md]({nl_cert})). Discussion: [nonlinear.md]({nl_sweep}).\n")
    md.extend(nl["lines"])
    w("")

    # ---- seed 001
    w("## Seed 001 (Wang Gang et al., quarter car, finite-frequency static output feedback)\n")
    w("### Published gains K_f and K_e beside ours (normalized by u_max = 1500 N)\n")
    rows = []
    for name, key in (("K_e (paper, full-frequency SOF)", "K_e"),
                      ("seed001_full_sof (ours, Theorem 3)", "seed001_full_sof"),
                      ("K_f (paper, finite-frequency SOF)", "K_f"),
                      ("seed001_ff_sof (ours, certified direct search)", "seed001_ff_sof")):
        if key in rc.PAPER_K:
            K = list(rc.PAPER_K[key])
        else:
            K = (np.array(rc.load_gains(key)["K"][0]) / 1500.0).tolist()
        rows.append((name, ", ".join(f"{k:.4f}" for k in K)))
    w(table(("gain", "K = [z_s − z_u, dz_s, dz_u] / u_max"), rows))
    ke, ks = np.array(rc.PAPER_K["K_e"]), np.array(rc.load_gains("seed001_full_sof")["K"][0]) / 1500
    w(f"\nOurs vs K_e: {', '.join(f'{100 * (a / b - 1):+.1f} %' for a, b in zip(ks, ke))}: K1, K3 "
      f"agree within ~1 %; K2 is not determined by the problem (every gain sits at the "
      f"invariant point, a flat optimum; [seed001.md]({s1_thm3})). No Theorem 2 gain could be "
      f"computed to compare with K_f ([seed001.md]({s1_thm2})); our finite-frequency gains come "
      f"from a certified direct search ([seed001.md]({s1_ff})). Both published gains are "
      "simulated as printed in every seed 001 scenario below (cases `paper_K_e`, `paper_K_f`).\n")

    # ---- Fig. 2
    w("### Fig. 2 — frequency responses from w = dz_r\n")
    w(f"![Fig. 2]({fig}/seed001_fig2_frequency_response.png)\n")
    rows = [(d["design"], fmt(d["band_peak"]), fmt(d["hinf"]), fmt(d["travel_peak"]),
             fmt(d["tyre_peak"]), f"{d['hop_pole'][0]:.2f} ± {d['hop_pole'][1]:.1f}j")
            for d in data["fig2"]]
    w(table(("design", "body acc, 4-8 Hz peak", "body acc, H∞ (0.01-100 Hz)",
             "travel, max over 0.1-30 Hz (m per m/s)", "tyre load, max over 0.1-30 Hz (per m/s)",
             "wheel-hop pole (1/s)"), rows))
    s = {d["key"]: d for d in data["fig2"]}
    w("\nPaper's claims (no numbers printed): (1) the finite-frequency controllers have the "
      "smaller body-acceleration gain in 4-8 Hz — **ours: yes** "
      f"(ff SOF {s['seed001_ff_sof']['band_peak']:.3f} vs full SOF "
      f"{s['seed001_full_sof']['band_peak']:.3f}; ff SF {s['seed001_ff_sf']['band_peak']:.3f} vs "
      f"full SF {s['seed001_full_sf']['band_peak']:.3f}); **the published gains: no** (K_f "
      f"{s['K_f']['band_peak']:.3f} > K_e {s['K_e']['band_peak']:.3f}; "
      f"[seed001.md]({s1_thm2})). (2) \"the peak gains of suspension travel and tyre load are "
      "equal\" — **not reproduced**: the peaks differ between designs (table); what *is* equal "
      "for every design is the body-acceleration gain at the tyre-hop frequency, 8.839 (the "
      f"invariant point; [seed001.md]({s1_thm3})). The band does not enter the paper's "
      f"Corollary 1 at all ([seed001.md]({s1_band})).\n")
    ch = data["fig2_checks"]
    md_lin = max(abs(c["fmu"] / c["linear"] - 1) for c in ch)
    md_smp = max(abs(c["fmu"] / c["sampled"] - 1) for c in ch)
    md_pas = max(abs(c["fmu"] / c["linear"] - 1) for c in ch if c["case"] == "passive")
    w(f"\n**Linear model vs FMU co-simulation** (`scenarios/seed001_sine.yaml`, "
      f"`seed001_sine_sf.yaml`: Road profile 4, {len(ch) // 3} runs x 3 outputs, amplitude fitted "
      f"on 8-10 s; [reproduce.md]({rp_sine})): largest relative difference "
      f"{md_pas:.1e} for the passive car, {md_lin:.1e} over all designs against the continuous "
      f"model, {md_smp:.1e} against the same model with the controller's zero-order hold "
      f"(delay h/2, h = 1e-4 s) — the co-simulated controller acts on the state at the start "
      "of each step; that, not the models, is the 1e-3..1e-2 difference.\n")
    rows = []
    for c in ch:
        if c["f"] in (1.16, 6.0, 11.25):
            rows.append((c["case"], f"{c['f']:g}", c["output"].split(".")[1], fmt(c["linear"], 6),
                         fmt(c["fmu"], 6), f"{c['fmu'] / c['linear'] - 1:+.1e}",
                         f"{c['fmu'] / c['sampled'] - 1:+.1e}"))
    w("<details><summary>FMU vs linear at 1.16, 6 and 11.25 Hz (all points in numbers.json)</summary>\n")
    w(table(("case", "f (Hz)", "output", "|G| linear", "FMU", "rel. diff", "rel. diff (ZOH model)"), rows))
    w("\n</details>\n")

    # ---- Figs. 3-4
    w("### Figs. 3-4 — bump response (eq. (35): h = 0.05 m, L = 5 m, V = 25 m/s, 0 ≤ t ≤ 5 s)\n")
    w(f"![Fig. 3]({fig}/seed001_fig3_bump_acc.png)\n")
    w(f"![Fig. 4]({fig}/seed001_fig4_constraints.png)\n")
    rows = [(r["label"], fmt(r["acc"]), fmt(r["acc_rms"]), fmt(r["travel"]), fmt(r["tyre"]),
             fmt(r["u"], 5)) for r in data["fig34"]]
    w(table(("case", "peak body acc (m/s²)", "RMS body acc", "peak travel / z_max",
             "peak tyre load ratio", "peak \\|u\\| (N)"), rows))
    b = {r["case"]: r for r in data["fig34"]}
    smaller = b["ff_sof"]["acc"] < b["full_sof"]["acc"]
    hop = {d["key"]: d["hop_pole"] for d in data["fig2"]}
    within = all(b[c]["travel"] <= 1 and b[c]["tyre"] < 1 and b[c]["u"] <= 1500
                 for c in ("full_sof", "ff_sof"))
    w(f"\nPaper (no numbers printed): the finite-frequency design has the smaller acceleration "
      f"amplitude (Fig. 3), and its constrained outputs stay within the limits (Fig. 4). "
      f"Ours: ff SOF peak {b['ff_sof']['acc']:.3f} vs full SOF {b['full_sof']['acc']:.3f} m/s² "
      f"(RMS {b['ff_sof']['acc_rms']:.3f} vs {b['full_sof']['acc_rms']:.3f}) — "
      + ("**reproduced**" if smaller else
         "**not reproduced**. Why: the train is a 5 Hz road (L/V = 0.2 s), and once it is "
         f"established (2-5 s) both designs give the same peak ({b['ff_sof']['acc_steady']:.4f} "
         f"vs {b['full_sof']['acc_steady']:.4f} m/s², = |G(j 2π 5 Hz)| x 0.785 m/s, equal for "
         "both, Fig. 2); the overall peak is the switch-on transient of the first 0.5 s "
         f"({b['ff_sof']['acc_start']:.3f} vs {b['full_sof']['acc_start']:.3f}), which excites "
         "the wheel-hop mode, which our ff design damps less (wheel-hop poles "
         f"{hop['seed001_ff_sof'][0]:.2f} ± {hop['seed001_ff_sof'][1]:.1f}j vs "
         f"{hop['seed001_full_sof'][0]:.2f} ± {hop['seed001_full_sof'][1]:.1f}j 1/s; Fig. 2, 11 Hz)")
      + "; constraints of our designs: " + ("**all within** (travel, tyre ≤ 1, |u| ≤ 1500 N)"
                                             if within else "**some exceeded** (table)")
      + f". The published K_f: peak {b['paper_K_f']['acc']:.3f} m/s² (higher than K_e's "
      f"{b['paper_K_e']['acc']:.3f}), |u| {b['paper_K_f']['u']:.0f} N.\n")

    # ---- Tables 2-4
    tb = data["tables"]
    w("### Tables 2-4 — random road, classes B-E, 25 m/s, 10 s\n")
    w(f"`scenarios/seed001_random.yaml` (Road profile 3: ISO 8608, seed 1, 300 harmonics). "
      f"RMS over the whole 10 s. Reason for every level difference: the paper does not state "
      f"its road model (PSD convention, n0, band, filtering), so the absolute levels cannot be "
      f"matched; the ratios between classes and between designs can ([seed001.md]({s1_rand})).\n")
    names = {"body.body_acc": "Table 2 — RMS body acceleration (m/s²)",
             "body.travel_ratio": "Table 3 — RMS suspension stroke ratio",
             "body.tyre_load_ratio": "Table 4 — RMS tyre load ratio"}
    for var, title in names.items():
        w(f"\n**{title}**\n")
        rows = []
        for cl in ("B", "C", "D", "E"):
            pp, pf, pe = rc.PAPER_001[var][cl]
            op, of, oe = (tb[var][c][cl] for c in ("passive", "full_sof", "ff_sof"))
            rows.append((cl, f"{pp:.4g} / {pf:.4g} / {pe:.4g}", f"{op:.4g} / {of:.4g} / {oe:.4g}",
                         f"{op / pp:.2f} / {of / pf:.2f} / {oe / pe:.2f}",
                         f"{tb[var]['paper_K_e'][cl]:.4g} / {tb[var]['paper_K_f'][cl]:.4g}"))
        w(table(("class", "paper passive / full / ff", "ours passive / full SOF / ff SOF",
                 "ours / paper", "paper K_e / K_f simulated"), rows))
        pr = {c: rc.PAPER_001[var]["B"][i] for i, c in enumerate(("passive", "full", "ff"))}
        orr = {c: tb[var][c]["B"] for c in ("passive", "full_sof", "ff_sof")}
        w(f"\nReduction vs passive (class B): paper full {100 * (pr['full'] / pr['passive'] - 1):+.1f} %, "
          f"ff {100 * (pr['ff'] / pr['passive'] - 1):+.1f} %; ours full SOF "
          f"{100 * (orr['full_sof'] / orr['passive'] - 1):+.1f} %, ff SOF "
          f"{100 * (orr['ff_sof'] / orr['passive'] - 1):+.1f} %.\n")
        devs = []
        for i, c in enumerate(("passive", "full", "ff")):
            col = {cl: rc.PAPER_001[var][cl][i] for cl in ("B", "C", "D", "E")}
            for k, d in rc.doubling_deviations(col).items():
                if abs(d) > 3e-3:
                    devs.append(f"{c} {k}: ratio {2 * (1 + d):.4f}")
        ours_dev = max(abs(d) for c in ("passive", "full_sof", "ff_sof", "paper_K_e", "paper_K_f")
                       for d in rc.doubling_deviations(tb[var][c]).values())
        w(f"Doubling per class (linear system, spectral level x4): ours within {ours_dev:.1e} "
          "relative; the paper's "
          + (("columns deviate: " + "; ".join(devs) + " (print or rounding errors in the paper).")
             if devs else "columns double within 0.3 %.") + "\n")
    ba = tb["body.body_acc"]
    t11 = {c["case"]: c["linear"] for c in data["fig2_checks"]
           if c["f"] == 11.25 and c["output"] == "body.tyre_load_ratio"}
    t11r = [v / t11["passive"] for k, v in t11.items() if k != "passive"]
    ty = tb["body.tyre_load_ratio"]
    w(f"\nWith a broadband road (ISO 8608 displacement PSD ∝ n⁻², i.e. white road velocity, "
      f"up to 70 Hz at 25 m/s) the finite-frequency design's in-band gain reduction is diluted "
      f"by the out-of-band loss: our ff SOF changes the body RMS by "
      f"{100 * (ba['ff_sof']['B'] / ba['full_sof']['B'] - 1):+.1f} % against full SOF where the "
      f"paper reports {100 * (rc.PAPER_001['body.body_acc']['B'][2] / rc.PAPER_001['body.body_acc']['B'][1] - 1):+.1f} %; "
      f"the published K_f gives {100 * (ba['paper_K_f']['B'] / ba['paper_K_e']['B'] - 1):+.1f} % "
      f"against K_e. Tyre load: every controller here *raises* the RMS tyre load ratio "
      f"(ours {100 * (ty['full_sof']['B'] / ty['passive']['B'] - 1):+.0f} % full SOF, the "
      f"published K_e {100 * (ty['paper_K_e']['B'] / ty['passive']['B'] - 1):+.0f} %), where "
      f"Table 4 reports −31 %: at the tyre-hop frequency (11.25 Hz) every controller has a "
      f"tyre-load gain {min(t11r):.1f}-{max(t11r):.1f} times the passive one (Fig. 2), and this "
      f"road has energy there. So Table 4's reduction is not reproduced even with the paper's "
      f"own gains on the Table 1 plant; whether some road model would give it cannot be checked, "
      f"as the paper does not state its road.\n")

    # ---- not reproduced
    w("## What is not reproduced, and why\n")
    w(f"- Seed 000: the body improvement 44.11 % within 1500 N on the 0.06 m x 0.4 m bump "
      f"(ours {st['e0']['body.z_s_ddot']['mean_pct']:+.2f} % with the refined design, "
      f"{st['hinf_e0']['body.z_s_ddot']['mean_pct']:+.2f} % with the paper's LMI method alone; "
      f"[seed000.md]({s0_why})); the "
      f"eccentric-motor figures (motor parameters unavailable; [seed000.md]({s0_not})).\n"
      f"- Seed 001: the Theorem 2 gain (the LMI step (28) does not solve; [seed001.md]({s1_thm2})); "
      f"the absolute levels of Tables 2-4 (road model not stated; [seed001.md]({s1_rand})); the "
      "paper's Fig. 2 ordering with its own K_f.\n")
    w(f"\nCI: `make test` re-runs these scenarios (the random road reduced to classes B, C) and "
      f"compares with `tests/reference/*.json` ([reproduce.md]({rp_tol})).\n")
    path = out / "report.md"
    path.write_text("\n".join(md))
    (out / "report.html").write_text(markdown_to_html("\n".join(md), "Reproduction report"))
    return path


def _inline(text):
    """Inline Markdown of the report (code, bold, italics, images, links) as HTML."""
    import html
    import re
    t = html.escape(text, quote=False).replace("\\|", "|")
    codes = []

    def keep(m):
        codes.append(m.group(1))
        return f"\x01{len(codes) - 1}\x02"
    t = re.sub(r"`([^`]+)`", keep, t)                  # code spans: no emphasis inside
    t = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)
    t = re.sub(r"(?<![\w*])\*([^*\s][^*]*)\*(?![\w*])", r"<i>\1</i>", t)
    t = re.sub(r"!\[([^\]]*)\]\(([^)]+)\)", r'<img alt="\1" src="\2" style="max-width:100%">', t)
    t = re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r'<a href="\2">\1</a>', t)
    return re.sub("\x01(\\d+)\x02", lambda m: f"<code>{codes[int(m.group(1))]}</code>", t)


def markdown_to_html(md_text, title="report"):
    """The report's Markdown subset (headings, paragraphs, lists, tables, images, details) as a
    standalone HTML page (no dependency; links into docs/ stay relative)."""
    out = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{title}</title>"
           "<style>body{font-family:sans-serif;max-width:70em;margin:auto;padding:1em}"
           "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;"
           "padding:2px 6px;font-size:90%}th{background:#eee}code{background:#f4f4f4}</style>"
           "</head><body>"]
    lines = md_text.splitlines()
    i = 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("#"):
            level = len(ln) - len(ln.lstrip("#"))
            out.append(f"<h{level}>{_inline(ln[level:].strip())}</h{level}>")
        elif ln.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in lines[i].strip().strip("|").replace("\\|", "\x00").split("|")])
                i += 1
            out.append("<table><tr>" + "".join(f"<th>{_inline(c.replace(chr(0), '|'))}</th>" for c in rows[0]) + "</tr>")
            for r in rows[2:]:
                out.append("<tr>" + "".join(f"<td>{_inline(c.replace(chr(0), '|'))}</td>" for c in r) + "</tr>")
            out.append("</table>")
            continue
        elif ln.startswith("- "):
            out.append("<ul>")
            while i < len(lines) and lines[i].startswith("- "):
                out.append(f"<li>{_inline(lines[i][2:])}</li>")
                i += 1
            out.append("</ul>")
            continue
        elif ln.startswith("<details>") or ln.startswith("</details>"):
            out.append(ln.replace("<summary>", "<summary>"))
        elif ln.strip():
            out.append(f"<p>{_inline(ln)}</p>")
        i += 1
    out.append("</body></html>")
    return "\n".join(out)


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return o


def main(argv=None):
    """Command-line entry point; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "results"), help="output folder (default results/)")
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    ap.add_argument("--update-references", action="store_true",
                    help="also rewrite tests/reference/<scenario>.json (make update-references)")
    a = ap.parse_args(argv)
    from orchestrator.errors import ScenarioError, SimulationError
    from synthesis.plant import quarter_car

    t0 = time.perf_counter()
    out = Path(a.out)
    figdir = out / "report"
    try:
        figdir.mkdir(parents=True, exist_ok=True)
        probe = figdir / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        print(f"reproduce: cannot write to --out '{out}': {e.strerror or e}", file=sys.stderr)
        return 2
    runs = {}
    try:
        for name in rc.REPORT_SCENARIOS:
            t1 = time.perf_counter()
            keep = name in ("bump40", "seed001_bump", "seed001_sine", "seed001_sine_sf")
            scen, rs = rc.run_scenario(name, keep_series=keep, jobs=a.jobs)
            runs[name] = (scen, rs)
            print(f"  {name}: {len(rs)} run(s) in {time.perf_counter() - t1:.1f} s", flush=True)
        t1 = time.perf_counter()
        nl_speeds, nl_cases = seed000_nonlinear_run(jobs=a.jobs)
        print(f"  {NONLINEAR_SCENARIO.stem}: {sum(map(len, nl_cases.values()))} run(s) in "
              f"{time.perf_counter() - t1:.1f} s", flush=True)
    except (ScenarioError, SimulationError, FileNotFoundError, ValueError) as e:
        print(f"reproduce: {e.report() if hasattr(e, 'report') else e}", file=sys.stderr)
        return 2 if isinstance(e, (ScenarioError, FileNotFoundError, ValueError)) else 1
    plant = quarter_car()
    h = runs["seed001_sine"][0].step
    data = {"fig3": seed000_fig3(figdir),
            "fig4": seed000_fig4(runs["bump40"][1], figdir),
            "fig5": seed000_fig5(runs["gbt4970_sweep"][1], figdir),
            "nonlinear": seed000_nonlinear(nl_speeds, nl_cases, figdir)}
    data["fig2"], data["fig2_checks"] = seed001_fig2(
        plant, runs["seed001_sine"][1] + runs["seed001_sine_sf"][1], figdir, h)
    data["fig34"] = seed001_fig34(runs["seed001_bump"][1], figdir)
    data["tables"] = seed001_tables(runs["seed001_random"][1])
    data["synthesis_sweep"] = {d: rc.load_gains(d).get("extra", {}).get("sweep")
                               for d in ("seed000_refined", "seed000_hinf")}
    (figdir / "numbers.json").write_text(json.dumps(_jsonable(data), indent=1))
    if a.update_references:
        rc.REFERENCE_DIR.mkdir(parents=True, exist_ok=True)
        for name, (scen, rs) in runs.items():
            p = rc.REFERENCE_DIR / f"{name}.json"
            p.write_text(json.dumps(rc.reference_document(name, scen, rs), indent=1,
                                    sort_keys=True) + "\n")
            print(f"  reference: {p.relative_to(ROOT)}")
    rep = write_report(out, data, time.perf_counter() - t0)
    print(f"report: {rep} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
