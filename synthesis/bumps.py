"""The certificates' road inputs: the GB/T 4970 bump of seed 000 and the eq. (35) bump of seed
001, read from the Road declaration (``models/Road/model.yaml``), and the papers' test speeds.

Kept apart from the solvers (:mod:`synthesis.seed000`, :mod:`synthesis.seed001`, which import
cvxpy and scipy.signal, about 1 s) so that loading a design spec imports no solver: ``python -m
synthesis all`` decides in well under a second that nothing changed.
"""
from __future__ import annotations

import numpy as np

from models.declarations import DeclarationError, load

__all__ = ["BumpError", "SPEEDS_KMH", "T_SIM", "BUMP_SPEED", "seed000_bump", "seed001_bump"]

SPEEDS_KMH = np.arange(10.0, 60.0 + 1e-9, 2.0)   # seed 000 sec. 4.4
T_SIM = 1.0                                       # seed 000 sec. 4.4: 1 s per speed
#: seed 001 sec. 3: speed of the eq. (35) bump test (m/s)
BUMP_SPEED = 25.0
# parameters of the Road block that define the seed 000 bump
_BUMP_KEYS = ("bump_height", "bump_length", "t_arrival", "wheelbase")


class BumpError(RuntimeError):
    """The Road declaration cannot be read or lacks a bump parameter."""


def seed000_bump() -> dict:
    """GB/T 4970 bump parameters from the Road declaration.

    Returns
    -------
    dict
        ``bump_height`` (m), ``bump_length`` (m), ``t_arrival`` (s), ``wheelbase`` (m) and
        ``source`` (the file read).

    Raises
    ------
    BumpError
    """
    try:
        decl = load("Road")
    except DeclarationError as e:
        raise BumpError(f"bump parameters: {e}") from None
    pd = decl.parameter_defaults()
    missing = [k for k in _BUMP_KEYS if k not in pd]
    if missing:
        raise BumpError(f"{decl.path}: missing parameter(s) {', '.join(missing)} for the seed "
                        "000 bump")
    out = {k: float(pd[k]) for k in _BUMP_KEYS}
    out["source"] = "models/Road/model.yaml"
    return out


def seed001_bump() -> dict:
    """Eq. (35) bump of the seed 001 certificate from the Road declaration.

    Returns
    -------
    dict
        ``h`` = ``cosine_height``, ``L`` = ``cosine_length`` (m), ``count`` = ``cosine_count``
        (25: 0 <= t <= 5 s as printed), ``V`` = :data:`BUMP_SPEED` (m/s).
    """
    pd = load("Road").parameter_defaults()
    return {"h": float(pd["cosine_height"]), "L": float(pd["cosine_length"]),
            "V": BUMP_SPEED, "count": int(pd["cosine_count"])}
