"""The design methods a spec may name (``method.name`` of a design spec, docs/design-specs.md).

One entry of :data:`METHODS` per method: the plant it designs for, the design function (as
``"module:function"``, imported only when used) and its parameters with their defaults, units
and ranges. A new method plugs in with one entry here and one spec file in
``synthesis/designs/``; its function is called as

    fn(solver=..., plant=LTIPlant, name=str, <method parameters>, <certificate inputs>)

and returns a certified :class:`synthesis.result.DesignResult` (or raises
``CertificateError`` / a solver error). ``plant`` carries the spec's vehicle and its
constraints (``plant.limits``: ``F_max``, ``z1_max``, ``z2_max``, ``tyre_load_max`` for the
half car; ``u_max``, ``z_max``, ``tyre_load_max`` for the quarter car). The certificate
inputs are, for a half car, ``bump`` (Road ``bump_height``, ``bump_length``, ``t_arrival``
and ``wheelbase`` = ``L_f + L_r``), ``speeds_kmh`` and ``t_sim``; for a quarter car ``bump``
(``h``, ``L``, ``V``, ``count`` of seed 001 eq. (35)).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field

__all__ = ["Param", "Method", "METHODS", "design_function"]


@dataclass(frozen=True)
class Param:
    """One method parameter of a spec.

    Attributes
    ----------
    default : float or tuple
        Value when the spec does not give it.
    doc : str
        What it is (shown in error messages and docs).
    unit : str or None
        Unit of ``models/units.yaml`` the value is converted to (``None``: a plain number).
    min, max : float or None
        Range (``min_exclusive``: strict lower bound).
    band : bool
        A frequency band ``[f1, f2]`` with ``0 <= f1 < f2`` instead of a scalar.
    arg : str or None
        Keyword of the design function when it differs from the spec key.
    """

    default: object
    doc: str
    unit: str | None = None
    min: float | None = None
    min_exclusive: bool = False
    max: float | None = None
    band: bool = False
    arg: str | None = None


@dataclass(frozen=True)
class Method:
    """One design method.

    Attributes
    ----------
    plant : str
        ``"HalfCar"`` or ``"QuarterCar"``.
    function : str
        ``"module:function"`` of the design function.
    summary : str
    params : dict of Param
    sof : bool
        Static output feedback: the spec may choose ``plant.measurements``.
    """

    plant: str
    function: str
    summary: str
    params: dict = field(default_factory=dict)
    sof: bool = False


_POS = {"min": 0.0, "min_exclusive": True}
_BAND = Param((4.0, 8.0), "design band [f1, f2] (seed 001 sec. 3: 4-8 Hz)", unit="Hz", band=True,
              arg="band_hz")
_R_FULL = Param(0.16, "constraint parameter r of eq. (30) (seed 001 sec. 3: 0.16)", **_POS)
_FF = {"band": _BAND,
       "limit_margin": Param(0.9, "the search keeps bump peaks below this fraction of each limit",
                             min=0.0, min_exclusive=True, max=1.0),
       "hinf_cap": Param(1.25, "the search keeps the full-band peak below this factor of the "
                         "Theorem 3 gamma", min=1.0),
       "r_full": _R_FULL}

METHODS = {
    "sf_hinf": Method(
        "HalfCar", "synthesis.seed000:design_min_gamma",
        "seed 000 constrained state-feedback H-infinity, LMIs (23)-(25), minimum gamma",
        {"w_max": Param(1e-3, "disturbance energy bound of (24), (m/s)^2 s", **_POS),
         "w_u": Param(1e-3, "disturbance energy bound of (25), (m/s)^2 s", **_POS)}),
    "sf_hinf_peak": Method(
        "HalfCar", "synthesis.seed000:design_hinf",
        "seed 000 LMIs (23)-(25) with gamma <= kappa gamma_min, minimizing the weighted "
        "energy-to-peak bounds of body and pitch acceleration (the delivered seed000_hinf)",
        {"kappa": Param(2.0, "allowed factor on the minimum H-infinity level", min=1.0),
         "w_max": Param(1e-3, "disturbance energy bound of (24), (m/s)^2 s", **_POS),
         "w_u": Param(0.042, "disturbance energy bound of (25), (m/s)^2 s", **_POS),
         "body_weight": Param(1.75, "objective weight of body relative to pitch acceleration",
                              **_POS)}),
    "sf_hinf_refined": Method(
        "HalfCar", "synthesis.seed000_refine:design_refined",
        "the sf_hinf_peak gain refined on the GB/T 4970 sweep metric (trust-region SQP over K, "
        "force/travel limited on a dense speed grid), then certified as a fixed gain: minimum "
        "gamma s.t. (23)-(25) with N = K Q (docs/seed000.md, the delivered seed000_refined)",
        {"kappa": Param(2.0, "start: allowed factor on the minimum H-infinity level", min=1.0),
         "w_max": Param(1e-3, "disturbance energy bound of (24), (m/s)^2 s (start and "
                        "certificate)", **_POS),
         "w_u": Param(0.042, "start: disturbance energy bound of (25), (m/s)^2 s", **_POS),
         "body_weight": Param(1.75, "start: objective weight of body relative to pitch "
                              "acceleration", **_POS),
         "weight_body": Param(1.0, "refinement: weight of the mean body improvement", min=0.0),
         "weight_pitch": Param(0.0, "refinement: weight of the mean pitch improvement", min=0.0),
         "min_pitch_improvement": Param(0.252, "refinement: lower bound of the mean pitch "
                                        "improvement", max=1.0),
         "force_margin": Param(0.01, "refinement keeps max |u| <= (1 - margin) actuator_force",
                               min=0.0, max=1.0),
         "travel_margin": Param(0.05, "refinement keeps travel <= (1 - margin) its limit",
                                min=0.0, max=1.0),
         "speed_floor": Param(0.01, "at every sweep speed body and pitch peaks <= (1 - floor) "
                              "x passive", max=1.0),
         "constraint_step": Param(0.5, "speed step of the grid on which force and travel are "
                                  "limited", unit="km/h", **_POS),
         "target_body": Param(0.40, "certificate: minimum mean body improvement", max=1.0),
         "target_pitch": Param(0.25, "certificate: minimum mean pitch improvement", max=1.0),
         "w_u_fraction": Param(0.8, "certificate: (25) at this fraction of the largest "
                               "feasible energy of the fixed gain", min=0.0, min_exclusive=True,
                               max=1.0)}),
    "full_sf": Method(
        "QuarterCar", "synthesis.seed001:design_full_sf",
        "seed 001 full-frequency H-infinity state feedback, eqs. (29)-(30)",
        {"r": _R_FULL}),
    "full_sof": Method(
        "QuarterCar", "synthesis.seed001:design_full_sof",
        "seed 001 Theorem 3: full-frequency H-infinity static output feedback, eqs. (29)-(30), (22), (27)",
        {"r": _R_FULL}, sof=True),
    "cor1_sf": Method(
        "QuarterCar", "synthesis.seed001:design_cor1_sf",
        "seed 001 Corollary 1: finite-frequency state feedback, eqs. (19)-(21)",
        {"band": _BAND,
         "r": Param(0.3, "constraint parameter r of eq. (21) (seed 001: 0.3)", **_POS),
         "eta": Param(150.0, "eta of eq. (19) (seed 001: 150)", **_POS),
         "a1": Param(1e-5, "a1 of eq. (19) (seed 001: 1e-5)"),
         "b1": Param(1.8, "b1 of eq. (19) (seed 001: 1.8)"),
         "c1": Param(3.233, "c1 of eq. (19) (seed 001: 3.233)"),
         "a2": Param(1.0, "a2 of eq. (20) (seed 001: 1)"),
         "b2": Param(1.0, "b2 of eq. (20) (seed 001: 1)")}),
    "ff_sof": Method(
        "QuarterCar", "synthesis.seed001:design_ff_sof",
        "finite-frequency static output feedback: band peak minimized under the bump "
        "constraints, band bound certified by the GKYP lemma (docs/seed001.md)",
        _FF, sof=True),
    "ff_sf": Method(
        "QuarterCar", "synthesis.seed001:design_ff_sf",
        "finite-frequency state feedback (as ff_sof, on the full state)", _FF),
}


def design_function(method: Method):
    """Import and return the design function of ``method``."""
    mod, fn = method.function.split(":")
    return getattr(importlib.import_module(mod), fn)
