"""Command line of the synthesis.

``python -m synthesis design FILE.yaml [--solver ..] [--gains-dir ..] [--fmu-dir ..] [--no-fmu]
[--fmi-version 2|3|all]``
computes the design a spec describes (docs/design-specs.md); ``python -m synthesis {NAME|all}``
computes the project's own designs, the specs of ``synthesis/designs/`` (``make gains``).

Exit status: 0 success; 2 bad input (a spec's problems, each naming the file, the key and the
value; unknown design or solver); 1 the design failed: infeasible LMIs (with the phase-1 proof
where the method computes one), solver failure, failed certificate (naming the check) or failed
FMU build. Nothing is written unless the certificate passed. Errors are one clear message,
never a traceback.
"""
from __future__ import annotations

import argparse
import functools
import importlib
import importlib.util
import sys
import time
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_INPUT = 0, 1, 2


def registry() -> dict:
    """The project's designs: one per spec of ``synthesis/designs/``.

    Returns
    -------
    dict
        ``{name: callable(solver=...) -> DesignResult}``.
    """
    from synthesis.spec import registry as specs
    return specs()


def _known_errors():
    errs = []
    for mod, names in (("synthesis.seed000", ("DesignError",)),
                       ("synthesis.seed001", ("DesignError", "InfeasibleError", "SynthesisError")),
                       ("synthesis.seed001_solve", ("SolverFailure",)),
                       ("synthesis.certificate", ("CertificateError",)),
                       ("synthesis.gains", ("GainsError",)),
                       ("synthesis.plant", ("PlantError",)),
                       ("models.build", ("BuildError", "CompileError"))):
        if importlib.util.find_spec(mod) is None:
            continue
        m = importlib.import_module(mod)
        errs += [getattr(m, n) for n in names if hasattr(m, n)]
    return tuple(errs)


def _figures(cert: dict) -> list:
    """One line per certificate check: name and its scalar figures."""
    out = []
    for name, c in cert.get("checks", {}).items():
        figs = [f"{k} = {v:.4g}" for k, v in c.items()
                if k not in ("passed", "detail") and isinstance(v, (int, float))
                and not isinstance(v, bool)]
        out.append(f"  {'passed' if c.get('passed') else 'FAILED'}  {name}"
                   + (f": {', '.join(figs)}" if figs else ""))
    return out


def _hints(spec, e) -> list:
    """What to change in the spec, for the failures whose remedy is known and was checked
    (docs/design-specs.md, "When a design fails")."""
    mp = spec.method_parameters
    failed = {name for name, _ in getattr(e, "failed", ())}
    out = []
    if spec.method in ("sf_hinf", "sf_hinf_peak"):
        if "sim_bump_force" in failed:
            out.append(f"hint: the LMI (25) bounds the force only for road disturbances of "
                       f"energy w_u = {mp['w_u']:g}, and the GB/T bump carries more; a larger "
                       "method.w_u makes the gain gentler on the actuator "
                       "(docs/design-your-own.md, section 2)")
        if "infeasible" in str(e):
            out.append(f"hint: (24)-(25) ask the travel, tyre-load and force limits to hold for "
                       f"every road disturbance of energy w_max = {mp['w_max']:g} and w_u = "
                       f"{mp['w_u']:g}; smaller energies, or larger limits, make them feasible")
    elif spec.model == "QuarterCar" and "infeasible" in str(e):
        r = "r" if "r" in mp else "r_full"
        rows = "(21)" if spec.method == "cor1_sf" else "(30)"
        out.append(f"hint: {rows} bounds the travel / z_max, the tyre load and the force / "
                   f"actuator_force for states in the ellipsoid that {r} = {mp[r]:g} sizes; a "
                   f"larger actuator_force or z_max, or a smaller {r}, relaxes it (then check "
                   "the certificate's bump)")
    return out


#: packages whose versions enter a design's inputs hash (the solvers' answers depend on them)
_HASHED_PACKAGES = ("numpy", "scipy", "cvxpy", "clarabel", "scs", "casadi")


def _inputs_sha256(spec_file, solver: str) -> str:
    """Hash of everything a project design is computed from: its spec, the synthesis and
    models code and declarations, the solver and the numerical packages' versions.

    ``python -m synthesis all`` (``make gains``, so ``make fmus``) skips a design whose gains
    file records the same hash: an unchanged design is not solved and certified again.
    Conservative: any change of ``synthesis/*.py``, ``models/*.py`` or a ``model.yaml``
    recomputes every design.
    """
    import hashlib
    h = hashlib.sha256()
    h.update(repr((str(solver).upper(),) + _environment()).encode())
    for name, digest in (("spec", hashlib.sha256(Path(spec_file).read_bytes()).digest()),) \
            + _code_digests():
        h.update(name.encode() + b"\0" + digest)
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def _environment() -> tuple:
    """Python and numerical package versions (once per process)."""
    import platform
    from importlib import metadata
    vers = []
    for pkg in _HASHED_PACKAGES:
        try:
            vers.append(f"{pkg}={metadata.version(pkg)}")
        except metadata.PackageNotFoundError:
            vers.append(f"{pkg}=-")
    return platform.python_version(), tuple(vers)


@functools.lru_cache(maxsize=1)
def _code_digests() -> tuple:
    """``((relative path, sha256), ...)`` of the code and declarations every design depends on
    (once per process: ``all`` hashes them for each design otherwise)."""
    import hashlib
    from synthesis.spec import ROOT
    files = sorted((ROOT / "synthesis").glob("*.py")) + sorted((ROOT / "models").glob("*.py")) \
        + sorted((ROOT / "models").glob("*.yaml")) + sorted((ROOT / "models").glob("*/model.yaml"))
    return tuple((str(f.relative_to(ROOT)), hashlib.sha256(f.read_bytes()).digest())
                 for f in files)


def _up_to_date(gains_file: Path, digest: str):
    """The gains file, parsed (``models.build.read_gains``), if it records ``digest`` and a
    passed certificate; else None."""
    from models.build import BuildError, read_gains
    try:
        data = read_gains(gains_file)
    except BuildError:
        return None
    cert = data.get("certificate")
    ok = data.get("inputs_sha256") == digest and isinstance(cert, dict) and cert.get("passed")
    return data if ok else None


def _fmu_targets(fmu_dir, fmi: str) -> list:
    """``[(fmi_version, folder)]`` of ``--fmi-version`` (see :func:`_write`)."""
    base = Path("fmus") if fmu_dir is None else Path(fmu_dir).resolve()
    return {"2": [(2, base)], "3": [(3, base / "fmi3" if fmu_dir is None else base)],
            "all": [(2, base), (3, base / "fmi3")]}[fmi]


def _fmus_from_gains(name: str, gains_file: Path, data: dict, fmu_dir, fmi: str) -> list:
    """The controller FMU(s) of an unchanged design, from its gains file ``data`` as parsed
    (``models.build`` skips an FMU whose recorded inputs match: quick when nothing changed)."""
    from models.build import build_fmu, design_resources
    params, res = dict(data["parameters"]), design_resources(gains_file, data)
    return [build_fmu("Controller", out_dir=d, identifier=f"Controller_{name}",
                      start_overrides=params, resources=res, fmi_version=v)
            for v, d in _fmu_targets(fmu_dir, fmi)]


def _write(res, gains_dir, fmu_dir, no_fmu, fmi="2", inputs_sha256=None):
    """FMU(s) first, then the gains file: a failed build leaves no gains file behind.

    ``--gains-dir``/``--fmu-dir`` given on the command line are taken from the current folder,
    as a shell user expects; without them the repository's ``gains/`` and ``fmus/``, where the
    scenarios look (the library functions take relative paths from the repository root).
    ``fmi``: ``"2"`` (the FMU in the FMU folder), ``"3"`` (in it, by default ``fmus/fmi3``) or
    ``"all"`` (FMI 2.0 in it, FMI 3.0 in its ``fmi3/``, the layout of ``make fmus``).
    Returns the gains file and the list of FMUs written.
    """
    from synthesis.gains import build_controller_fmu, write_gains
    gains_dir = "gains" if gains_dir is None else Path(gains_dir).resolve()
    fmus = [] if no_fmu else [build_controller_fmu(res, d, v)
                              for v, d in _fmu_targets(fmu_dir, fmi)]
    return write_gains(res, gains_dir, inputs_sha256), fmus


def _add_output_options(ap, what: str) -> None:
    """``--gains-dir``, ``--fmu-dir``, ``--no-fmu``, ``--fmi-version`` (``what``: ``<name>`` or
    ``<design>``, as the help shows the file names)."""
    ap.add_argument("--gains-dir", default=None, help=f"output folder for {what}.json "
                    "(default: the repository's gains/)")
    ap.add_argument("--fmu-dir", default=None, help=f"output folder for Controller_{what}.fmu "
                    "(default: the repository's fmus/)")
    ap.add_argument("--no-fmu", action="store_true", help="write the gains file only")
    ap.add_argument("--fmi-version", choices=("2", "3", "all"), default="2",
                    help="controller FMU for FMI 2.0 (default), FMI 3.0 (into fmus/fmi3/ "
                    "unless --fmu-dir) or all (FMI 3.0 into <fmu-dir>/fmi3/)")


def _design(argv) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m synthesis design",
        description="Compute, certify and write the controller a design spec describes "
                    "(format: docs/design-specs.md): gains/<name>.json and "
                    "fmus/Controller_<name>.fmu, written only when the certificate passes.",
        epilog="exit codes: 0 written, 2 bad spec (nothing written), 1 infeasible LMIs, solver "
               "failure, failed certificate or failed FMU build (nothing written)")
    ap.add_argument("spec", help="design spec YAML file")
    ap.add_argument("--solver", default=None, help="SDP solver: CLARABEL or SCS (default: the spec's)")
    _add_output_options(ap, "<name>")
    a = ap.parse_args(argv)
    from synthesis.spec import SOLVERS, SpecError, display_path, load_spec, run_spec
    if a.solver is not None and a.solver.upper() not in SOLVERS:
        print(f"error: --solver: unknown solver '{a.solver}' (choose {' or '.join(SOLVERS)})",
              file=sys.stderr)
        return EXIT_INPUT
    try:
        spec = load_spec(a.spec)
    except SpecError as e:
        print(f"{e.report()}\nnothing written", file=sys.stderr)
        return EXIT_INPUT
    t0 = time.perf_counter()
    try:
        res = run_spec(spec, a.solver)
        path, fmus = _write(res, a.gains_dir, a.fmu_dir, a.no_fmu, a.fmi_version)
    except _known_errors() as e:
        figs = "".join(f"\n    {k} = {v:.6g}" for _, info in getattr(e, "failed", ())
                       for k, v in info.items() if isinstance(v, (int, float))
                       and not isinstance(v, bool))
        hints = "".join(f"\n  {h}" for h in _hints(spec, e))
        print(f"error: {display_path(spec.file)}: design '{spec.name}' (method {spec.method}): {e}"
              f"{figs}{hints}\nnothing written", file=sys.stderr)
        return EXIT_FAILED
    print(f"{spec.name}: {spec.model}, method {spec.method}, gamma = {res.gamma:.6g}, "
          f"certificate passed ({time.perf_counter() - t0:.1f} s)")
    print("\n".join(_figures(res.certificate)))
    sweep = res.extra.get("sweep")
    if sweep and sweep["body_mean_peak_passive"] > 0 and sweep["pitch_mean_peak_passive"] > 0:
        print(f"  GB/T sweep ({len(spec.certificate['speeds_kmh'])} speeds): body "
              f"{-100 * sweep['body_improvement']:+.2f} %, pitch {-100 * sweep['pitch_improvement']:+.2f} % "
              f"(mean per-speed change of the peak vs passive), max travel "
              f"{1000 * sweep['max_travel']:.1f} mm, max |u| {sweep['max_u']:.0f} N")
    print(f"gains: {display_path(path)}" + "".join(f"\nfmu:   {display_path(f)}" for f in fmus))
    return EXIT_OK


def main(argv=None) -> int:
    """Run the CLI.

    Parameters
    ----------
    argv : list of str, optional

    Returns
    -------
    int
        Exit status.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] == "design":
        return _design(argv[1:])
    designs = registry()
    ap = argparse.ArgumentParser(
        prog="python -m synthesis",
        description="Compute, certify and write H-infinity suspension designs "
                    "(gains/<design>.json, fmus/Controller_<design>.fmu). "
                    "`python -m synthesis design FILE.yaml` computes the design of a spec "
                    "(docs/design-specs.md).",
        epilog="designs (synthesis/designs/*.yaml): " + ", ".join(sorted(designs))
               + "; 'all' computes every design")
    ap.add_argument("design", help="design name or 'all' (" + ", ".join(sorted(designs)) + ")")
    ap.add_argument("--solver", default="CLARABEL", help="SDP solver: CLARABEL (default) or SCS")
    _add_output_options(ap, "<design>")
    ap.add_argument("--force", action="store_true",
                    help="compute every design again, even those whose gains file records the "
                    "same inputs (spec, code, declarations, solver and package versions)")
    a = ap.parse_args(argv)
    from synthesis.spec import SOLVERS
    solver = a.solver.upper()
    if solver not in SOLVERS:
        print(f"error: unknown solver '{a.solver}' (choose {' or '.join(SOLVERS)})", file=sys.stderr)
        return EXIT_INPUT
    if a.design == "all":
        names = sorted(designs)
    elif a.design in designs:
        names = [a.design]
    else:
        print(f"error: unknown design '{a.design}' (known: {', '.join(sorted(designs)) or 'none'}, all)",
              file=sys.stderr)
        return EXIT_INPUT
    from synthesis.spec import SpecError
    status = EXIT_OK
    from synthesis.spec import ROOT
    gains_dir = ROOT / "gains" if a.gains_dir is None else Path(a.gains_dir).resolve()
    for name in names:
        t0 = time.perf_counter()
        spec_file = getattr(designs[name], "spec_file", None)
        digest = None if spec_file is None else _inputs_sha256(spec_file, solver)
        gfile = gains_dir / f"{name}.json"
        try:
            data = None if digest is None or a.force else _up_to_date(gfile, digest)
            if data is not None:
                fmus = [] if a.no_fmu else _fmus_from_gains(name, gfile, data, a.fmu_dir,
                                                           a.fmi_version)
                print(f"{name}: unchanged since its gains were computed, {gfile}"
                      + "".join(f", {f}" for f in fmus)
                      + f" ({time.perf_counter() - t0:.2f} s; --force computes it again)")
                continue
            res = designs[name](solver=solver)
            path, fmus = _write(res, gains_dir, a.fmu_dir, a.no_fmu, a.fmi_version, digest)
        except SpecError as e:
            print(f"error: {name}: {e.report()}", file=sys.stderr)
            status = max(status, EXIT_INPUT)
            continue
        except _known_errors() as e:   # evaluated only on an error: no solver import to skip
            print(f"error: {name}: {e}", file=sys.stderr)
            status = max(status, EXIT_FAILED)
            continue
        dt = time.perf_counter() - t0
        print(f"{name}: gamma = {res.gamma:.6g}, certificate passed, {path}"
              + "".join(f", {f}" for f in fmus) + f" ({dt:.2f} s)")
    return status


if __name__ == "__main__":
    sys.exit(main())
