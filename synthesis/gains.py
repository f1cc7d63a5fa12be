"""Write a certified design: ``gains/<design>.json`` and ``fmus/Controller_<design>.fmu``.

The JSON holds the gain, gamma, method, every design parameter, the certificate figures
(with ``certificate["validity"]``: the certificate holds for the linear model only), the
solver (name, version, tolerances), ``"parameters"``: the Controller FMU's FMI parameter
names (``models/Controller/model.yaml``: ``K`` is 2x8, ``u[i] = sum_j K[i,j] y[j]``) with the
physical gains, ``"plant"``: the block and every parameter value (SI) the design was computed
for (the orchestrator compares it with the body the controller drives, docs/design-specs.md),
and ``"spec"``: the design spec it came from. Both files are written atomically (temporary
file + rename).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from models.atomic import atomic_write
from models.declarations import load
from synthesis.certificate import validity
from synthesis.result import DesignResult

__all__ = ["GainsError", "controller_parameters", "write_gains", "build_controller_fmu", "ROOT"]

ROOT = Path(__file__).resolve().parent.parent


class GainsError(RuntimeError):
    """A design result cannot be mapped onto the Controller FMU or written."""


def controller_parameters(K) -> dict:
    """Map a physical gain onto the Controller FMU's parameter names.

    Parameters
    ----------
    K : array_like
        Physical gain (N per unit of measurement), shape (n_u, n_y) with n_u <= 2, n_y <= 8
        (e.g. 2x8 state feedback, or 1x3 static output feedback on y = [z_s-z_u, dz_s, dz_u],
        which fills row 1, columns 1..3). Unused entries are written as 0.

    Returns
    -------
    dict
        ``{"K[1,1]": ..., ..., "K[2,8]": ...}`` covering every element declared in
        ``models/Controller/model.yaml``.
    """
    K = np.atleast_2d(np.asarray(K, dtype=float))
    names = [v for v in load("Controller").variables if v.base == "K" and v.causality == "parameter"]
    rows = 1 + max(v.index[0] for v in names)
    cols = 1 + max(v.index[1] for v in names)
    if K.shape[0] > rows or K.shape[1] > cols:
        raise GainsError(f"gain of shape {K.shape} does not fit the Controller's K[{rows},{cols}]")
    if not np.all(np.isfinite(K)):
        raise GainsError("gain contains non-finite entries")
    full = np.zeros((rows, cols))
    full[:K.shape[0], :K.shape[1]] = K
    return {v.name: float(full[v.index]) for v in names}


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, (np.floating,)):
        v = float(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.bool_,)):
        return bool(v)
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


def _atomic_write(path: Path, data: bytes):
    atomic_write(path, data, fsync=False)


def write_gains(result: DesignResult, out_dir="gains", inputs_sha256: str | None = None) -> Path:
    """Write ``<out_dir>/<design>.json`` for a certified design.

    Parameters
    ----------
    result : DesignResult
        Must carry a passed certificate (``result.certificate["passed"]``).
    out_dir : str or Path
        Relative paths are taken relative to the repository root.
    inputs_sha256 : str, optional
        Hash of everything the design was computed from (``python -m synthesis all`` records
        it to skip an unchanged design next time; see ``synthesis/__main__.py``).

    Returns
    -------
    pathlib.Path
    """
    if not result.certificate.get("passed", False):
        raise GainsError(f"design '{result.name}' has no passed certificate; no gains written")
    if not result.plant.get("model") or not result.plant.get("parameters"):
        raise GainsError(f"design '{result.name}' does not record the plant it was designed for "
                         "(DesignResult.plant, synthesis.plant.plant_record); no gains written")
    params = result.controller_parameters or controller_parameters(result.K)
    certificate = dict(result.certificate, validity=validity(result.paper))  # docs/nonlinear.md sec. 5
    doc = {
        "design": result.name, "paper": result.paper, "method": result.method,
        "K": np.asarray(result.K).tolist(), "gamma": result.gamma,
        "design_parameters": result.design_parameters, "certificate": certificate,
        "solver": result.solver, "parameters": params, "plant": result.plant,
        "spec": result.spec, "extra": result.extra,
    }
    if inputs_sha256 is not None:
        doc["inputs_sha256"] = inputs_sha256
    out = Path(out_dir)
    if not out.is_absolute():
        out = ROOT / out
    path = out / f"{result.name}.json"
    _atomic_write(path, (json.dumps(_jsonable(doc), indent=2, sort_keys=False) + "\n").encode())
    return path


def build_controller_fmu(result: DesignResult, out_dir="fmus", fmi_version: int = 2) -> Path:
    """Build ``<out_dir>/Controller_<design>.fmu`` with the design's gains as start values.

    The FMU carries ``resources/design.json`` (``{"design", "plant", "spec"}``): the plant the
    design was computed for, which the orchestrator checks against the body when a scenario
    swaps this FMU in without a gains file (docs/scenario-format.md, ``design_mismatch``).

    Parameters
    ----------
    result : DesignResult
    out_dir : str or Path
    fmi_version : {2, 3}
        FMI 2.0 or FMI 3.0 Co-Simulation (same declaration, gains and design record).

    Returns
    -------
    pathlib.Path
        Path of the FMU written by ``models.build.build_fmu``.
    """
    from models.build import build_fmu, design_record
    params = result.controller_parameters or controller_parameters(result.K)
    return build_fmu("Controller", out_dir=out_dir, identifier=f"Controller_{result.name}",
                     start_overrides=params,
                     resources=design_record(result.name, _jsonable(result.plant),
                                             (result.spec or {}).get("file")),
                     fmi_version=fmi_version)
