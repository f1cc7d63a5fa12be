"""Run orchestrator plans through the FMUs' Windows DLLs under Wine (tests/wine_host.c).

The host is cross-compiled with MinGW-w64 into ``build/wine/`` (again only when its sources
change) and runs in a Wine prefix of its own, ``build/wine/prefix`` (created by the first run,
a few seconds). One Wine process runs every plan of a job: the plans are written to a job file
(the exact call sequence of :func:`orchestrator.master.run`: the parameters, the initial
propagation program and the macro-step program of ``orchestrator/cmaster.c``, doubles as
their IEEE-754 bits), and each run's record comes back as raw doubles.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path

import numpy as np

from orchestrator import master

ROOT = Path(__file__).resolve().parents[1]
WINE_DIR = ROOT / "build" / "wine"
HOST_C = Path(__file__).with_name("wine_host.c")
CMASTER_C = ROOT / "orchestrator" / "cmaster.c"
MINGW = "x86_64-w64-mingw32-gcc"
#: the flags of the orchestrator's own compiled loop (master._CFLAGS) that matter for the
#: arithmetic of t_k = t0 + k h: no contraction into fused multiply-adds
HOST_CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", "-static-libgcc")
WINDOWS_DIRS = {2: "win64", 3: "x86_64-windows"}


def wine() -> str | None:
    """The Wine launcher (``wine64`` or ``wine``), or None."""
    return shutil.which("wine64") or shutil.which("wine")


def objdump() -> str | None:
    """An objdump that reads PE files (MinGW's, else binutils')."""
    return shutil.which("x86_64-w64-mingw32-objdump") or shutil.which("objdump")


def compile_host() -> Path:
    """``build/wine/wine_host-<hash>.exe`` (cross-compiled on first use)."""
    src = HOST_C.read_bytes() + CMASTER_C.read_bytes()
    tag = hashlib.sha1(src + " ".join(HOST_CFLAGS).encode()).hexdigest()[:12]
    exe = WINE_DIR / f"wine_host-{tag}.exe"
    if not exe.is_file():
        WINE_DIR.mkdir(parents=True, exist_ok=True)
        tmp = exe.with_suffix(f".{os.getpid()}.tmp")
        r = subprocess.run([MINGW, *HOST_CFLAGS, f"-I{CMASTER_C.parent}", "-o", str(tmp), str(HOST_C)],
                           capture_output=True, text=True)
        assert r.returncode == 0, f"{MINGW} failed on {HOST_C}:\n{r.stderr}"
        os.replace(tmp, exe)
    return exe


def wine_env() -> dict:
    """Environment of a quiet, headless Wine in the prefix ``build/wine/prefix``."""
    WINE_DIR.mkdir(parents=True, exist_ok=True)   # Wine creates the prefix, not its parent
    env = dict(os.environ, WINEPREFIX=str(WINE_DIR / "prefix"), WINEDEBUG="-all",
               WINEDLLOVERRIDES="mscoree,mshtml=")   # no Mono / Gecko installer on first start
    env.pop("DISPLAY", None)
    return env


def winpath(p) -> str:
    """The Wine path of a Linux path (drive Z: is the Linux root)."""
    s = str(Path(p).resolve())
    assert not any(c.isspace() for c in s), f"{s}: the job format takes paths without blanks"
    return "Z:" + s.replace("/", "\\")


def _bits(x) -> str:
    return format(struct.unpack("<Q", struct.pack("<d", float(x)))[0], "016x")


def windows_dll(spec) -> Path:
    """The Windows DLL of a plan instance inside its FMU (extracted once per process)."""
    d = Path(master._unzip(spec.fmu))
    dll = d / "binaries" / WINDOWS_DIRS[spec.fmi_version] / f"{spec.model_identifier}.dll"
    assert dll.is_file(), f"{spec.fmu}: no {dll.relative_to(d)}"
    return dll


def init_program(plan) -> master._Program:
    """The initial propagation and row 0 of the record, as master.run does it before stepping."""
    return master._propagate_and_record(master._Program(i.fmi_version for i in plan.instances), plan)


def _job_lines(plan, out: Path) -> list:
    init = init_program(plan)
    step = master._program(plan)
    # one vr/src pool for both programs: shift the step program's offsets past the init's
    n_vr0, n_src0, n_tmp0 = len(init.vrs), len(init.src), init.ntmp
    step_rows = [(k, i, n, w, ov + n_vr0, ob + (n_tmp0 if k % 4 == master._OP_SET else 0),
                  os_ + n_src0) for (k, i, n, w, ov, ob, os_) in step.rows]
    L = [winpath(out), str(len(plan.instances)), _bits(plan.start), _bits(plan.step),
         str(plan.n_steps), _bits(plan.stop), "1", str(len(plan.record_names)),
         str(max(plan.n_values, 1))]
    for k, spec in enumerate(plan.instances):
        L += [str(spec.fmi_version), winpath(windows_dll(spec)), spec.guid, spec.name]
        vrs, vals = plan.real_params[k]
        L += [str(len(vrs))] + [f"{int(v)} {_bits(x)}" for v, x in zip(vrs, vals)]
        for vrs, vals in (plan.int_params[k], plan.bool_params[k]):
            L += [str(len(vrs))] + [f"{int(v)} {int(x)}" for v, x in zip(vrs, vals)]
    for rows in (init.rows, step_rows):
        L += [str(len(rows))] + [" ".join(map(str, r)) for r in rows]
    vrs, src = init.vrs + step.vrs, init.src + step.src
    L += [str(len(vrs))] + [str(v) for v in vrs] + [str(len(src))] + [str(s) for s in src]
    L += [str(init.ntmp + step.ntmp)]
    return L


def run_plans(plans, work: Path, timeout: float = 300) -> list:
    """Run ``plans`` in one Wine process; return each run's record, shape (n_steps + 1, n_rec).

    Raises AssertionError with the host's output when it fails.
    """
    work.mkdir(parents=True, exist_ok=True)
    exe = compile_host()
    outs = [work / f"run{k}.bin" for k in range(len(plans))]
    lines = [str(len(plans))]
    for plan, out in zip(plans, outs):
        lines += _job_lines(plan, out)
    job = work / "job.txt"
    job.write_text("\n".join(lines) + "\n")
    r = subprocess.run([wine(), str(exe), winpath(job)], env=wine_env(), capture_output=True,
                       text=True, timeout=timeout)
    assert r.returncode == 0, f"wine_host failed (exit {r.returncode}):\n{r.stdout}\n{r.stderr}"
    return [np.fromfile(out, dtype="<f8").reshape(plan.n_steps + 1, len(plan.record_names))
            for plan, out in zip(plans, outs)]


def pe_tables(dll_bytes: bytes, work: Path) -> tuple:
    """``(exported names, imported DLL names)`` of a PE file, from ``objdump -p``."""
    work.mkdir(parents=True, exist_ok=True)
    f = work / "probe.dll"
    f.write_bytes(dll_bytes)
    text = subprocess.run([objdump(), "-p", str(f)], capture_output=True, text=True, check=True).stdout
    exports, imports, in_names = set(), [], False
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("DLL Name:"):
            imports.append(s.split(":", 1)[1].strip())
        if s == "[Ordinal/Name Pointer] Table":
            in_names = True
            continue
        if in_names:
            if s.startswith("[") and "]" in s:
                exports.add(s.split("]", 1)[1].strip())
            else:
                in_names = False
    return exports, imports


def fmu_binaries(fmu: Path) -> dict:
    """``{zip entry: bytes}`` of every file under ``binaries/`` of an FMU."""
    with zipfile.ZipFile(fmu) as z:
        return {n: z.read(n) for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")}
