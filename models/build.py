"""Build FMI 2.0 or FMI 3.0 Co-Simulation FMUs from ``models/<Block>/`` (``python -m models.build``).

For each block: load ``model.yaml`` (optionally overriding parameter start values), generate
``config.h``, ``variables.c`` and ``modelDescription.xml`` (kept in ``build/<Identifier>/`` for
FMUs written to the repository's ``fmus/``), compile the shared framework (its FMI 2.0 or FMI
3.0 API layer), the generated code and the block's ``model.c`` with ``-Wall -Wextra -Werror``

* with ``gcc`` into ``binaries/linux64/<Identifier>.so`` (FMI 3.0: ``binaries/x86_64-linux/``),
* with the MinGW-w64 cross-compiler ``x86_64-w64-mingw32-gcc``, when it is installed, into
  ``binaries/win64/<Identifier>.dll`` (FMI 3.0: ``binaries/x86_64-windows/``), the C runtime
  of MinGW linked statically so that the DLL needs only DLLs every Windows has
  (``KERNEL32.dll``, ``msvcrt.dll``),

and zip everything into ``<out>/<Identifier>.fmu`` (written to a temporary file, then renamed).
FMI 3.0 FMUs go to ``fmus/fmi3/`` by default, with the same file names.

An FMU whose inputs (every source, generated file, compiler and flag, the platforms built) are
unchanged is not rebuilt: the input hash is stored as the zip comment of the FMU.

Command line::

    python -m models.build [BLOCK ...] [--fmi-version {2,3}] [--out DIR] [--identifier NAME]
                           [--gains FILE.json] [--set NAME=VALUE ...] [--designs DIR] [--force]

Exit status 0 on success, 2 on a user error (bad block, override, gains file), 1 if a compiler
fails. Without the cross-compiler the linux64 binary is built and a note says so (stderr).
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from . import generate as gen
from .declarations import MODELS_DIR, Declaration, DeclarationError, load

ROOT = MODELS_DIR.parent
BUILD_DIR = ROOT / "build"
FRAMEWORK_DIR = MODELS_DIR / "framework"
#: the framework's C files shared by both FMI versions (plus the version's API layer, first)
CORE_SOURCES = ("framework.c", "linalg.c", "pwl.c")
FRAMEWORK_HEADERS = ("framework.h", "pwl.h")
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
#: per FMI version: API layer, FMI headers from fmpy (an FMI 3.0 build also takes the FMI 2.0
#: type headers: the framework's internal types), platform folder names (linux, windows)
FMI_VERSIONS = {
    2: {"layer": "fmi2_framework.c", "headers": FMI_HEADERS, "dirs": ("linux64", "win64"),
        "default_out": "fmus"},
    3: {"layer": "fmi3_framework.c",
        "headers": ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h",
                    "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
        "dirs": ("x86_64-linux", "x86_64-windows"), "default_out": "fmus/fmi3"},
}
CC = "gcc"
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-Wall", "-Wextra", "-Werror", "-fvisibility=hidden")
LDFLAGS = ("-shared",)
LIBS = ("-lm",)
#: MinGW-w64 cross-compiler (Debian package gcc-mingw-w64-x86-64); environment WIN64_CC
#: overrides it, WIN64_CC="" turns the Windows build off. On PE only the functions marked
#: __declspec(dllexport) by the FMI headers are exported; -static-libgcc keeps libgcc inside
#: the DLL; --no-insert-timestamp and --disable-auto-image-base (the default picks the image base
#: from a hash of the output path, a temporary folder) make the DLL a function of its sources only.
WIN_CC = "x86_64-w64-mingw32-gcc"
WIN_CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror")
WIN_LDFLAGS = ("-shared", "-static-libgcc", "-Wl,--no-insert-timestamp", "-Wl,--disable-auto-image-base")
_IDENT_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


class BuildError(Exception):
    """A user error (unknown block, bad override, unreadable gains file). CLI exit status 2."""


class CompileError(Exception):
    """gcc rejected the sources; the message holds the command and its output. CLI exit status 1."""


def fmi_headers_dir() -> Path:
    """Directory of the FMI 2.0 and 3.0 C headers shipped with fmpy (``<fmpy>/c-code``)."""
    import fmpy
    return Path(fmpy.__file__).resolve().parent / "c-code"


def win64_compiler() -> str | None:
    """The MinGW-w64 cross-compiler to build ``win64`` DLLs with, or None if there is none.

    ``$WIN64_CC`` if set (empty: none), else :data:`WIN_CC` when it is on the ``PATH``.
    """
    cc = os.environ.get("WIN64_CC", WIN_CC)
    return shutil.which(cc) if cc else None


def _targets(fmi_version: int) -> list:
    """``[(platform folder, compiler, flags, file suffix)]`` to build, Linux first."""
    linux_dir, win_dir = FMI_VERSIONS[fmi_version]["dirs"]
    out = [(linux_dir, CC, (*CFLAGS, *LDFLAGS), ".so")]
    wcc = win64_compiler()
    if wcc:
        out.append((win_dir, wcc, (*WIN_CFLAGS, *WIN_LDFLAGS), ".dll"))
    return out


def available_blocks() -> list:
    """Blocks that can be built: folders of ``models/`` holding both ``model.yaml`` and ``model.c``.

    Returns
    -------
    list of str
        Folder names, sorted.
    """
    return sorted(p.name for p in MODELS_DIR.iterdir()
                  if p.is_dir() and (p / "model.yaml").is_file() and (p / "model.c").is_file())


# ----------------------------------------------------------------------------- overrides

def _coerce(var, value, origin: str):
    """Convert an override value to the variable's type; raise BuildError if impossible."""
    if hasattr(value, "item") and callable(value.item) and getattr(value, "shape", None) == ():
        value = value.item()  # numpy scalars (np.float64, np.bool_) from a synthesis result
    if var.type == "Boolean":
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in ("true", "1", "false", "0"):
            return value.strip().lower() in ("true", "1")
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        raise BuildError(f"{origin}: {var.name} = {value!r} is not a Boolean (true/false)")
    if var.type == "Integer":
        try:
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise ValueError
            return int(value)
        except (TypeError, ValueError):
            raise BuildError(f"{origin}: {var.name} = {value!r} is not an Integer") from None
    try:
        if isinstance(value, bool):
            raise ValueError
        x = float(value)
    except (TypeError, ValueError):
        raise BuildError(f"{origin}: {var.name} = {value!r} is not a number") from None
    if not math.isfinite(x):
        raise BuildError(f"{origin}: {var.name} = {value!r} is not finite")
    return x


def apply_overrides(decl: Declaration, overrides: dict, origin: str = "start_overrides") -> Declaration:
    """Return ``decl`` with parameter start values replaced.

    Parameters
    ----------
    decl : Declaration
        The block's declaration.
    overrides : dict
        ``{FMI name: value}`` (``"K[1,2]": 3.0``), or ``{array name: nested list}`` of the
        declared shape (``"K": [[...], [...]]``). Only parameters may be overridden.
    origin : str
        Where the overrides come from, for error messages (a file name or ``--set``).

    Returns
    -------
    Declaration
        A copy with the new start values (its instantiation token will differ).

    Raises
    ------
    BuildError
        Unknown name, not a parameter, wrong type, non-finite or out-of-range value.
    """
    if not overrides:
        return decl
    if not isinstance(overrides, dict):
        raise BuildError(f"{origin}: overrides must be a mapping of parameter name -> value")
    by_name = decl.by_name()
    bases = {}
    for v in decl.variables:
        bases.setdefault(v.base, []).append(v)
    flat = {}
    for name, value in overrides.items():
        if name in by_name:
            flat[name] = value
        elif name in bases and (isinstance(value, (list, tuple)) or hasattr(value, "shape")):
            shape = gen.decl_shape(decl, name)
            import numpy as np
            arr = np.asarray(value, dtype=object)
            if arr.shape != shape:
                raise BuildError(f"{origin}: {name} has shape {list(arr.shape)}, "
                                 f"{decl.model_identifier} declares {list(shape)}")
            for v in bases[name]:
                flat[v.name] = arr[v.index].item() if hasattr(arr[v.index], "item") else arr[v.index]
        else:
            params = sorted({v.base for v in decl.variables if v.causality == "parameter"})
            raise BuildError(f"{origin}: '{name}' is not a variable of {decl.model_identifier} "
                             f"(parameters: {', '.join(params)}; array elements as K[1,2])")
    new_vars = []
    for v in decl.variables:
        if v.name not in flat:
            new_vars.append(v)
            continue
        if v.causality != "parameter":
            raise BuildError(f"{origin}: {v.name} is a{'n' if v.causality[0] in 'aeiou' else ''} "
                             f"{v.causality}, only parameter start values can be overridden")
        x = _coerce(v, flat[v.name], origin)
        if v.type != "Boolean":
            problem = gen.range_problem(v, x)
            if problem:
                raise BuildError(f"{origin}: {v.name} = {flat[v.name]!r} is out of range: {problem}")
        new_vars.append(dataclasses.replace(v, start=x))
    return dataclasses.replace(decl, variables=tuple(new_vars))


def read_gains(path) -> dict:
    """Read and check a gains JSON file (``gains/<design>.json``) once.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    dict
        The parsed file, with a ``"parameters"`` object (``{FMI name: value}``).

    Raises
    ------
    BuildError
        Unreadable file, not UTF-8, invalid JSON, no ``"parameters"`` object.
    """
    from .yamlsafe import YamlError, read_text
    p = Path(path)
    try:
        text, _ = read_text(p, 16 * 2**20, "a gains file")
        data = json.loads(text)
    except YamlError as e:
        raise BuildError(f"{p}: cannot read gains file ({e.strerror})" if e.strerror else
                         f"{p}: cannot read gains file: {e.what}") from None
    except json.JSONDecodeError as e:
        raise BuildError(f"{p}: invalid JSON: {e}") from None
    except (RecursionError, ValueError) as e:     # nesting too deep, numbers too long
        raise BuildError(f"{p}: cannot read gains file as JSON ({type(e).__name__})") from None
    if not isinstance(data, dict) or not isinstance(data.get("parameters"), dict):
        raise BuildError(f"{p}: gains file must contain a \"parameters\" object ({{\"K[1,1]\": ..., ...}})")
    return data


def load_gains(path) -> dict:
    """The ``"parameters"`` object of a gains file (:func:`read_gains`): ``{FMI name: value}``."""
    return dict(read_gains(path)["parameters"])


def design_record(design: str, plant: dict, spec_file) -> dict:
    """``{"design.json": bytes}``: the resource a designed controller FMU carries,
    ``{"design", "plant", "spec"}`` (the plant the design was computed for; the orchestrator's
    design check, ``orchestrator/designcheck.py``, reads it). ``plant`` must be JSON data."""
    record = {"design": design, "plant": plant, "spec": spec_file}
    return {"design.json": (json.dumps(record, indent=2) + "\n").encode()}


def design_resources(path, data: dict | None = None) -> dict:
    """:func:`design_record` of a gains file, for a controller variant built from it with
    ``--designs`` (FMI 2.0 or 3.0), so that its FMU is checked like one the synthesis built;
    ``{}`` for a gains file without a ``"plant"`` record (written by hand). ``data``: the file
    as :func:`read_gains` parsed it (read here if not given)."""
    p = Path(path)
    data = read_gains(p) if data is None else data
    if not isinstance(data.get("plant"), dict):
        return {}
    spec = data.get("spec")
    return design_record(data.get("design", p.stem), data["plant"],
                         spec.get("file") if isinstance(spec, dict) else None)


def parse_set(items) -> dict:
    """Parse ``--set NAME=VALUE`` items into ``{NAME: "VALUE"}``."""
    out = {}
    for item in items or ():
        if "=" not in item:
            raise BuildError(f"--set {item!r}: expected NAME=VALUE")
        name, value = item.split("=", 1)
        out[name.strip()] = value.strip()
    return out


# ----------------------------------------------------------------------------- build

def _sources_makefile(identifier: str, c_files: list, fmi_version: int = 2) -> str:
    linux_dir, win_dir = FMI_VERSIONS[fmi_version]["dirs"]
    return (
        f"# Rebuild binaries/{linux_dir}/{identifier}.so from these sources: make -C sources\n"
        f"# binaries/{win_dir}/{identifier}.dll (MinGW-w64): make -C sources {identifier}.dll\n"
        f"# (generated by models/build.py; same flags as the original build)\n"
        f"CC ?= {CC}\n"
        f"CFLAGS ?= {' '.join(CFLAGS)}\n"
        f"WIN_CC ?= {WIN_CC}\n"
        f"WIN_CFLAGS ?= {' '.join(WIN_CFLAGS)}\n"
        f"SRCS = {' '.join(c_files)}\n\n"
        f"{identifier}.so: $(SRCS) $(wildcard *.h)\n"
        f"\t$(CC) $(CFLAGS) {' '.join(LDFLAGS)} -I. -o $@ $(SRCS) {' '.join(LIBS)}\n\n"
        f"{identifier}.dll: $(SRCS) $(wildcard *.h)\n"
        f"\t$(WIN_CC) $(WIN_CFLAGS) {' '.join(WIN_LDFLAGS)} -I. -o $@ $(SRCS) {' '.join(LIBS)}\n\n"
        f"clean:\n\trm -f {identifier}.so {identifier}.dll\n\n.PHONY: clean\n")


def _sources_cmake(identifier: str, c_files: list) -> str:
    return (
        "cmake_minimum_required(VERSION 3.10)\n"
        f"project({identifier} C)\n"
        "set(CMAKE_C_STANDARD 99)\n"
        f"add_library({identifier} SHARED {' '.join(c_files)})\n"
        f"set_target_properties({identifier} PROPERTIES PREFIX \"\" C_VISIBILITY_PRESET hidden)\n"
        f"target_include_directories({identifier} PRIVATE ${{CMAKE_CURRENT_SOURCE_DIR}})\n"
        f"if(UNIX)\n  target_link_libraries({identifier} m)\nendif()\n")


def _render(block: str, identifier: str, decl: Declaration, fmi_version: int = 2) -> tuple:
    """All files of the FMU except the binaries, ``({relative path: bytes}, [C files to compile])``."""
    units = gen.load_units()
    gen.check_declaration(decl, units)
    token = gen.instantiation_token(decl, identifier)
    block_dir = MODELS_DIR / block
    block_files = sorted(p for p in block_dir.iterdir() if p.suffix in (".c", ".h") and p.is_file())
    fw_sources = (FMI_VERSIONS[fmi_version]["layer"],) + CORE_SOURCES
    c_files = list(fw_sources) + ["variables.c"] + [p.name for p in block_files if p.suffix == ".c"]
    files = {}
    for name in fw_sources + FRAMEWORK_HEADERS:
        files[f"sources/{name}"] = (FRAMEWORK_DIR / name).read_bytes()
    hdr = fmi_headers_dir()
    for name in FMI_VERSIONS[fmi_version]["headers"]:
        files[f"sources/{name}"] = (hdr / name).read_bytes()
    for p in block_files:
        if f"sources/{p.name}" in files or p.name in ("config.h", "variables.c"):
            raise BuildError(f"{p}: name clashes with a framework or generated file")
        files[f"sources/{p.name}"] = p.read_bytes()
    files["sources/config.h"] = gen.gen_config_h(decl, identifier, token, fmi_version).encode()
    files["sources/variables.c"] = gen.gen_variables_c(decl, fmi_version).encode()
    files["sources/Makefile"] = _sources_makefile(identifier, c_files, fmi_version).encode()
    files["sources/CMakeLists.txt"] = _sources_cmake(identifier, c_files).encode()
    files["sources/buildDescription.xml"] = gen.gen_build_description(identifier, c_files).encode()
    if fmi_version == 3:
        md = gen.gen_model_description_fmi3(decl, identifier, token, units)
    else:
        md = gen.gen_model_description(decl, identifier, token, units, c_files)
    files["modelDescription.xml"] = md.encode()
    return files, c_files


def _inputs_hash(files: dict, targets: list) -> str:
    h = hashlib.sha256()
    h.update(repr((CC, CFLAGS, LDFLAGS, LIBS, targets)).encode())
    for name in sorted(files):
        h.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    return h.hexdigest()


def _resolve(path) -> Path:
    p = Path(path)
    return p if p.is_absolute() else ROOT / p


def build_fmu(block, out_dir=None, identifier=None, start_overrides=None, force=False,
              resources=None, fmi_version=2) -> Path:
    """Generate, compile and zip one block's FMU.

    Parameters
    ----------
    block : str
        Folder name under ``models/`` (e.g. ``"Controller"``).
    out_dir : str or Path, optional
        Where the ``.fmu`` goes; a relative path is taken relative to the repository root.
        Default ``fmus`` (FMI 2.0) or ``fmus/fmi3`` (FMI 3.0).
    identifier : str, optional
        modelIdentifier (and ``.fmu``/``.so`` name) of the FMU; default: the block's own.
        Use it for variants, e.g. ``"Controller_hinf"`` with ``start_overrides`` from a design.
    start_overrides : dict, optional
        Parameter start values to bake in, ``{"K[1,1]": 123.4, ...}``
        (see :func:`apply_overrides`).
    force : bool
        Rebuild even if the FMU's recorded input hash matches.
    resources : dict, optional
        ``{file name: bytes}`` written into the FMU's ``resources/`` folder (plain names, no
        folders), e.g. the design record of a controller variant.
    fmi_version : {2, 3}
        FMI 2.0 or FMI 3.0 Co-Simulation, from the same declaration and equations.

    Returns
    -------
    pathlib.Path
        The written ``.fmu``.

    Raises
    ------
    BuildError
        Unknown block, bad identifier, override or FMI version (a user error).
    DeclarationError
        Malformed ``model.yaml`` or ``units.yaml``.
    CompileError
        A compiler failed.
    """
    block = str(block)
    if fmi_version not in FMI_VERSIONS:
        raise BuildError(f"--fmi-version {fmi_version!r}: expected 2 or 3")
    if block not in available_blocks():
        raise BuildError(f"unknown block '{block}': buildable blocks (models/<Block>/ with model.yaml "
                         f"and model.c) are {', '.join(available_blocks()) or 'none'}")
    decl = load(block)
    identifier = identifier or decl.model_identifier
    if not _IDENT_RE.match(identifier):
        raise BuildError(f"--identifier '{identifier}' is not a C identifier (letters, digits, _)")
    decl = apply_overrides(decl, start_overrides or {}, origin=f"overrides for {identifier}")
    files, c_files = _render(block, identifier, decl, fmi_version)
    for rname, data in (resources or {}).items():
        if not _IDENT_RE.match(str(rname).replace(".", "_")) or not isinstance(data, bytes):
            raise BuildError(f"resource '{rname}': expected a plain file name and bytes")
        files[f"resources/{rname}"] = data
    targets = _targets(fmi_version)
    digest = _inputs_hash(files, targets)
    default_out = FMI_VERSIONS[fmi_version]["default_out"]
    out = _resolve(default_out if out_dir is None else out_dir)
    fmu = out / f"{identifier}.fmu"
    if not force and fmu.is_file():
        try:
            with zipfile.ZipFile(fmu) as z:
                if z.comment.decode(errors="replace") == digest:
                    return fmu
        except (zipfile.BadZipFile, OSError):
            pass
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{identifier}.", dir=BUILD_DIR))
    tmp.chmod(0o755)
    try:
        for name, data in files.items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp / name).write_bytes(data)
        src = tmp / "sources"
        entries = dict(files)
        jobs = []   # the compilers run side by side
        for plat, cc, flags, suffix in targets:
            lib = tmp / "binaries" / plat / f"{identifier}{suffix}"
            lib.parent.mkdir(parents=True)
            cmd = [cc, *flags, f"-I{src}", "-o", str(lib), *[str(src / f) for f in c_files], *LIBS]
            try:
                proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            except OSError as e:
                raise CompileError(f"{block}: cannot run {cc}: {e}") from None
            jobs.append((plat, lib, cmd, proc))
        failed = []
        for plat, lib, cmd, proc in jobs:
            output, _ = proc.communicate()
            if proc.returncode != 0:
                failed.append(f"{block}: {Path(cmd[0]).name} failed (exit {proc.returncode}):\n"
                              f"$ {' '.join(cmd)}\n{output.strip()}")
            else:
                entries[f"binaries/{plat}/{lib.name}"] = lib.read_bytes()
        if failed:
            raise CompileError("\n".join(failed))
        out.mkdir(parents=True, exist_ok=True)
        part = out / f".{identifier}.fmu.{os.getpid()}.part"
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            for name in sorted(entries):
                info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                z.writestr(info, entries[name])
            z.comment = digest.encode()
        os.replace(part, fmu)
        # keep the unpacked build tree for inspection, build/<Identifier>/ (FMI 3.0:
        # build/fmi3/<Identifier>/), for the FMUs of the repository's fmus/ only (a build
        # elsewhere, e.g. a test's, must not overwrite it)
        if out.resolve() != (ROOT / default_out).resolve():
            return fmu
        final = BUILD_DIR / ("fmi3" if fmi_version == 3 else "") / identifier
        final.parent.mkdir(parents=True, exist_ok=True)
        trash = BUILD_DIR / f".{identifier}.old.{os.getpid()}"
        try:
            if final.exists():
                os.replace(final, trash)
            os.replace(tmp, final)
            tmp = None
        except OSError:
            pass  # a concurrent build of the same identifier won the race; the .fmu is written
        shutil.rmtree(trash, ignore_errors=True)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return fmu


# ----------------------------------------------------------------------------- CLI

def main(argv=None) -> int:
    """Command-line entry point; returns the exit status."""
    ap = argparse.ArgumentParser(
        prog="python -m models.build",
        description="Build FMI 2.0 or 3.0 Co-Simulation FMUs from models/<Block>/ (model.yaml + model.c).")
    ap.add_argument("blocks", nargs="*", metavar="BLOCK",
                    help=f"blocks to build (default: all with a model.c: {', '.join(available_blocks())})")
    ap.add_argument("--fmi-version", type=int, default=2, choices=sorted(FMI_VERSIONS),
                    help="FMI 2.0 (default) or FMI 3.0 Co-Simulation")
    ap.add_argument("--out", help="output folder, relative to the repository root "
                                  "(default: fmus, with --fmi-version 3: fmus/fmi3)")
    ap.add_argument("--identifier", help="modelIdentifier of a variant (one block only), e.g. Controller_X")
    ap.add_argument("--gains", metavar="FILE.json",
                    help="override parameter start values from the file's \"parameters\" object (one block only)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                    help="override one parameter start value (one block only; repeatable; wins over --gains)")
    ap.add_argument("--designs", metavar="DIR",
                    help="one variant BLOCK_<design> per DIR/<design>.json gains file (one block only; "
                         "make fmus: the FMI 3.0 controller of every design)")
    ap.add_argument("--force", action="store_true", help="rebuild even if nothing changed")
    args = ap.parse_args(argv)
    blocks = args.blocks or available_blocks()
    try:
        if (args.identifier or args.gains or args.sets or args.designs) and len(blocks) != 1:
            raise BuildError("--identifier, --gains, --set and --designs need exactly one BLOCK")
        if args.designs and (args.identifier or args.gains):
            raise BuildError("--designs names the variants and their gains files itself: "
                             "not with --identifier or --gains")
        overrides = {}
        if args.gains or args.sets:
            if blocks[0] not in available_blocks():
                build_fmu(blocks[0])  # raises the "unknown block" BuildError
            decl = load(blocks[0])
            if args.gains:  # validated separately so that errors name their origin
                gains = load_gains(args.gains)
                apply_overrides(decl, gains, origin=str(args.gains))
                overrides.update(gains)
            sets = parse_set(args.sets)
            apply_overrides(decl, sets, origin="--set")
            overrides.update(sets)
        if win64_compiler() is None:
            print(f"note: {os.environ.get('WIN64_CC', WIN_CC) or 'WIN64_CC (empty)'} not found: "
                  f"building {FMI_VERSIONS[args.fmi_version]['dirs'][0]} binaries only, no "
                  f"{FMI_VERSIONS[args.fmi_version]['dirs'][1]} (Debian: apt-get install "
                  "gcc-mingw-w64-x86-64)", file=sys.stderr)
        jobs = [(b, args.identifier, overrides, None) for b in blocks]
        if args.designs:
            files = sorted(_resolve(args.designs).glob("*.json"))
            if not files:
                raise BuildError(f"--designs {args.designs}: no <design>.json gains file there")
            decl = load(blocks[0]) if blocks[0] in available_blocks() else None
            jobs = []
            for f in files:
                data = read_gains(f)
                gains = dict(data["parameters"])
                if decl is not None:
                    apply_overrides(decl, gains, origin=str(f))   # errors name the file
                jobs.append((blocks[0], f"{blocks[0]}_{f.stem}", {**gains, **overrides},
                             design_resources(f, data)))
        for block, identifier, start, resources in jobs:
            fmu = build_fmu(block, out_dir=args.out, identifier=identifier,
                            start_overrides=start, force=args.force,
                            fmi_version=args.fmi_version, resources=resources)
            try:
                shown = fmu.relative_to(Path.cwd())
            except ValueError:
                shown = fmu
            print(f"{block}: {shown}")
    except (BuildError, DeclarationError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except CompileError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
