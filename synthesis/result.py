"""The result object every design returns (seed 000 and seed 001 alike)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class DesignResult:
    """A certified controller design.

    Attributes
    ----------
    name : str
        Design identifier, used for ``gains/<name>.json`` and ``fmus/Controller_<name>.fmu``.
    paper : str
        "000" or "001".
    K : ndarray
        Gain in physical units (N per unit of the measurement), shape (n_u, n_y).
    gamma : float
        Claimed bound on the H-infinity (or band-limited) gain.
    method : str
        One-line description of the LMI problem solved.
    design_parameters : dict
        Every parameter the design used (w_max, r, eta, band, slack scalars, margins...).
    certificate : dict
        Figures of the independent certificate (min eigenvalue margins, closed-loop poles,
        peak gains full-band and in-band, simulated constraint peaks...), each check with a
        boolean ``passed``.
    solver : dict
        ``{"name": ..., "version": ..., "status": ..., "tolerances": {...}}``.
    controller_parameters : dict
        FMI variable name -> value for the Controller FMU (e.g. ``{"K[1,1]": ...}``).
    extra : dict
        Anything else worth reporting (paper comparison figures, timings).
    plant : dict
        The plant the design was computed for (:func:`synthesis.plant.plant_record`: model,
        every parameter value in SI, their units); written into the gains file, where the
        orchestrator compares it with the body the controller is wired to.
    spec : dict
        The design spec it came from (file, and the spec as read), empty for a design
        computed without one.
    """

    name: str
    paper: str
    K: np.ndarray
    gamma: float
    method: str
    design_parameters: dict = field(default_factory=dict)
    certificate: dict = field(default_factory=dict)
    solver: dict = field(default_factory=dict)
    controller_parameters: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    plant: dict = field(default_factory=dict)
    spec: dict = field(default_factory=dict)
